"""Execution traces: a versioned JSON Lines schema, an incremental writer, a validating reader."""

from hanoi_tamp.trace.reader import Trace, TraceFileError, read_trace
from hanoi_tamp.trace.schema import TRACE_VERSION, EpisodeResult, HeaderRecord, StateSnapshot
from hanoi_tamp.trace.writer import TraceWriter

__all__ = [
    "TRACE_VERSION",
    "EpisodeResult",
    "HeaderRecord",
    "StateSnapshot",
    "Trace",
    "TraceFileError",
    "TraceWriter",
    "read_trace",
]
