"""``hanoi-tamp run``: one episode from goal to motion, with a live progress line and a summary."""

from __future__ import annotations

import sys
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
    load_problem,
    planner_names,
)
from hanoi_tamp.robots import BUILTIN_ROBOTS, DEFAULT_ROBOT
from hanoi_tamp.world.contact_solver import CONTACT_SOLVERS, DEFAULT_CONTACT_SOLVER

RUN_HELP = f"""Run one episode: plan the goal from what the robot perceives, execute it with
the behaviour tree in MuJoCo, replan when something goes wrong.

The goal is a PDDL problem (DOMAIN PROBLEM, or PROBLEM with the shipped domain),
--hanoi N, or a plan file (--plan, the public JSON format) that is checked
against the perceived state and executed as given (its goal: --hanoi N, the
problem, or by default Hanoi with the plan's boxes).

Examples:

  hanoi-tamp run --hanoi 3 --seed 0 --trace runs/h3.jsonl

  hanoi-tamp run domains/two_stacks.pddl --seed 1 --planner fast-downward

  hanoi-tamp plan --hanoi 3 --json plan.json && hanoi-tamp run --plan plan.json

  hanoi-tamp run --hanoi 3 --world symbolic --trace dry.jsonl   (no physics)

{EXIT_CODES_HELP} 1: the episode ended without reaching the goal (fall, replan budget)."""


def goal_from_options(
    domain: Path | None,
    problem: Path | None,
    hanoi: int | None,
    goal: str,
    plan_file: Path | None,
    start: str = "l1",
) -> tuple[PlanningProblem, SymbolicPlan | None]:
    """The goal's problem and the given plan, if any; BadInputError unless exactly one goal."""
    given = None
    if plan_file is not None:
        given = SymbolicPlan.load(plan_file)
        given.metadata["source"] = str(plan_file)
    has_files = domain is not None or problem is not None
    if has_files and hanoi is not None:
        raise BadInputError("give one goal: DOMAIN PROBLEM or --hanoi N, not both")
    if hanoi is not None:
        return hanoi_problem(hanoi, goal=goal, start=start), given
    if has_files:
        if problem is None:
            domain, problem = default_domain_path(), domain
        return load_problem(domain, problem), given
    if given is not None:
        boxes = {a.args[0] for a in given.actions if a.name != "locomotion"}
        if not boxes:
            raise BadInputError(f"{plan_file}: the plan moves no boxes; give --hanoi N as well")
        return hanoi_problem(len(boxes), goal=goal, start=start), given
    raise BadInputError("give a goal: DOMAIN PROBLEM, --hanoi N, or --plan FILE")


class ProgressLine:
    """A one-line live display (action, move k of n, sim time) on a terminal; silent otherwise."""

    def __init__(self) -> None:
        from rich.console import Console

        self.console = Console(stderr=True)
        self.live = None
        self.action = "starting"
        self.move = ""
        if self.console.is_terminal:
            from rich.live import Live

            self.live = Live("", console=self.console, refresh_per_second=4, transient=True)
            self.live.start()

    def __call__(self, record) -> None:
        if self.live is None:
            return
        kind = getattr(record, "type", "")
        if kind == "action_start":
            self.action = f"{record.index}/{record.total} {record.action}"
            self.move = f"move {record.move} of {record.moves_total}"
        elif kind == "replan":
            self.action = f"replanning after {record.cause}"
        elif kind not in ("state", "skill_start"):
            return
        self.live.update(f"{self.action} · {self.move} · sim {record.time:6.1f} s")

    def close(self) -> None:
        if self.live is not None:
            self.live.stop()


