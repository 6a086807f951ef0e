"""Frame time of the MPC cueing algorithm (``algorithm = "mpc"``) in real time beside JSBSim.

One configuration (the default ``[mpc]`` settings, each solver in turn) at 60 Hz over the fc1
history through ``cueing.host.HostGroup`` with the motion base in the loop. Per solver: the
whole frame's wall time (the algorithm, its two QPs, the plant and the observer; p50, p99, max
in ms, the first frame left out) and the QP iterations per solve (mean, max). Target: p99 under
2 ms. The last line is ``mpc_frame_ms_p99=<ms>`` of the default solver.

    python bench/mpc_speed.py [frames]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from cueing.config import CueingConfig
from cueing.host import HostGroup
from cueing.mpc.config import MpcConfig
from cueing.mpc.qp import SOLVERS
from cueing.plant import build_plant
from cueing.systems import ClosedLoop, algorithm, plant
from cueing.tables import AIRCRAFT_INPUTS, OUTPUTS

FC1 = Path(__file__).resolve().parents[1] / "maneuvers" / "histories" / "fc1.csv"


def frame_times(solver: str, inputs: np.ndarray, dt: float):
    cfg = CueingConfig(name=solver, algorithm="mpc", mpc=MpcConfig(solver=solver))
    base = build_plant(cfg.plant, dt)
    group = HostGroup(ClosedLoop(algorithm("mpc"), plant("motion-base")), [cfg], dt, base.params[None, :],
                      base.initial_state())
    inst = group.instances[0]
    out = np.zeros((1, 1, OUTPUTS.size))
    ms = np.zeros(inputs.shape[0])
    its = np.zeros((inputs.shape[0], 2))
    for k in range(inputs.shape[0]):
        t0 = time.perf_counter()
        group.run(inputs[k:k + 1], out)
        ms[k] = (time.perf_counter() - t0) * 1e3
        its[k] = inst.pitch.iterations, inst.roll.iterations
    return ms[1:], its[1:], inst.failures


def main() -> None:
    data = np.genfromtxt(FC1, delimiter=",", names=True)
    inputs = np.column_stack([data[name] for name in AIRCRAFT_INPUTS])
    dt = float(data["t_s"][1] - data["t_s"][0])
    if len(sys.argv) > 1:
        inputs = inputs[:int(sys.argv[1])]
    frame_times("daqp", inputs[:60], dt)  # compile the loop's drivers once
    default = MpcConfig().solver
    p99 = {}
    for solver in SOLVERS:
        ms, its, failures = frame_times(solver, inputs, dt)
        p99[solver] = float(np.percentile(ms, 99))
        print(f"{solver:10s} frames={ms.size} frame_ms p50={np.percentile(ms, 50):.3f} p99={p99[solver]:.3f} "
              f"max={ms.max():.3f}  iterations/solve mean={its.mean():.1f} max={its.max():.0f}  failures={failures}",
              flush=True)
    print(f"mpc_frame_ms_p99={p99[default]:.3f}")


if __name__ == "__main__":
    main()
