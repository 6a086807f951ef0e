"""The closed-loop driver of host algorithms (``cueing.systems.HostAlgorithm``).

A host algorithm runs one configuration at a time on the host (it may call a library per frame);
its plant and observer are the loop's numba kernels, reached through ``host_frame`` of the one
factory (``cueing.drivers``), so that a host algorithm's run is the same loop as a kernel
algorithm's: frame k reads the aircraft inputs and the plant's sensors at t_k (the wiring's
``sensors``), resets the algorithm at k == 0, commands; the observer takes the frame; the plant
holds the commands over [t_k, t_k+1) and writes sample k + 1.

``HostGroup`` carries the instances, plants and sums of configurations of one host algorithm
across chunks; ``run`` has the semantics of ``cueing.batch.run_closed_loop_chunk``.
"""

from __future__ import annotations

import numpy as np

from cueing.aot import workspace
from cueing.systems import ClosedLoop, HostAlgorithm, algorithm_of, drivers, plant
from cueing.tables import AIRCRAFT_INPUTS


class HostGroup:
    """Configurations ``configs`` of the host algorithm of ``loop``, at frame time ``dt_s``, their
    plants' parameter rows ``PP`` (one per configuration) and initial state ``PS0``."""

    def __init__(self, loop: ClosedLoop, configs, dt_s: float, PP: np.ndarray, PS0: np.ndarray):
        alg = loop.algorithm
        if not isinstance(alg, HostAlgorithm):
            raise TypeError(f"{alg.name!r} is not a host algorithm")
        self.loop, self.n = loop, len(configs)
        self.instances = [alg.make(c, dt_s) for c in configs]
        self.PP = np.ascontiguousarray(PP, dtype=np.float64)
        self.PS = np.tile(np.asarray(PS0, dtype=np.float64), (self.n, 1))
        self.Y = np.zeros((self.n, loop.plant.outputs.size))
        self.metrics = np.zeros((self.n, loop.observer_.sums.size))
        self.k0 = 0
        self._frame = drivers(loop).host_frame
        # the sensors each frame reads: (plant output column, algorithm input column)
        self._sensors = [(loop.plant.outputs.row[src], alg.inputs.row[dst]) for src, dst in loop.wiring.sensors]
        self._aircraft = [(c, alg.inputs.row[name]) for c, name in enumerate(AIRCRAFT_INPUTS) if name in alg.inputs.row]
        self._u = np.zeros(alg.inputs.size)
        self._o = np.zeros(alg.outputs.size)

    def run(self, inputs: np.ndarray, out: np.ndarray | None = None, fb: np.ndarray | None = None,
            future: np.ndarray | None = None, future_k0: int = 0) -> None:
        """Frames k0 .. k0 + T - 1 of aircraft inputs ``inputs`` (T, 5). ``out`` (n, T, outputs) and
        ``fb`` (n, T, plant outputs: the sensors each frame read) are written when given.
        ``future``: aircraft inputs known ahead (frames ``future_k0`` ..), handed to each
        instance as the frames after the current one (a replay's preview); None: causal."""
        plant, w, frame, u, o = self.loop.plant, workspace(), self._frame, self._u, self._o
        if self.k0 == 0:
            self.metrics[:] = 0.0
            for i in range(self.n):
                plant.output(self.PP[i], self.PS[i], 0, self.Y[i])
        for kk in range(inputs.shape[0]):
            k = self.k0 + kk
            a_in = inputs[kk]
            ahead = None if future is None else future[k + 1 - future_k0:]
            for i, inst in enumerate(self.instances):
                y = self.Y[i]
                if fb is not None:
                    fb[i, kk] = y
                for c, at in self._aircraft:
                    u[at] = a_in[c]
                for src, dst in self._sensors:
                    u[dst] = y[src]
                if k == 0:
                    inst.reset(u)
                inst.frame(u, o, ahead)
                frame(w, self.PP, self.PS, self.Y, self.metrics, inst.params_row, a_in, o, i, k)
                if out is not None:
                    out[i, kk] = o
        self.k0 += inputs.shape[0]


_LOOPS: dict = {}


def host_loop(alg: HostAlgorithm) -> ClosedLoop:
    """The closed loop of host algorithm ``alg`` with the motion base and the fidelity sums (the
    loop every replay, sweep and flight of a host configuration runs), made once per algorithm."""
    loop = _LOOPS.get(alg.name)
    if loop is None:
        loop = _LOOPS[alg.name] = ClosedLoop(alg, plant("motion-base"))
    return loop


def host_algorithm(cfg) -> HostAlgorithm | None:
    """The host algorithm configuration ``cfg`` names, None for a kernel one (the thesis core)."""
    alg = algorithm_of(cfg)
    return alg if isinstance(alg, HostAlgorithm) else None
