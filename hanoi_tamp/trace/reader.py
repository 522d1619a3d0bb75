"""Reading a trace back, validating every line against the schema.

A last line without its newline is what an interrupted writer leaves; it is
dropped (``Trace.truncated``) instead of failing the whole file.  Any other
line that does not validate is an error naming the file and line.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeVar

from pydantic import TypeAdapter, ValidationError

from hanoi_tamp.config_files import describe_validation_error
from hanoi_tamp.errors import BadInputError
from hanoi_tamp.trace.schema import (
    TRACE_VERSION,
    EpisodeResult,
    HeaderRecord,
    Record,
    SummaryRecord,
)

_ADAPTER: TypeAdapter = TypeAdapter(Record)
R = TypeVar("R")


class TraceFileError(BadInputError):
    """A trace file that cannot be read or does not follow the schema."""


@dataclass
class Trace:
    """A validated trace: its header, every record in order, and whether it ends early."""

    path: Path
    header: HeaderRecord
    records: list = field(default_factory=list)
    truncated: bool = False
    """The last line was cut off (the writer was interrupted mid-line)."""

    def of_type(self, cls: type[R]) -> Iterator[R]:
        return (r for r in self.records if isinstance(r, cls))

    @property
    def result(self) -> EpisodeResult | None:
        """The final metrics, or None when the run did not reach its end."""
        summaries = list(self.of_type(SummaryRecord))
        return summaries[-1].result if summaries else None


def parse_record(line: str, where: str = "<record>"):
    """One line → its record model; TraceFileError naming ``where`` otherwise."""
    try:
        data = json.loads(line)
    except json.JSONDecodeError as error:
        raise TraceFileError(f"{where}: not JSON: {error.msg}") from None
    try:
        return _ADAPTER.validate_python(data)
    except ValidationError as error:
        raise TraceFileError(f"{where}: {describe_validation_error(error)}") from None


def read_trace(path: Path | str) -> Trace:
    """Read and validate a JSON Lines trace written by :class:`~hanoi_tamp.trace.TraceWriter`."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise TraceFileError(f"trace file not found: {path}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise TraceFileError(f"cannot read trace file {path}: {error}") from None
    lines = text.split("\n")
    complete, tail = lines[:-1], lines[-1]
    records = []
    for number, line in enumerate(complete, start=1):
        if line.strip():
            records.append(parse_record(line, f"{path}:{number}"))
    truncated = False
    if tail.strip():
        try:
            records.append(parse_record(tail, f"{path}:{len(lines)}"))
        except TraceFileError:
            truncated = True
    if not records or not isinstance(records[0], HeaderRecord):
        raise TraceFileError(f"{path}: a trace starts with a header record; this one does not")
    header = records[0]
    if header.version != TRACE_VERSION:
        raise TraceFileError(
            f"{path}: trace version {header.version}; this build reads version {TRACE_VERSION}"
        )
    return Trace(path, header, records, truncated)
