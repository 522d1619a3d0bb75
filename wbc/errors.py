"""Errors of the whole-body controller package; messages say what is wrong and what is valid.

``wbc`` imports nothing from ``hanoi_tamp``; the CLI maps :class:`WBCInputError`
to the bad-input exit code.
"""


class WBCInputError(ValueError):
    """Bad input to the controller package: a directive, a program file, a controller name."""


class DirectiveError(WBCInputError):
    """A directive with an out-of-range value, an unknown joint, or conflicting components."""


class ProgramError(WBCInputError):
    """A directive program (file or built-in name) that cannot be used."""
