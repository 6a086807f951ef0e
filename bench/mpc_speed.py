"""Frame time of the MPC cueing algorithm (``algorithm = "mpc"``) in real time beside JSBSim.

One configuration (the default ``[mpc]`` settings, each solver in turn) at 60 Hz over the fc1
history through ``cueing.host.HostGroup`` with the motion base in the loop, frame by frame. Per
solver: the whole frame's wall time and its thread CPU time (the algorithm, its two QPs, the
plant and the observer; p50, p99, max in ms, the first frame left out; the wall time includes
what other processes take of the cores: the load average is printed), the QP iterations per
solve (mean, max), the failed solves and the frames solved before any fault latched (a solver
that keeps failing hands the cab to the fade, whose frames are cheap). Target: p99 under 2 ms.
The last line is ``mpc_frame_ms_p99=<ms>``, the wall-time p99 of the default solver. With
``--perception``: the default solver only, with ``mpc.perception`` off then on (the last line
the p99 with it on).

    python bench/mpc_speed.py [frames] [--perception]
"""

from __future__ import annotations

import os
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

OSQP_MAX_ITER = 4000  # ADMM needs far more than the default bound on this problem: once more with this one
FC1 = Path(__file__).resolve().parents[1] / "maneuvers" / "histories" / "fc1.csv"


def frame_times(solver: str, inputs: np.ndarray, dt: float, max_iter: int | None = None, perception: bool = False):
    kw = dict(solver=solver, perception=perception)
    m = MpcConfig(**kw) if max_iter is None else MpcConfig(max_iter=max_iter, **kw)
    cfg = CueingConfig(name=solver, algorithm="mpc", mpc=m)
    base = build_plant(cfg.plant, dt)
    group = HostGroup(ClosedLoop(algorithm("mpc"), plant("motion-base")), [cfg], dt, base.params[None, :],
                      base.initial_state())
    inst = group.instances[0]
    out = np.zeros((1, 1, OUTPUTS.size))
    ms, cpu_ms, fault = (np.zeros(inputs.shape[0]) for _ in range(3))
    its = np.zeros((inputs.shape[0], 2))
    for k in range(inputs.shape[0]):
        t0, c0 = time.perf_counter(), time.thread_time()
        group.run(inputs[k:k + 1], out)
        ms[k], cpu_ms[k] = (time.perf_counter() - t0) * 1e3, (time.thread_time() - c0) * 1e3
        its[k] = inst.pitch.iterations, inst.roll.iterations
        fault[k] = out[0, 0, OUTPUTS.row["fault"]]
    solved = int(np.argmax(fault)) if fault.any() else fault.size
    return ms[1:], cpu_ms[1:], its[1:solved], inst.failures, solved


def main() -> None:
    data = np.genfromtxt(FC1, delimiter=",", names=True)
    inputs = np.column_stack([data[name] for name in AIRCRAFT_INPUTS])
    dt = float(data["t_s"][1] - data["t_s"][0])
    args = [a for a in sys.argv[1:] if a != "--perception"]
    perception = len(args) < len(sys.argv) - 1
    if args:
        inputs = inputs[:int(args[0])]
    frame_times("daqp", inputs[:60], dt)  # compile the loop's drivers once
    default = MpcConfig().solver
    p99 = {}
    print("load average %.2f %.2f %.2f" % os.getloadavg())
    runs = [(solver, None, False) for solver in SOLVERS] + [("osqp", OSQP_MAX_ITER, False)]
    if perception:
        runs = [(default, None, False), (default, None, True)]
    for solver, max_iter, per in runs:
        ms, cpu, its, failures, solved = frame_times(solver, inputs, dt, max_iter, per)
        if max_iter is None:
            p99[solver] = float(np.percentile(ms, 99))
        label = (solver if max_iter is None else f"{solver}/{max_iter}") + ("+perception" if per else "")
        print(f"{label:10s} frames={ms.size} wall_ms p50={np.percentile(ms, 50):.3f} p99={np.percentile(ms, 99):.3f} "
              f"max={ms.max():.3f}  cpu_ms p50={np.percentile(cpu, 50):.3f} p99={np.percentile(cpu, 99):.3f}  "
              f"iterations/solve mean={its.mean():.1f} max={its.max():.0f}  failures={failures}  "
              f"solved_frames={solved}", flush=True)
    print("load average %.2f %.2f %.2f" % os.getloadavg())
    print(f"mpc_frame_ms_p99={p99[default]:.3f}")


if __name__ == "__main__":
    main()