def summary_text(result, trace: Path | None) -> str:
    from hanoi_tamp.trace.show import summary_line

    lines = [summary_line(result)]
    counts = result.skill_counts()
    if counts:
        lines.append(
            "skills: " + ", ".join(f"{k} {ok}/{n} ok" for k, (ok, n) in sorted(counts.items()))
        )
    for replan in result.replans:
        lines.append(f"replan at {replan.time:.1f} s after {replan.cause}: {replan.detail}")
    if result.final_state is not None:
        lines.append(f"final state: {result.final_state.describe()}")
    if trace is not None:
        lines.append(f"trace: {trace}")
    return "\n".join(lines)


def run_command(
    domain: Annotated[Path | None, typer.Argument(help="PDDL domain file (or the problem)")] = None,
    problem: Annotated[Path | None, typer.Argument(help="PDDL problem file")] = None,
    hanoi: Annotated[int | None, typer.Option(help="an N-box Hanoi goal")] = None,
    goal: Annotated[str, typer.Option(help="goal tower of --hanoi")] = "l3",
    plan_file: Annotated[
        Path | None, typer.Option("--plan", help="execute this plan (public JSON format)")
    ] = None,
    planner: Annotated[
        str, typer.Option(help=f"one of: {', '.join(planner_names())}")
    ] = DEFAULT_PLANNER,
    seed: Annotated[int | None, typer.Option(help="sample the instance (default 0)")] = None,
    instance: Annotated[Path | None, typer.Option(help="instance JSON file")] = None,
    dr: Annotated[bool, typer.Option(help="dynamics randomization (with --seed)")] = False,
    robot: Annotated[
        str, typer.Option(help=f"built-in robot ({', '.join(BUILTIN_ROBOTS)}) or a spec file")
    ] = DEFAULT_ROBOT,
    trace: Annotated[Path | None, typer.Option(help="write a JSON Lines trace here")] = None,
    video: Annotated[Path | None, typer.Option(help="record an MP4 here (physics only)")] = None,
    max_replans: Annotated[int, typer.Option(min=0, help="replan budget")] = 8,
    max_sim_time: Annotated[float, typer.Option(help="simulated seconds before giving up")] = 1800,
    world: Annotated[
        str, typer.Option(help="mujoco (physics) or symbolic (fast stand-in, no physics)")
    ] = "mujoco",
    contact_solver: Annotated[
        str, typer.Option(help=f"the physics' hold on boxes: {', '.join(CONTACT_SOLVERS)}")
    ] = DEFAULT_CONTACT_SOLVER,
) -> None:
    with user_errors():
        from hanoi_tamp.cli.world_commands import make_instance
        from hanoi_tamp.execution import EpisodeGoal, ExecutionConfig, run_episode
        from hanoi_tamp.world.instance import HanoiInstance

        get_planner(planner)
        if world not in ("mujoco", "symbolic"):
            raise BadInputError(f"unknown world {world!r}; valid: mujoco, symbolic")
        if seed is not None and instance is not None:
            raise BadInputError("give at most one of --seed S or --instance FILE")
        if video is not None and world != "mujoco":
            raise BadInputError("--video needs --world mujoco")
        planning_problem, given = goal_from_options(domain, problem, hanoi, goal, plan_file)
        episode_goal = EpisodeGoal.from_problem(planning_problem)
        if instance is not None:
            chosen = HanoiInstance.load(instance)
        else:
            chosen = make_instance(seed or 0, len(episode_goal.boxes), dr, robot)
        config = ExecutionConfig(
            planner=planner, max_replans=max_replans, max_sim_time=max_sim_time
        )
        progress = ProgressLine()
        try:
            result = run_episode(
                chosen,
                episode_goal,
                config,
                world=world,
                plan_given=given,
                trace=trace,
                video=video,
                listeners=[progress],
                command=["hanoi-tamp", *sys.argv[1:]],
                contact_solver=contact_solver,
            )
        finally:
            progress.close()
        typer.echo(summary_text(result, trace))
        if video is not None:
            typer.echo(f"video: {video}")
        if not result.success:
            typer.echo(f"error: episode failed: {result.reason}", err=True)
            raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    app.command("run", help=RUN_HELP)(run_command)
