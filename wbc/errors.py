"""Errors of the whole-body controller; messages say what is wrong and what would be valid."""


class DirectiveError(ValueError):
    """A directive with an out-of-range value, an unknown joint, or conflicting components."""
