"""Turning package errors into one line on stderr and the documented exit code."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import typer

from hanoi_tamp.errors import BadInputError, HanoiTampError
from wbc.errors import WBCInputError

EXIT_CODES_HELP = (
    "Exit codes: 0 success, 2 bad input (files, options, planner names), "
    "3 unsolvable goal or planner time-out, 4 plan does not validate."
)


@contextlib.contextmanager
def user_errors() -> Iterator[None]:
    """Inside a command: a HanoiTampError becomes ``error: ...`` and its exit code."""
    try:
        yield
    except HanoiTampError as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(error.exit_code) from None
    except WBCInputError as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(BadInputError.exit_code) from None
