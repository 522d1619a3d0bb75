"""Shared fixtures and helpers: paths to the shipped domain and examples, the CLI runner."""

from pathlib import Path

import pytest
from typer.testing import CliRunner

from hanoi_tamp.cli.main import app

REPO = Path(__file__).resolve().parent.parent
DOMAINS = REPO / "domains"
DOMAIN = str(DOMAINS / "box_rearrangement.pddl")

runner = CliRunner()


def invoke(*args):
    """Run ``hanoi-tamp ARGS...`` in-process."""
    return runner.invoke(app, [str(a) for a in args])


def one_error_line(result):
    """The single ``error: ...`` line a failed command printed on stderr."""
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ")
    return lines[0]


@pytest.fixture
def domain_path() -> Path:
    return DOMAINS / "box_rearrangement.pddl"


@pytest.fixture
def example(request) -> Path:
    return DOMAINS / f"{request.param}.pddl"
