"""Errors of the executor; each carries the CLI exit code it maps to."""

from __future__ import annotations

from hanoi_tamp.errors import BadInputError, HanoiTampError


class SkillsUnavailableError(HanoiTampError):
    """The physical skill library (``skills.goto``, ``skills.pickup``, ...) cannot be imported."""

    exit_code = 1


class GroundingError(HanoiTampError):
    """A ground action cannot be turned into skill parameters from what is perceived."""


class GoalMismatchError(BadInputError):
    """The goal names boxes or locations the scene does not have."""


class ToolUnavailableError(BadInputError):
    """An optional external program or package (Graphviz, matplotlib) is missing."""
