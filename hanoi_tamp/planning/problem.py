"""Reading PDDL into unified-planning problems, with one-line errors naming file and line."""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import unified_planning.model as up_model
from unified_planning.io import PDDLReader
from unified_planning.shortcuts import get_environment

from hanoi_tamp.errors import BadInputError, PddlError
from hanoi_tamp.planning.domain_files import default_domain_path

# unified-planning prints a credits banner on every engine start; not for our users.
get_environment().credits_stream = None

_LINE_RE = re.compile(r"line:?\s*(\d+)", re.IGNORECASE)


@dataclass
class PlanningProblem:
    """A parsed problem together with where it came from.

    ``source`` names the problem for messages and traces (a path, or e.g.
    ``"<hanoi-3>"`` for a generated one); ``problem_text`` is the PDDL text
    when it is known, so a generated problem can be written out.
    """

    up_problem: up_model.Problem
    domain_path: Path
    source: str
    problem_text: str | None = None

    @property
    def name(self) -> str:
        return self.up_problem.name


def _one_line(error: BaseException) -> str:
    text = " ".join(str(error).split())
    return text or type(error).__name__


def _describe(label: str, error: BaseException) -> str:
    """`file:line: message` for a reader error; pyparsing and UP report lines differently."""
    lineno = getattr(error, "lineno", None)
    message = _one_line(error)
    if lineno is None:
        match = _LINE_RE.search(message)
        lineno = int(match.group(1)) if match else None
    where = f"{label}:{lineno}" if lineno is not None else label
    return f"{where}: {message}"


def _read_text(path: Path, what: str) -> str:
    try:
        return path.read_text()
    except FileNotFoundError:
        raise BadInputError(f"{what} file not found: {path}") from None
    except (IsADirectoryError, UnicodeDecodeError, PermissionError) as error:
        raise BadInputError(f"cannot read {what} file {path}: {_one_line(error)}") from None


def parse_pddl(domain_text: str, problem_text: str | None) -> up_model.Problem:
    """The unified-planning problem of PDDL texts (the domain alone when no problem)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return PDDLReader().parse_problem_string(domain_text, problem_text)


def parse_problem_text(
    problem_text: str,
    source: str,
    domain_path: Path | str | None = None,
) -> PlanningProblem:
    """Parse PDDL problem text against a domain file (the shipped domain by default).

    Raises :class:`PddlError` naming the domain or the problem (``source``)
    and the line of the first error.
    """
    domain_path = Path(domain_path) if domain_path is not None else default_domain_path()
    domain_text = _read_text(domain_path, "domain")
    # Parse the domain alone first, so an error in it is not blamed on the problem.
    try:
        parse_pddl(domain_text, None)
    except Exception as error:  # the reader raises pyparsing, SyntaxError and UP errors
        raise PddlError(_describe(str(domain_path), error)) from None
    try:
        up_problem = parse_pddl(domain_text, problem_text)
    except Exception as error:
        raise PddlError(_describe(source, error)) from None
    return PlanningProblem(up_problem, domain_path, source, problem_text)


def load_problem(domain_path: Path | str, problem_path: Path | str) -> PlanningProblem:
    """Parse a domain file and a problem file."""
    problem_path = Path(problem_path)
    text = _read_text(problem_path, "problem")
    return parse_problem_text(text, str(problem_path), domain_path)
