"""The Humanoid Hanoi benchmark: seeded episodes, survival, failures, pose errors, speed.

Episode ``i`` plays the instance ``sample_instance(base_seed + i)`` (default
base seed :data:`BASE_SEED`; with ``--dr`` the instance also draws the
published dynamics randomization), moving every box from ``l1`` to ``l3``
with the chosen planner.  Every run of the same arguments sees the same
instances.  Episodes run in worker processes (or on a Ray cluster); each
finished episode is appended to ``<out>/trials.jsonl`` and keeps its trace
under ``<out>/traces/``, so an interrupted run resumes where it stopped.
``<out>/summary.json`` and the plots are rewritten at the end of every run.

Usage (also ``hanoi-tamp bench hanoi``)::

    python -m benchmarks.hanoi_bench --episodes 100 --out runs/hanoi          # no DR
    python -m benchmarks.hanoi_bench --episodes 100 --dr --out runs/hanoi_dr  # with DR
    python -m benchmarks.hanoi_bench --episodes 4 --world symbolic --out /tmp/h  # dry run

See ``docs/benchmark.md`` for what each metric means.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from benchmarks import trials
from hanoi_tamp.world.contact_solver import CONTACT_SOLVERS, DEFAULT_CONTACT_SOLVER

BASE_SEED = 1000
"""Instance ``i`` of a run is drawn from seed ``BASE_SEED + i``."""

PUBLISHED = {"nominal": 0.70, "dr": 0.49}
"""Complete-task success of the published system in simulation (Humanoid Hanoi paper)."""

GOAL_TOWER, START_TOWER = "l3", "l1"
CAUSES = ("fall", "drop", "collapse", "rule violation", "timeout", "perception", "skill")


@dataclass(frozen=True)
class Settings:
    """Everything besides the episode index that changes an episode's result."""

    boxes: int = 3
    planner: str = "pyperplan"
    world: str = "mujoco"
    robot: str = "g1"
    base_seed: int = BASE_SEED
    max_sim_time: float = 1800.0
    max_replans: int = 8
    contact_solver: str = DEFAULT_CONTACT_SOLVER  # see trials.RAN_BEFORE_THE_FIELD


@dataclass(frozen=True)
class Episode(trials.Seeded):
    index: int
    dr: bool
    trace_dir: str | None = None

    @property
    def key(self) -> str:
        return f"{self.setting}/{self.index}"


def skills_per_move() -> int:
    """GoTo, Pickup, GoTo-with-box, Place."""
    return 4


def n_moves(boxes: int) -> int:
    return 2**boxes - 1


# --- one episode ------------------------------------------------------------------------
def run_episode_trial(episode: Episode, settings: Settings) -> dict:
    """Play one episode; the record has what the metrics need (JSON-ready)."""
    from hanoi_tamp.cli.world_commands import make_instance
    from hanoi_tamp.execution import EpisodeGoal, ExecutionConfig, run_episode
    from hanoi_tamp.planning import hanoi_problem

    seed = settings.base_seed + episode.index
    instance = make_instance(seed, settings.boxes, episode.dr, settings.robot)
    goal = EpisodeGoal.from_problem(hanoi_problem(settings.boxes, goal=GOAL_TOWER))
    config = ExecutionConfig(
        planner=settings.planner,
        max_replans=settings.max_replans,
        max_sim_time=settings.max_sim_time,
    )
    trace = None
    if episode.trace_dir is not None:
        trace = Path(episode.trace_dir) / f"{episode.setting}_{episode.index:04d}.jsonl"
        trace.parent.mkdir(parents=True, exist_ok=True)
    began = time.perf_counter()
    result = run_episode(
        instance,
        goal,
        config,
        world=settings.world,
        trace=trace,
        contact_solver=settings.contact_solver,
    )
    wall = time.perf_counter() - began
    skills = [
        {
            "kind": s.kind,
            "action": s.action,
            "outcome": s.outcome,
            "reason": s.reason,
            "duration": s.end - s.start,
        }
        for s in result.skills
    ]
    events = [{"kind": e.kind, "time": e.time, "detail": e.detail} for e in result.events]
    record = {
        "seed": seed,
        "success": result.success,
        "reason": result.reason,
        "moves_completed": result.moves_completed,
        "skills_succeeded": plan_skills_succeeded(skills),
        "skills": skills,
        "replans": len(result.replans),
        "events": events,
        "sim_time": result.sim_time,
        "episode_wall": wall,
        "trace": None if trace is None else str(trace),
        "pose_error": final_pose_error(trace, instance, settings.boxes) if trace else None,
        "place_errors": place_errors(trace) if trace else None,
    }
    record["failure"] = None if result.success else classify_failure(record)
    return record


