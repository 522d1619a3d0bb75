"""Physics throughput of the Hanoi scene: the backend's control loop against bare ``mj_step``.

Both run the same compiled model from the same settled state for the same
simulated time, in segments of ``--segment`` seconds (short enough that the
robot is still standing in the bare run, whose torques are frozen):

- ``bare``: ``mujoco.mj_step(model, data, nstep=N)`` with the torques of the
  first control tick held constant (no Python in the loop);
- ``backend``: ``MujocoBackend.step`` at the control rate: PD at every
  physics step, communication delay, proprioception and ground-truth monitors.

    python -m benchmarks.sim_bench            # G1 and H1, ~1 min
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import mujoco

from hanoi_tamp import __version__
from hanoi_tamp.backends.mujoco_backend import MujocoBackend
from hanoi_tamp.world.contact_solver import DEFAULT_CONTACT_SOLVER
from hanoi_tamp.world.instance import sample_instance
from wbc.signals import JointTargets

RESULTS = Path(__file__).resolve().parent / "results" / "sim_bench.json"


def measure(robot: str, seed: int, segment: float, repeats: int) -> dict:
    backend = MujocoBackend(sample_instance(seed, robot=robot))
    backend.reset()
    hold = JointTargets.hold(backend.robot.standing_q)
    backend.step(hold)
    model = backend.model
    start = mujoco.MjData(model)
    mujoco.mj_copyData(start, model, backend.data)
    steps = int(round(segment / model.opt.timestep))
    ticks = steps // backend.substeps

    bare, loop = [], []
    for _ in range(repeats):
        data = mujoco.MjData(model)
        mujoco.mj_copyData(data, model, start)
        began = time.perf_counter()
        mujoco.mj_step(model, data, nstep=steps)
        bare.append(steps / (time.perf_counter() - began))

        mujoco.mj_copyData(backend.data, model, start)
        began = time.perf_counter()
        for _ in range(ticks):
            backend.step(hold)
        loop.append(ticks * backend.substeps / (time.perf_counter() - began))
    bare_median, loop_median = statistics.median(bare), statistics.median(loop)
    dt = model.opt.timestep
    return {
        "robot": robot,
        "physics_dt": dt,
        "control_dt": backend.control_dt,
        "segment_seconds": segment,
        "repeats": repeats,
        "bare_steps_per_s": bare_median,
        "backend_steps_per_s": loop_median,
        "bare_real_time_factor": bare_median * dt,
        "backend_real_time_factor": loop_median * dt,
        "backend_over_bare": loop_median / bare_median,
        "bare_all": bare,
        "backend_all": loop,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["g1", "h1"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--segment", type=float, default=1.0, help="simulated seconds per run")
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    rows = [measure(robot, args.seed, args.segment, args.repeats) for robot in args.robots]
    result = {
        "benchmark": "sim",
        "hanoi_tamp": __version__,
        "mujoco": mujoco.__version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "settings": vars(args) | {"out": str(args.out), "contact_solver": DEFAULT_CONTACT_SOLVER},
        "rows": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    for row in rows:
        print(
            f"{row['robot']}: bare mj_step {row['bare_steps_per_s']:.0f} steps/s "
            f"({row['bare_real_time_factor']:.1f}x real time), backend "
            f"{row['backend_steps_per_s']:.0f} steps/s ({row['backend_real_time_factor']:.1f}x), "
            f"ratio {row['backend_over_bare']:.2f}"
        )
    print(f"results: {args.out}")


if __name__ == "__main__":
    main()
