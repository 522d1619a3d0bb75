"""Entry point of the ``hanoi-tamp`` console script."""

from __future__ import annotations

import logging

import typer

from hanoi_tamp import __version__
from hanoi_tamp.cli import (
    bench_commands,
    bt_commands,
    plan_commands,
    run_commands,
    trace_commands,
    wbc_commands,
    world_commands,
)

app = typer.Typer(
    name="hanoi-tamp",
    help="Humanoid box rearrangement from PDDL goals: plan, execute, inspect.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
plan_commands.register(app)
world_commands.register(app)
wbc_commands.register(app)
run_commands.register(app)
trace_commands.register(app)
bt_commands.register(app)
bench_commands.register(app)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"hanoi-tamp {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    verbose: bool = typer.Option(False, "--verbose", "-v", help="log progress details"),
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="print the version"
    ),
) -> None:
    logging.basicConfig(
        level=logging.INFO if verbose else logging.WARNING, format="%(levelname)s %(message)s"
    )


def main() -> None:
    app()