def plan_skills_succeeded(skills: list[dict]) -> int:
    """Successful skill runs that were plan steps (not the executor's looking around)."""
    from hanoi_tamp.execution.executor import LOOK_AROUND

    look = str(LOOK_AROUND)
    return sum(s["outcome"] == "success" and s.get("action") != look for s in skills)


def final_pose_error(trace: Path, instance, boxes: int) -> dict | None:
    """Per box: (dx, dy, dyaw) of its last true pose against the ideal goal tower.

    The ideal tower stands on the goal tower's marker, largest box at the bottom,
    every box at the marker's yaw (modulo 90°: a square box turned a quarter is
    the same placement; the trace's yaw is the footprint's, steady for a box rolled
    onto a side).  None when the trace holds no true box poses (symbolic).
    """
    from hanoi_tamp.trace.reader import read_trace
    from hanoi_tamp.trace.schema import StateSampleRecord

    samples = [r for r in read_trace(trace).of_type(StateSampleRecord) if r.boxes_true]
    if not samples:
        return None
    last = samples[-1].boxes_true
    tower = instance.tower(GOAL_TOWER)
    errors = {}
    for box in instance.boxes[:boxes]:
        if box.name not in last:
            continue
        x, y, _, yaw = last[box.name]
        rel = math.remainder(yaw - tower.yaw, math.pi / 2)
        errors[box.name] = (x - tower.x, y - tower.y, rel)
    return errors


# The placed box's pose is read this long after its Place ends (state samples come at 2 Hz).
PLACE_SETTLE_S = 0.3


def place_errors(trace: Path) -> list[dict]:
    """Per successful Place: the placed box's true pose against its true target, once down.

    The target of ``putdown(box, loc)`` is the tower's marker; of ``stack(box, under, loc)``,
    ``under``'s true pose at the same moment.  ``dx``/``dy`` are in world axes (m),
    ``dyaw`` modulo 90° (rad).  Empty when the trace has no true box poses (symbolic).
    """
    from hanoi_tamp.trace.reader import read_trace
    from hanoi_tamp.trace.schema import SkillEndRecord, StateSampleRecord

    records = read_trace(trace).records
    header = records[0]  # the reader makes sure the first is the header
    samples = [r for r in records if isinstance(r, StateSampleRecord) and r.boxes_true]
    errors = []
    for end in records:
        if not isinstance(end, SkillEndRecord) or end.kind != "place" or end.outcome != "success":
            continue
        verb, box, *rest = end.action.strip("()").split()
        after = next((s for s in samples if s.time >= end.time + PLACE_SETTLE_S), None)
        if after is None and samples and samples[-1].time >= end.time:
            after = samples[-1]  # the episode ended with this Place: its last sample
        if after is None or box not in after.boxes_true:
            continue
        if verb == "stack":
            if rest[0] not in after.boxes_true:
                continue
            tx, ty, _, tyaw = after.boxes_true[rest[0]]
        elif rest and rest[0] in header.locations:
            tx, ty, tyaw = header.locations[rest[0]]
        else:
            continue
        x, y, _, yaw = after.boxes_true[box]
        errors.append(
            {
                "onto": "box" if verb == "stack" else "floor",
                "dx": x - tx,
                "dy": y - ty,
                "dyaw": math.remainder(yaw - tyaw, math.pi / 2),
            }
        )
    return errors


def classify_failure(record: dict) -> dict:
    """Which skill the episode ended in and why (the first matching cause of :data:`CAUSES`)."""
    kinds = [e["kind"] for e in record["events"]]
    reason = record["reason"].lower()
    if "fall" in kinds or "fell" in reason:
        cause = "fall"
    elif "drop" in kinds:
        cause = "drop"
    elif "collapse" in kinds:
        cause = "collapse"
    elif "rule_violation" in kinds:
        cause = "rule violation"
    elif "timeout" in reason or "time budget" in reason or "sim time" in reason:
        cause = "timeout"
    elif "perceiv" in reason or "not seen" in reason:
        cause = "perception"
    else:
        cause = "skill"
    failed = [s for s in record["skills"] if s["outcome"] != "success"]
    last = record["skills"][-1] if record["skills"] else None
    skill = (failed[-1] if failed else last or {"kind": "none"})["kind"]
    return {"skill": skill, "cause": cause}


