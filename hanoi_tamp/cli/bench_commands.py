"""``hanoi-tamp bench``: Humanoid Hanoi, comparisons, the per-skill and recovery benchmarks.

The benchmark code lives in the source tree's ``benchmarks/`` package (an
editable install or a checkout puts it on the path).
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from typing import Annotated

import typer

from hanoi_tamp.cli.errors import user_errors
from hanoi_tamp.errors import HanoiTampError
from hanoi_tamp.planning import DEFAULT_PLANNER, planner_names
from hanoi_tamp.world.contact_solver import CONTACT_SOLVERS, DEFAULT_CONTACT_SOLVER

bench_app = typer.Typer(
    help="Benchmarks: Humanoid Hanoi, comparisons, skills, recovery.", no_args_is_help=True
)


class BenchmarksUnavailableError(HanoiTampError):
    """The ``benchmarks`` package is not importable (an install without the source tree)."""


def _benchmark(module: str):
    try:
        return importlib.import_module(f"benchmarks.{module}")
    except ModuleNotFoundError as error:
        raise BenchmarksUnavailableError(
            f"benchmarks.{module} is not importable ({error}); run from a source checkout "
            "installed with pip install -e ."
        ) from None


@bench_app.command("hanoi")
def hanoi_command(
    out: Annotated[Path, typer.Option(help="results directory (resumed if it has results)")],
    episodes: Annotated[int, typer.Option(help="episodes per setting")] = 100,
    dr: Annotated[bool, typer.Option("--dr", help="with dynamics randomization")] = False,
    both: Annotated[bool, typer.Option("--both", help="with and without randomization")] = False,
    boxes: Annotated[int, typer.Option(help="boxes per tower")] = 3,
    planner: Annotated[
        str, typer.Option(help=f"one of: {', '.join(planner_names())}")
    ] = DEFAULT_PLANNER,
    world: Annotated[str, typer.Option(help="mujoco (physics) or symbolic (no physics)")] = (
        "mujoco"
    ),
    robot: Annotated[str, typer.Option(help="robot spec")] = "g1",
    base_seed: Annotated[int, typer.Option(help="instance i is drawn from base seed + i")] = 1000,
    max_sim_time: Annotated[float, typer.Option(help="simulated seconds per episode")] = 1800.0,
    contact_solver: Annotated[
        str, typer.Option(help=f"the physics' hold on boxes: {', '.join(CONTACT_SOLVERS)}")
    ] = DEFAULT_CONTACT_SOLVER,
    workers: Annotated[int, typer.Option(help="worker processes")] = 2,
    ray: Annotated[
        str | None, typer.Option(help="run on a Ray cluster at this address ('local': here)")
    ] = None,
    traces: Annotated[bool, typer.Option(help="keep every episode's trace")] = True,
) -> None:
    """Run (or resume) the Humanoid Hanoi benchmark; write summary.json, plots and traces.

    Ctrl-C or SIGTERM stops it with a summary of the finished episodes (exit code 130);
    the same command again resumes.

    Example: hanoi-tamp bench hanoi --episodes 100 --both --out runs/hanoi
    """
    with user_errors():
        bench = _benchmark("hanoi_bench")
        settings = bench.Settings(
            boxes=boxes,
            planner=planner,
            world=world,
            robot=robot,
            base_seed=base_seed,
            max_sim_time=max_sim_time,
            contact_solver=contact_solver,
        )
        settings_dr = (False, True) if both else ((True,) if dr else (False,))
        bench.run_benchmark(
            episodes,
            settings_dr,
            settings,
            out,
            workers,
            ray,
            traces,
            command=" ".join(["hanoi-tamp", *sys.argv[1:]]),
        )


@bench_app.command("compare")
def compare_command(
    a: Annotated[Path, typer.Argument(help="results directory or summary.json (before)")],
    b: Annotated[Path, typer.Argument(help="results directory or summary.json (after)")],
    json_out: Annotated[Path | None, typer.Option("--json", help="write it here too")] = None,
) -> None:
    """Two result sets side by side, B - A, and whether the success difference is significant.

    Example: hanoi-tamp bench compare runs/before runs/after
    """
    with user_errors():
        compare = _benchmark("hanoi_compare")
        argv = [str(a), str(b)] + ([] if json_out is None else ["--json", str(json_out)])
        code = compare.main(argv)
        if code:
            raise typer.Exit(code)


@bench_app.command("survival")
def survival_command(
    runs: Annotated[list[Path], typer.Argument(help="results directories or summary.json")],
    out: Annotated[Path, typer.Option(help="the chart to write (.png)")],
    label: Annotated[
        list[str] | None, typer.Option(help="one per run, in order (default: its name)")
    ] = None,
) -> None:
    """Survival curves of several result sets on one chart, with the published rates.

    Example: hanoi-tamp bench survival runs/nominal runs/dr --out survival.png
    """
    with user_errors():
        survival = _benchmark("hanoi_survival")
        argv = [str(r) for r in runs] + ["--out", str(out)]
        for name in label or []:
            argv += ["--label", name]
        code = survival.main(argv)
        if code:
            raise typer.Exit(code)


PASS_THROUGH = {"allow_extra_args": True, "ignore_unknown_options": True}


def _pass_through(module: str, ctx: typer.Context) -> None:
    with user_errors():
        code = _benchmark(module).main(list(ctx.args))
        if code:
            raise typer.Exit(code)


@bench_app.command("skills", context_settings=PASS_THROUGH)
def skills_command(ctx: typer.Context) -> None:
    """The per-skill benchmark; arguments go to python -m benchmarks.skill_bench.

    Example: hanoi-tamp bench skills --quick --dr on
    """
    _pass_through("skill_bench", ctx)


@bench_app.command("recovery", context_settings=PASS_THROUGH)
def recovery_command(ctx: typer.Context) -> None:
    """Recovery from a knocked box, a camera drop-out and pushes, with physics; arguments
    go to python -m benchmarks.recovery_bench.

    Example: hanoi-tamp bench recovery --scenarios knock --seeds 1016
    """
    _pass_through("recovery_bench", ctx)


def register(app: typer.Typer) -> None:
    app.add_typer(bench_app, name="bench")
