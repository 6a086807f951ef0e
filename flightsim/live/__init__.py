"""The flight served live to Foxglove over its WebSocket protocol (foxglove-sdk, the ``live`` extra).

:class:`flightsim.live.server.LiveView` is a block observer of the fly loop: it advertises the
recording's channels with the recording's own JSON Schemas (``flightsim.fly.record.recording_channels``,
the table the recorder registers) and a ``/scene`` channel (``foxglove.SceneUpdate``: receiver,
tanker and the cab's attitude), and publishes each block from a thread of its own, so the frame
loop only copies the block's arrays and never waits on the network.
"""