# --- metrics ------------------------------------------------------------------------------
def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float] | None:
    """95 % Wilson score interval of a success rate (well-behaved at 0 and n)."""
    if n == 0:
        return None
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def survival(progress: list[int], points: int) -> list[float]:
    """Share of episodes that got at least ``k`` far, for ``k = 1 .. points``."""
    n = len(progress)
    return [sum(p >= k for p in progress) / n if n else 0.0 for k in range(1, points + 1)]


def _mean_std(values: list[float]) -> dict | None:
    if not values:
        return None
    array = np.asarray(values, dtype=float)
    return {"mean": float(array.mean()), "std": float(array.std()), "n": len(values)}


def summarize_setting(records: list[dict], boxes: int) -> dict:
    """The metrics of one setting (nominal or DR) over its episodes."""
    valid = [r for r in records if not r.get("error")]
    n = len(valid)
    wins = sum(r["success"] for r in valid)
    moves, skill_points = n_moves(boxes), n_moves(boxes) * skills_per_move()
    # An episode that reached the goal survived every point, however many replans it took.
    skill_progress = [skill_points if r["success"] else r["skills_succeeded"] for r in valid]
    move_progress = [moves if r["success"] else r["moves_completed"] for r in valid]
    failures = [r["failure"] for r in valid if r.get("failure")]
    errors = {"x_m": [], "y_m": [], "yaw_rad": []}
    for r in valid:
        if r["success"] and r.get("pose_error"):
            for dx, dy, dyaw in r["pose_error"].values():
                errors["x_m"].append(abs(dx))
                errors["y_m"].append(abs(dy))
                errors["yaw_rad"].append(abs(dyaw))
    walls = [r["episode_wall"] for r in valid]
    sims = [r["sim_time"] for r in valid]
    places = [e for r in valid for e in _recorded_place_errors(r)]
    return {
        "episodes": n,
        "errors": len(records) - n,
        "successes": wins,
        "success_rate": wins / n if n else None,
        "success_ci95": wilson_interval(wins, n),
        "survival_per_skill": survival(skill_progress, skill_points),
        "survival_per_move": survival(move_progress, moves),
        "moves_completed": dict(sorted(Counter(move_progress).items())),
        "moves_completed_mean": float(np.mean(move_progress)) if n else None,
        "failures_by_skill": dict(Counter(f["skill"] for f in failures).most_common()),
        "failures_by_cause": dict(Counter(f["cause"] for f in failures).most_common()),
        "final_pose_error": {k: _mean_std(v) for k, v in errors.items()},
        "place_error": {
            onto: {
                "distance_m": _mean_std(
                    [math.hypot(e["dx"], e["dy"]) for e in places if e["onto"] == onto]
                ),
                "yaw_rad": _mean_std([abs(e["dyaw"]) for e in places if e["onto"] == onto]),
            }
            for onto in ("floor", "box")
        },
        "episode_wall_s": _mean_std(walls),
        "real_time_factor": sum(sims) / sum(walls) if walls and sum(walls) > 0 else None,
    }


def _recorded_place_errors(record: dict) -> list[dict]:
    """A record's Place errors; from its trace when it was written before they were kept."""
    if record.get("place_errors") is not None:
        return record["place_errors"]
    trace = record.get("trace")
    return place_errors(Path(trace)) if trace and Path(trace).is_file() else []


def summarize(records: list[dict], settings: Settings) -> dict:
    by_setting: dict[str, list[dict]] = {}
    for r in records:
        by_setting.setdefault(r["setting"], []).append(r)
    return {s: summarize_setting(rs, settings.boxes) for s, rs in sorted(by_setting.items())}


# --- output -----------------------------------------------------------------------------
def running_status(records: list[dict]) -> str:
    """The progress bar's label: episodes done and the success rate so far."""
    done = [r for r in records if not r.get("error")]
    wins = sum(r["success"] for r in done)
    return f"success {wins}/{len(done)}" if done else "episodes"


def table(summary: dict) -> Table:
    out = Table(title="Humanoid Hanoi")
    for column in ("setting", "episodes", "success (95 % CI)", "moves", "top failure", "RTF"):
        out.add_column(column)
    for setting, s in summary.items():
        ci = s["success_ci95"]
        rate = "-" if s["success_rate"] is None else f"{100 * s['success_rate']:.0f} %"
        if ci:
            rate += f" ({100 * ci[0]:.0f}-{100 * ci[1]:.0f})"
        causes = s["failures_by_cause"]
        top = next(iter(causes.items()), None)
        rtf = s["real_time_factor"]
        out.add_row(
            setting,
            str(s["episodes"]),
            rate,
            "-" if s["moves_completed_mean"] is None else f"{s['moves_completed_mean']:.1f}",
            "-" if top is None else f"{top[0]} ({top[1]})",
            "-" if rtf is None else f"{rtf:.1f}×",
        )
    return out


