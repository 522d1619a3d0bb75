"""Shared fixtures: paths to the shipped domain and examples."""

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DOMAINS = REPO / "domains"


@pytest.fixture
def domain_path() -> Path:
    return DOMAINS / "box_rearrangement.pddl"


@pytest.fixture
def example(request) -> Path:
    return DOMAINS / f"{request.param}.pddl"
