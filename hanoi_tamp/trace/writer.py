"""Writing a trace: one JSON line per record, flushed as it is written.

Flushing every line means a run that is interrupted (Ctrl-C, a crash, a
killed process) leaves a trace that is complete up to its last event.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import IO

from pydantic import BaseModel


class TraceWriter:
    """Appends records to a JSON Lines file; use it as a listener of the executor.

    Example::

        with TraceWriter("runs/episode.jsonl") as trace:
            trace(HeaderRecord(world="symbolic", planner="pyperplan", ...))
    """

    def __init__(self, path: Path | str, fsync: bool = False):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: IO[str] | None = self.path.open("w", encoding="utf-8")
        self._fsync = fsync
        self.lines = 0

    def __call__(self, record: BaseModel) -> None:
        self.write(record)

    def write(self, record: BaseModel) -> None:
        if self._file is None:
            raise ValueError(f"trace {self.path} is closed")
        self._file.write(record.model_dump_json() + "\n")
        self._file.flush()
        if self._fsync:
            os.fsync(self._file.fileno())
        self.lines += 1

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> TraceWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