SETTING_COLORS = {"nominal": "tab:blue", "dr": "tab:red"}


def survival_chart(curves: list[tuple[str, str, dict]], path: Path) -> Path:
    """The cumulative-success curves ``(label, setting, setting summary)`` on one chart,
    with the published final success of each setting drawn as a dashed line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    # One colour per setting when each has one curve; one per curve when runs are overlaid.
    settings = [setting for _, setting, _ in curves]
    own_colors = len(set(settings)) == len(settings)
    palette = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (label, setting, s) in enumerate(curves):
        color = SETTING_COLORS.get(setting) if own_colors else palette[i % len(palette)]
        curve = [1.0, *s["survival_per_skill"]]  # every episode starts
        ax.step(range(len(curve)), [100 * v for v in curve], where="post", color=color, label=label)
    for setting in dict.fromkeys(settings):
        published = PUBLISHED.get(setting)
        if published is not None:
            ax.axhline(
                100 * published,
                ls="--",
                lw=1,
                color=SETTING_COLORS.get(setting, "grey"),
                label=f"published final success, {setting}",
            )
    ax.set(
        xlabel="skill invocation",
        ylabel="episodes still succeeding (%)",
        ylim=(0, 102),
        title="Humanoid Hanoi: success after each skill",
    )
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot(summary: dict, out_dir: Path) -> list[Path]:
    """``survival.png`` (the cumulative-success curve) and ``failures.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves = [(f"hanoi-tamp, {k} (n={s['episodes']})", k, s) for k, s in summary.items()]
    paths = [survival_chart(curves, out_dir / "survival.png")]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, field, title in zip(
        axes,
        ("failures_by_skill", "failures_by_cause"),
        ("failures per skill", "failures per cause"),
    ):
        names = sorted({k for s in summary.values() for k in s[field]})
        width = 0.8 / max(1, len(summary))
        for i, (setting, s) in enumerate(summary.items()):
            ax.bar(
                [j + i * width for j in range(len(names))],
                [s[field].get(k, 0) for k in names],
                width,
                label=setting,
                color=SETTING_COLORS.get(setting),
            )
        ax.set_xticks([j + 0.4 - width / 2 for j in range(len(names))], names, rotation=20)
        ax.set(title=title, ylabel="episodes")
        ax.legend(fontsize=8)
    fig.tight_layout()
    paths.append(out_dir / "failures.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    return paths


# --- the run ----------------------------------------------------------------------------
def ray_runner(address: str):
    """A :func:`trials.run_all` replacement that runs the episodes as Ray tasks."""

    def run(items, settings, workers, log, progress, run_one, serial=(), status=None):
        import ray

        if not ray.is_initialized():
            if address == "local":
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
            else:
                ray.init(address=address, log_to_driver=False)
        remote = ray.remote(run_one)
        done = trials.Finished(log, progress, len(items) + len(serial), status)
        pending = [remote.remote(item, settings) for item in [*items, *serial]]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                done(ray.get(ref))
        return done.records

    return run


def run_one(episode: Episode, settings: Settings) -> dict:
    """One episode as a trial record (spawned workers and Ray tasks import this)."""
    return trials.run_trial(run_episode_trial, episode, settings)


def run_benchmark(
    episodes: int,
    dr_settings: tuple[bool, ...],
    settings: Settings,
    out_dir: Path,
    workers: int = 1,
    ray_address: str | None = None,
    keep_traces: bool = True,
    console: Console | None = None,
    argv: list[str] | None = None,
    command: str | None = None,
) -> dict:
    """Run (or resume) the benchmark into ``out_dir``; return the summary JSON written there.

    ``command`` is recorded as the command line (default: the ``python -m`` form of ``argv``).
    """
    from hanoi_tamp.errors import BadInputError, RunInterruptedError
    from hanoi_tamp.planning.planners import get_planner
    from hanoi_tamp.world.contact_solver import get_contact_solver

    if episodes < 1 or workers < 1:
        raise BadInputError("--episodes and --workers must be at least 1")
    if settings.world not in ("mujoco", "symbolic"):
        raise BadInputError(f"unknown world {settings.world!r}; valid: mujoco, symbolic")
    get_planner(settings.planner)  # an unknown planner fails here, before any episode
    get_contact_solver(settings.contact_solver)  # and so does an unknown contact solver
    console = console or Console()
    out_dir.mkdir(parents=True, exist_ok=True)
    trace_dir = str(out_dir / "traces") if keep_traces else None
    todo = [Episode(i, dr, trace_dir) for dr in dr_settings for i in range(episodes)]
    runner = ray_runner(ray_address) if ray_address else None
    # Provenance before the run: the code the episodes run is the code as it starts.
    header = trials.provenance("hanoi", "benchmarks.hanoi_bench", argv, git=True)
    if command is not None:
        header["command"] = command
    outcome = trials.run_resumable(
        todo,
        settings,
        out_dir,
        workers,
        run_one,
        console,
        status=running_status,
        runner=runner,
        partial_on_interrupt=True,
    )
    summary = summarize(outcome.records, settings)
    result = {
        **header,
        "settings": {**settings.__dict__, "episodes": episodes},
        "published_success": PUBLISHED,
        **outcome.report(),
        "results": summary,
    }
    plots = plot(summary, out_dir)
    trials.write_result(
        out_dir / "summary.json",
        result,
        console,
        [table(summary)],
        outcome.log,
        notes=[f"plots: {', '.join(str(p) for p in plots)}"],
    )
    if outcome.interrupted:
        raise RunInterruptedError(
            f"interrupted with {outcome.missing} of {len(todo)} episodes unfinished; "
            f"{out_dir / 'summary.json'} covers the other {len(outcome.records)}; "
            "run the same command again to resume"
        )
    return result


def resummarize(out_dir: Path, console: Console | None = None) -> dict:
    """Recompute ``summary.json`` and the plots from ``trials.jsonl`` without running anything.

    The run's own provenance and settings are kept; ``resummarized`` records the code
    that computed the metrics now.
    """
    import json

    from hanoi_tamp.errors import BadInputError

    console = console or Console()
    try:
        previous = json.loads((out_dir / "summary.json").read_text())
        lines = (out_dir / "trials.jsonl").read_text().splitlines()
    except FileNotFoundError as error:
        raise BadInputError(f"no benchmark run in {out_dir}: {error.filename} is missing") from None
    wanted = {k: v for k, v in previous["settings"].items() if k != "episodes"}
    settings = Settings(**trials.recorded_settings(Settings, wanted))
    records = [r for r in map(json.loads, lines) if trials.same_settings(r, settings)]
    summary = summarize(records, settings)
    result = previous | {"results": summary, "resummarized": trials.git_state()}
    plots = plot(summary, out_dir)
    (out_dir / "summary.json").write_text(json.dumps(result, indent=1) + "\n")
    console.print(table(summary))
    console.print(f"plots: {', '.join(str(p) for p in plots)}")
    return result


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--dr", action="store_true", help="with dynamics randomization")
    parser.add_argument("--both", action="store_true", help="with and without randomization")
    parser.add_argument("--boxes", type=int, default=3)
    parser.add_argument("--planner", default="pyperplan")
    parser.add_argument("--world", default="mujoco", help="mujoco (physics) or symbolic")
    parser.add_argument("--robot", default="g1")
    parser.add_argument("--base-seed", type=int, default=BASE_SEED)
    parser.add_argument("--max-sim-time", type=float, default=1800.0)
    parser.add_argument(
        "--contact-solver",
        default=DEFAULT_CONTACT_SOLVER,
        choices=tuple(CONTACT_SOLVERS),
        help="the physics' hold on boxes (see docs/world.md)",
    )
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--ray", metavar="ADDRESS", help="run on a Ray cluster ('local': here)")
    parser.add_argument("--no-traces", action="store_true", help="keep no episode traces")
    parser.add_argument("--out", type=Path, required=True, help="results directory")
    parser.add_argument(
        "--summarize-only", action="store_true", help="recompute summary and plots of --out"
    )


def main(argv: list[str] | None = None) -> int:
    from hanoi_tamp.errors import HanoiTampError

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    settings = Settings(
        boxes=args.boxes,
        planner=args.planner,
        world=args.world,
        robot=args.robot,
        base_seed=args.base_seed,
        max_sim_time=args.max_sim_time,
        contact_solver=args.contact_solver,
    )
    dr = (False, True) if args.both else ((True,) if args.dr else (False,))
    try:
        if args.summarize_only:
            resummarize(args.out)
            return 0
        run_benchmark(
            args.episodes,
            dr,
            settings,
            args.out,
            args.workers,
            args.ray,
            not args.no_traces,
            argv=argv,
        )
    except HanoiTampError as error:
        print(f"error: {error}", file=sys.stderr)
        return error.exit_code
    return 0


if __name__ == "__main__":
    sys.exit(main())
