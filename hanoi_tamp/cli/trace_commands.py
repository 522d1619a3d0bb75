"""``hanoi-tamp trace show`` and ``trace plot``: what happened in an episode, from its trace."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hanoi_tamp.cli.errors import user_errors

trace_app = typer.Typer(help="Inspect execution traces (JSON Lines).", no_args_is_help=True)


@trace_app.command("show")
def show_command(
    path: Annotated[Path, typer.Argument(help="trace file written by hanoi-tamp run --trace")],
    states: Annotated[bool, typer.Option(help="print the symbolic state after each action")] = True,
) -> None:
    """Timeline of plans, actions, skill outcomes, replans and the result.

    Example: hanoi-tamp trace show runs/h3.jsonl
    """
    with user_errors():
        from hanoi_tamp.trace import read_trace
        from hanoi_tamp.trace.show import timeline

        typer.echo(timeline(read_trace(path), states=states), nl=False)


@trace_app.command("plot")
def plot_command(
    path: Annotated[Path, typer.Argument(help="trace file")],
    out: Annotated[Path, typer.Option(help="PNG file to write")],
) -> None:
    """Skill timeline plus a top view of the robot's path among the towers, as a PNG.

    Example: hanoi-tamp trace plot runs/h3.jsonl --out runs/h3.png
    """
    with user_errors():
        from hanoi_tamp.trace import read_trace
        from hanoi_tamp.trace.plot import plot_trace

        typer.echo(f"wrote {plot_trace(read_trace(path), out)}")


def register(app: typer.Typer) -> None:
    app.add_typer(trace_app, name="trace")
