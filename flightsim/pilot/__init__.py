"""A person in the loop: a game controller or the keyboard as stick and throttle (``devices``), the
flight-director window (``director``), and the ``fly`` command's set-up of both (``session``)."""
