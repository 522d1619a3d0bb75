"""``hanoi-tamp bt show``: the behaviour tree the executor would run for a plan."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Annotated

import typer

from hanoi_tamp.cli.errors import user_errors
from hanoi_tamp.planning import DEFAULT_PLANNER, planner_names

bt_app = typer.Typer(help="Show behaviour trees of plans.", no_args_is_help=True)


@bt_app.command("show")
def show_command(
    domain: Annotated[Path | None, typer.Argument(help="PDDL domain file (or the problem)")] = None,
    problem: Annotated[Path | None, typer.Argument(help="PDDL problem file")] = None,
    hanoi: Annotated[int | None, typer.Option(help="an N-box Hanoi goal")] = None,
    goal: Annotated[str, typer.Option(help="goal tower of --hanoi")] = "l3",
    plan_file: Annotated[Path | None, typer.Option("--plan", help="plan file")] = None,
    planner: Annotated[
        str, typer.Option(help=f"one of: {', '.join(planner_names())}")
    ] = DEFAULT_PLANNER,
    dot: Annotated[Path | None, typer.Option(help="also write Graphviz dot text here")] = None,
    png: Annotated[Path | None, typer.Option(help="also render a PNG (needs Graphviz)")] = None,
) -> None:
    """Print the tree for the plan of a goal (planned from the problem's initial state).

    Example: hanoi-tamp bt show --hanoi 2
    """
    with user_errors():
        from hanoi_tamp.cli.run_commands import goal_from_options
        from hanoi_tamp.execution import build_tree, tree_dot, tree_text
        from hanoi_tamp.execution.errors import ToolUnavailableError
        from hanoi_tamp.planning import plan, validate_plan

        if png is not None and shutil.which("dot") is None:
            raise ToolUnavailableError(
                "--png needs Graphviz's dot program on PATH (apt-get install graphviz); "
                "--dot FILE writes the tree without it"
            )
        planning_problem, given = goal_from_options(domain, problem, hanoi, goal, plan_file)
        if given is not None:
            validate_plan(planning_problem, given, source=str(plan_file))
            chosen = given
        else:
            chosen = plan(planning_problem, planner=planner).plan
        root = build_tree(chosen)
        typer.echo(tree_text(root), nl=False)
        if dot is not None:
            dot.write_text(tree_dot(root))
            typer.echo(f"wrote {dot}")
        if png is not None:
            import pydot

            (graph,) = pydot.graph_from_dot_data(tree_dot(root))
            png.parent.mkdir(parents=True, exist_ok=True)
            graph.write_png(str(png))
            typer.echo(f"wrote {png}")


def register(app: typer.Typer) -> None:
    app.add_typer(bt_app, name="bt")
