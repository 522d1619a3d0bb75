"""Recovery with physics: a knocked box, a camera drop-out at a Pickup, a push in a GoTo.

Each trial is a 3-box Hanoi episode (seeded instance, as ``hanoi_bench``) with
one deliberate disturbance (:mod:`hanoi_tamp.execution.disturbances`); the
executor and the skills are not told of it.  What each scenario must show:

``knock``
    b1 is knocked off its stack (2.5 m/s outward from the towers' middle) 3 s
    into the 4th Pickup (in a plain episode: b1 on b2 at l2 while the robot
    takes b3 at l1).  Passes when the box came down, a replan followed, the
    box was picked up again from where it lay, and the goal was reached.
``dropout``
    The camera misses every tag for 2 s from the start of the 2nd Pickup.
    Passes when that Pickup succeeded (it waits for a fresh detection).
``push-5``, ``push-10``
    A 5 or 10 N·s push on the pelvis, to the robot's left, 3 s into the 3rd
    GoTo (in a plain episode: the walk back to l1 after the second move).
    Passes when the robot did not fall in the 10 s after it.  (10 N·s is the
    walking push of the WBC benchmark, which the controller does not yet
    survive at 0.4 m/s; 5 N·s moves the 35 kg G1's pelvis at about 0.15 m/s.)

Every trial keeps its trace (``hanoi-tamp trace show`` / ``trace plot`` replay
it); results are appended per trial, so a run resumes.

    python -m benchmarks.recovery_bench                        # 4 scenarios x 3 seeds, nominal
    python -m benchmarks.recovery_bench --scenarios knock --seeds 1016 --dr on
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

from rich.console import Console
from rich.table import Table

from benchmarks import trials
from hanoi_tamp.world.contact_solver import CONTACT_SOLVERS, DEFAULT_CONTACT_SOLVER

SCENARIOS = ("knock", "dropout", "push-5", "push-10")
# Seeds whose plain nominal episode completed at b087536 and 9bb38ef.
DEFAULT_SEEDS = (1016, 1017, 1018)
PUSH_WATCH = 10.0  # s after the push in which a fall counts against it


@dataclass(frozen=True)
class Settings:
    max_sim_time: float = 1800.0
    max_replans: int = 8
    contact_solver: str = DEFAULT_CONTACT_SOLVER  # see trials.RAN_BEFORE_THE_FIELD


@dataclass(frozen=True)
class Trial(trials.Seeded):
    scenario: str
    seed: int
    dr: bool
    trace_dir: str

    @property
    def key(self) -> str:
        return f"{self.scenario}/{self.setting}/{self.seed}"


def make_disturbance(scenario: str):
    from hanoi_tamp.execution.disturbances import BlindCamera, KnockBox, PushPelvis

    if scenario == "knock":
        return KnockBox("b1", skill="pickup", occurrence=4, delay=3.0)
    if scenario == "dropout":
        return BlindCamera(2.0, skill="pickup", occurrence=2)
    impulse = float(scenario.removeprefix("push-"))
    return PushPelvis(impulse, math.pi / 2, skill="goto", occurrence=3, delay=3.0)


def run_trial(trial: Trial, settings: Settings) -> dict:
    """One trial as a JSON-ready record (spawned workers import this)."""
    return trials.run_trial(play, trial, settings)


def play(trial: Trial, settings: Settings) -> dict:
    """The disturbed episode, and whether it recovered."""
    from hanoi_tamp.cli.world_commands import make_instance
    from hanoi_tamp.execution import EpisodeGoal, ExecutionConfig, run_episode
    from hanoi_tamp.planning import hanoi_problem

    instance = make_instance(trial.seed, 3, trial.dr, "g1")
    goal = EpisodeGoal.from_problem(hanoi_problem(3))
    config = ExecutionConfig(max_replans=settings.max_replans, max_sim_time=settings.max_sim_time)
    trace = Path(trial.trace_dir) / f"{trial.scenario}_{trial.setting}_{trial.seed}.jsonl"
    trace.parent.mkdir(parents=True, exist_ok=True)
    disturbance = make_disturbance(trial.scenario)
    records: list = []
    result = run_episode(
        instance,
        goal,
        config,
        trace=trace,
        listeners=[records.append],
        disturbances=[disturbance],
        contact_solver=settings.contact_solver,
    )
    check, why = CHECKS[trial.scenario](disturbance, records, result)
    return {
        "success": result.success,
        "reason": result.reason,
        "moves_completed": result.moves_completed,
        "replans": len(result.replans),
        "sim_time": result.sim_time,
        "disturbance": disturbance.describe(),
        "recovered": check,
        "check": why,
        "events": [{"kind": e.kind, "time": e.time, "detail": e.detail} for e in result.events],
        "trace": str(trace),
    }


# --- what each scenario must show -----------------------------------------------------
def _not_applied(disturbance) -> tuple[bool, str] | None:
    if disturbance.applied_at is None:
        return False, "the episode ended before the disturbance was due"
    return None


def check_knock(disturbance, records, result) -> tuple[bool, str]:
    if missing := _not_applied(disturbance):
        return missing
    t0, box = disturbance.applied_at, disturbance.box
    came_down = any(
        e.time >= t0 and e.kind in ("collapse", "drop") and box in e.detail for e in result.events
    )
    replanned = any(r.time >= t0 for r in result.replans)
    picked_again = any(
        r.type == "skill_end"
        and r.time >= t0
        and r.kind == "pickup"
        and r.outcome == "success"
        and r.action.startswith(f"(pickup {box} spot-")
        for r in records
    )
    parts = {
        "came down": came_down,
        "replanned": replanned,
        "picked up again from a spot": picked_again,
        "goal reached": result.success,
    }
    return all(parts.values()), ", ".join(f"{k}: {'yes' if v else 'no'}" for k, v in parts.items())


def check_dropout(disturbance, records, result) -> tuple[bool, str]:
    if missing := _not_applied(disturbance):
        return missing
    start = next(
        (
            r
            for r in records
            if r.type == "skill_start" and r.kind == "pickup" and r.time >= disturbance.applied_at
        ),
        None,
    )
    if start is None:
        return False, "no Pickup started with the drop-out"
    end = next(
        (r for r in records if r.type == "skill_end" and r.invocation == start.invocation), None
    )
    if end is None:
        return False, "the Pickup did not end"
    return end.outcome == "success", f"the Pickup: {end.outcome} {end.reason}".strip()


def check_push(disturbance, records, result) -> tuple[bool, str]:
    if missing := _not_applied(disturbance):
        return missing
    t0 = disturbance.applied_at
    falls = [e for e in result.events if e.kind == "fall" and t0 <= e.time <= t0 + PUSH_WATCH]
    if falls:
        return False, f"fell {falls[0].time - t0:.1f} s after the push"
    return True, f"no fall in the {PUSH_WATCH:g} s after the push"


CHECKS = {
    "knock": check_knock,
    "dropout": check_dropout,
    "push-5": check_push,
    "push-10": check_push,
}


# --- the run ---------------------------------------------------------------------------
def summarize(records: list[dict]) -> dict:
    summary: dict = {}
    for r in records:
        cell = summary.setdefault(r["scenario"], {}).setdefault(
            r["setting"], {"trials": 0, "recovered": 0, "goal_reached": 0, "errors": 0}
        )
        cell["trials"] += 1
        if r.get("error"):
            cell["errors"] += 1
            continue
        cell["recovered"] += bool(r["recovered"])
        cell["goal_reached"] += bool(r["success"])
    return summary


def table(records: list[dict]) -> Table:
    out = Table(title="recovery with physics")
    for column in ("scenario", "setting", "seed", "recovered", "goal", "check / reason"):
        out.add_column(column)
    for r in records:
        if r.get("error"):
            out.add_row(r["scenario"], r["setting"], str(r["seed"]), "error", "", r["error"])
            continue
        goal = "reached" if r["success"] else r["reason"]
        out.add_row(
            r["scenario"],
            r["setting"],
            str(r["seed"]),
            "yes" if r["recovered"] else "no",
            goal,
            r["check"],
        )
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", choices=SCENARIOS, default=list(SCENARIOS))
    parser.add_argument("--seeds", nargs="+", type=int, default=list(DEFAULT_SEEDS))
    parser.add_argument("--dr", choices=tuple(trials.DR_SETTINGS), default="off")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--contact-solver", choices=sorted(CONTACT_SOLVERS), default=DEFAULT_CONTACT_SOLVER
    )
    trials.add_output_arguments(parser, "recovery_bench")
    args = parser.parse_args(argv)
    if args.workers < 1 or any(s < 0 for s in args.seeds):
        parser.error("--workers must be at least 1 and seeds non-negative")
    out = args.out or trials.RESULTS / "recovery_bench.json"
    out_dir = args.out_dir or trials.RESULTS / "recovery_bench"
    settings = Settings(contact_solver=args.contact_solver)
    todo = [
        Trial(scenario, seed, dr, str(out_dir / "traces"))
        for scenario in args.scenarios
        for dr in trials.DR_SETTINGS[args.dr]
        for seed in args.seeds
    ]
    header = trials.provenance("recovery", "benchmarks.recovery_bench", argv, git=True)
    console = Console(width=max(Console().width, 140))
    run = trials.run_resumable(todo, settings, out_dir, args.workers, run_trial, console)
    result = {
        **header,
        "settings": asdict(settings) | {"seeds": args.seeds, "dr": args.dr},
        **run.report(),
        "summary": summarize(run.records),
    }
    trials.write_result(out, result, console, [table(run.records)], run.log)
    return 0


if __name__ == "__main__":
    sys.exit(main())
