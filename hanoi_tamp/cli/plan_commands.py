"""``hanoi-tamp plan``, ``validate`` and ``planners``: the symbolic layer from the shell."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Annotated

import typer

from hanoi_tamp.cli.errors import EXIT_CODES_HELP, user_errors
from hanoi_tamp.errors import BadInputError
from hanoi_tamp.planning import (
    DEFAULT_PLANNER,
    PlanningProblem,
    SymbolicPlan,
    default_domain_path,
    get_planner,
    hanoi_problem,
    load_goal,
    load_problem,
    load_state,
    plan,
    planner_names,
    validate_plan,
)
from hanoi_tamp.planning.state import ROBOT_START

PLAN_HELP = f"""Find a validated plan for a PDDL problem, a generated Hanoi problem, or a
symbolic state plus a goal.

Examples:

  hanoi-tamp plan --hanoi 3

  hanoi-tamp plan --hanoi 4 --goal l2 --planner recursion --json plan.json

  hanoi-tamp plan domains/box_rearrangement.pddl domains/two_stacks.pddl --optimal

  hanoi-tamp plan --state state.yaml --goal-spec goal.yaml

{EXIT_CODES_HELP}"""


def pddl_name(stem: str) -> str:
    """A PDDL problem name from a file stem (names must start with a letter)."""
    cleaned = re.sub(r"[^A-Za-z0-9-]+", "-", stem).strip("-")
    return f"state-{cleaned}" if cleaned else "state"


def problem_from_options(
    domain: Path | None,
    problem: Path | None,
    hanoi: int | None,
    goal: str,
    start: str,
    robot_at: str,
    state: Path | None,
    goal_spec: Path | None,
    goal_pddl: str | None,
) -> PlanningProblem:
    """The one problem the options describe; BadInputError if they describe none or several."""
    sources = [problem is not None or domain is not None, hanoi is not None, state is not None]
    if sum(sources) != 1:
        raise BadInputError(
            "give exactly one of: DOMAIN PROBLEM, --hanoi N, or --state FILE with a goal"
        )
    if state is None and (goal_spec is not None or goal_pddl is not None):
        raise BadInputError("--goal-spec and --goal-pddl go with --state FILE only")
    if hanoi is not None:
        return hanoi_problem(hanoi, goal=goal, start=start, robot_at=robot_at)
    if state is not None:
        if (goal_spec is None) == (goal_pddl is None):
            raise BadInputError("with --state give exactly one of --goal-spec FILE or --goal-pddl")
        symbolic = load_state(state)
        target = load_goal(goal_spec) if goal_spec is not None else goal_pddl
        return symbolic.to_problem(target, name=pddl_name(state.stem))
    if problem is None:
        # A single positional is the problem; the shipped domain is assumed.
        domain, problem = default_domain_path(), domain
    return load_problem(domain, problem)


def plan_command(
    domain: Annotated[Path | None, typer.Argument(help="PDDL domain file")] = None,
    problem: Annotated[Path | None, typer.Argument(help="PDDL problem file")] = None,
    hanoi: Annotated[int | None, typer.Option(help="generate an N-box Hanoi problem")] = None,
    goal: Annotated[str, typer.Option(help="goal tower of --hanoi")] = "l3",
    start: Annotated[str, typer.Option(help="start tower of --hanoi")] = "l1",
    robot_at: Annotated[
        str, typer.Option(help=f"robot's start for --hanoi: {ROBOT_START} (away) or a tower")
    ] = ROBOT_START,
    state: Annotated[Path | None, typer.Option(help="symbolic state file (JSON/YAML)")] = None,
    goal_spec: Annotated[Path | None, typer.Option(help="goal spec file (JSON/YAML)")] = None,
    goal_pddl: Annotated[str | None, typer.Option(help="goal as PDDL text")] = None,
    planner: Annotated[
        str, typer.Option(help=f"one of: {', '.join(planner_names())}")
    ] = DEFAULT_PLANNER,
    optimal: Annotated[bool, typer.Option(help="use the planner's optimal variant")] = False,
    timeout: Annotated[float | None, typer.Option(help="give up after this many seconds")] = None,
    json_out: Annotated[
        Path | None, typer.Option("--json", help="write the plan in the public JSON format")
    ] = None,
    text_out: Annotated[Path | None, typer.Option("--text", help="write the text form")] = None,
    quiet: Annotated[bool, typer.Option(help="print only the summary line")] = False,
) -> None:
    with user_errors():
        get_planner(planner)  # an unknown name fails before any file is read
        planning_problem = problem_from_options(
            domain, problem, hanoi, goal, start, robot_at, state, goal_spec, goal_pddl
        )
        result = plan(planning_problem, planner=planner, optimal=optimal, timeout=timeout)
        if json_out is not None:
            result.plan.save(json_out.with_suffix(".json") if not json_out.suffix else json_out)
        if text_out is not None:
            text_out.write_text(result.plan.to_text())
        if not quiet:
            typer.echo(result.plan.to_text(), nl=False)
        typer.echo(
            f"{planning_problem.source}: {result.plan.moves} moves, {len(result.plan)} actions, "
            f"planner {result.planner}, {result.seconds:.2f} s, validated"
        )


def validate_command(
    domain: Annotated[Path, typer.Argument(help="PDDL domain file")],
    problem: Annotated[Path, typer.Argument(help="PDDL problem file")],
    plan_file: Annotated[Path, typer.Argument(help="plan: public JSON format or text form")],
) -> None:
    """Check a plan file against a problem with unified-planning's validator.

    Example: hanoi-tamp validate domains/box_rearrangement.pddl domains/hanoi_3.pddl plan.json
    """
    with user_errors():
        planning_problem = load_problem(domain, problem)
        symbolic = SymbolicPlan.load(plan_file)
        validate_plan(planning_problem, symbolic, source=str(plan_file))
        typer.echo(
            f"{plan_file}: valid for {problem} ({symbolic.moves} moves, {len(symbolic)} actions)"
        )


def planners_command() -> None:
    """List the planners and whether each can run here."""
    from hanoi_tamp.planning import hanoi_problem as _hanoi

    probe = _hanoi(1)
    for name in planner_names():
        try:
            get_planner(name).solve(probe)
            status = "available"
        except BadInputError as error:
            status = f"unavailable: {error}"
        typer.echo(f"{name:15s} {status}")


def register(app: typer.Typer) -> None:
    app.command("plan", help=PLAN_HELP)(plan_command)
    app.command("validate", epilog=EXIT_CODES_HELP)(validate_command)
    app.command("planners")(planners_command)
