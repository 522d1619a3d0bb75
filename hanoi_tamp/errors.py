"""Exceptions of hanoi-tamp; each carries the CLI exit code it maps to.

Messages are one line: what is wrong, and what would be valid.
"""


class HanoiTampError(Exception):
    """Base class of every error the package raises on purpose."""

    exit_code = 1


class BadInputError(HanoiTampError):
    """A file, option or value given by the user is malformed or refers to unknown things."""

    exit_code = 2


class PddlError(BadInputError):
    """A PDDL domain or problem file does not parse; the message names file and line."""


class PlanFileError(BadInputError):
    """A plan file (JSON or text form) is malformed or names unknown actions/objects."""


class UnknownPlannerError(BadInputError):
    """A planner name that is not registered."""


class PlannerUnavailableError(BadInputError):
    """A known planner whose optional dependency is not installed."""


class PlannerNotApplicableError(BadInputError):
    """The planner cannot handle this kind of problem (e.g. recursion on a non-Hanoi goal)."""


class UnsolvableError(HanoiTampError):
    """The planner reports that the goal cannot be reached (or gave up without a plan)."""

    exit_code = 3

    def __init__(self, message: str, status: str = "unsolvable"):
        super().__init__(message)
        self.status = status


class InvalidPlanError(HanoiTampError):
    """A plan that parses but does not reach the goal from the initial state."""

    exit_code = 4


class RunInterruptedError(HanoiTampError):
    """A long run stopped by Ctrl-C or SIGTERM; what finished was kept (the shell's 130)."""

    exit_code = 130
