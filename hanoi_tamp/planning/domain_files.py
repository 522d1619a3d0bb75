"""Where the shipped PDDL domain and example problems live (source tree or installed wheel)."""

from __future__ import annotations

from pathlib import Path

DOMAIN_FILE_NAME = "box_rearrangement.pddl"


def domains_dir() -> Path:
    """The folder with the shipped domain and example problems.

    In a wheel the files are packaged as ``hanoi_tamp/_domains``; in a source
    checkout (editable install) they stay in the top-level ``domains/``.
    """
    package_dir = Path(__file__).resolve().parent.parent
    for candidate in (package_dir / "_domains", package_dir.parent / "domains"):
        if (candidate / DOMAIN_FILE_NAME).is_file():
            return candidate
    raise FileNotFoundError(f"cannot find {DOMAIN_FILE_NAME} next to {package_dir}")


def default_domain_path() -> Path:
    """The box-rearrangement domain that every generated problem uses."""
    return domains_dir() / DOMAIN_FILE_NAME


def example_problems() -> dict[str, Path]:
    """Example problem files shipped with the package, by stem name."""
    return {p.stem: p for p in sorted(domains_dir().glob("*.pddl")) if p.name != DOMAIN_FILE_NAME}
