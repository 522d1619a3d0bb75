"""unified-planning engines run in one child process with a fixed hash seed.

Pyperplan grounds and searches over sets of strings, and the order of a set of
strings follows Python's per-process hash seed.  The same problem can then get
a different, equally valid plan in another process — measured: a replan after
a dropped box got a 4-move plan under one ``PYTHONHASHSEED`` and a 6-move plan
under another, and two runs of the same seeded episode ended differently
although their physics agreed to the last bit up to that replan.  Searching in
a child started with ``PYTHONHASHSEED=0`` makes the plan a function of the
problem alone.  The child is started on first use and kept for the life of the
parent (it takes about a second to import unified-planning); a search's time limit
counts from the request, after the child's imports; a search that runs past
it is stopped by killing the child, and the next search starts a new one.

The protocol is one JSON object per line each way: a request names the
engine, its parameters and the PDDL texts; the reply carries the actions, or
why there are none.
"""

from __future__ import annotations

import atexit
import contextlib
import json
import os
import queue
import subprocess
import sys
import tempfile
import threading
import warnings
from typing import IO, Any

HASH_SEED = "0"
STARTUP_TIMEOUT = 120.0  # s for the child to import unified-planning and its engines


class EngineProcessError(RuntimeError):
    """The planning process died or answered something that is not a reply."""


class EngineProcess:
    """A child process that runs unified-planning engines on request."""

    def __init__(self) -> None:
        self._process: subprocess.Popen[str] | None = None
        self._replies: queue.Queue[str | None] = queue.Queue()
        self._stderr: IO[str] | None = None

    def _start(self) -> subprocess.Popen[str]:
        env = {**os.environ, "PYTHONHASHSEED": HASH_SEED}
        # The child's stderr goes to a file: engines are chatty, and its tail
        # explains a crash.  The file lives as long as the child (closed in close()).
        self._stderr = tempfile.TemporaryFile("w+")  # noqa: SIM115
        process = subprocess.Popen(
            [sys.executable, "-m", "hanoi_tamp.planning.engine_process"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self._stderr,
            env=env,
            text=True,
            bufsize=1,
        )
        self._replies = queue.Queue()
        threading.Thread(target=_pump, args=(process.stdout, self._replies), daemon=True).start()
        self._process = process
        # Wait for the child's imports here, so a search's time limit counts the search only.
        try:
            ready = self._replies.get(timeout=STARTUP_TIMEOUT)
        except queue.Empty:
            # Seen on a machine whose cores were busy with other work at a higher priority
            self.close()
            raise EngineProcessError(
                f"the planning process did not get ready within {STARTUP_TIMEOUT:.0f} s "
                "(is the machine overloaded?)"
            ) from None
        if ready is None or json.loads(ready).get("status") != "ready":
            tail = self._stderr_tail()
            self.close()
            raise EngineProcessError(f"the planning process did not start: {tail}")
        return process

    def request(self, message: dict[str, Any], timeout: float | None) -> dict[str, Any] | None:
        """Send one request; its reply, or None when ``timeout`` seconds pass first."""
        if self._process is not None and self._process.poll() is not None:
            self.close()  # it died since the last request
        process = self._process or self._start()
        assert process.stdin is not None
        try:
            process.stdin.write(json.dumps(message) + "\n")
            process.stdin.flush()
        except BrokenPipeError:
            raise EngineProcessError(
                f"the planning process exited: {self._stderr_tail()}"
            ) from None
        try:
            line = self._replies.get(timeout=timeout)
        except queue.Empty:
            self.close()
            return None
        if line is None:
            tail = self._stderr_tail()
            self.close()
            raise EngineProcessError(f"the planning process exited: {tail}")
        return json.loads(line)

    def _stderr_tail(self) -> str:
        if self._stderr is None:
            return "(no output)"
        self._stderr.seek(0)
        lines = [line.strip() for line in self._stderr.read().splitlines() if line.strip()]
        return lines[-1] if lines else "(no output)"

    def close(self) -> None:
        """Stop the child (it is started again on the next request)."""
        if self._process is not None:
            if self._process.poll() is None:
                self._process.kill()
            self._process.wait()
            for stream in (self._process.stdin, self._process.stdout):
                if stream is not None:
                    stream.close()
            self._process = None
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None


def _pump(stream: IO[str], replies: queue.Queue[str | None]) -> None:
    for line in stream:
        replies.put(line)
    replies.put(None)


_shared: EngineProcess | None = None


def shared_engine_process() -> EngineProcess:
    """The process every unified-planning search of this interpreter goes to."""
    global _shared
    if _shared is None:
        _shared = EngineProcess()
        atexit.register(_shared.close)
    return _shared


# --- the child ---------------------------------------------------------------


def _solve(message: dict[str, Any]) -> dict[str, Any]:
    from unified_planning.engines import PlanGenerationResultStatus
    from unified_planning.shortcuts import OneshotPlanner

    from hanoi_tamp.planning.plan import SymbolicPlan
    from hanoi_tamp.planning.problem import parse_pddl

    problem = parse_pddl(message["domain"], message["problem"])
    try:
        planner = OneshotPlanner(name=message["engine"], params=message["params"])
    except Exception as error:
        return {"status": "unavailable", "message": " ".join(str(error).split())}
    with planner:
        result = planner.solve(problem)
    solved = (
        PlanGenerationResultStatus.SOLVED_SATISFICING,
        PlanGenerationResultStatus.SOLVED_OPTIMALLY,
    )
    if result.status not in solved or result.plan is None:
        return {"status": "unsolvable", "plan_status": result.status.name.lower()}
    actions = SymbolicPlan.from_up(result.plan).actions
    return {"status": "ok", "actions": [[a.name, list(a.args)] for a in actions]}


def _compare_pyperplan_predicates_by_value() -> None:
    """Give pyperplan's ``Predicate`` a hash and equality by name and signature.

    Pyperplan keeps an action's effects in sets of ``Predicate`` objects, which hash by
    identity, so their order follows where the objects happen to lie in memory and not
    the hash seed: with ``PYTHONHASHSEED=0`` the same replan (a dropped box's spot and an
    empty tower equally good for b1) got b1 set down on ``l1`` in 2 of 5 fresh processes
    and on ``spot-b3`` in 3, and a Hanoi DR episode (seed 1030) went differently from
    there in two runs of the same code.  Compared by value, the order is the seed's."""
    from pyperplan.pddl import pddl

    def key(predicate) -> tuple:
        return (predicate.name, repr(predicate.signature))

    pddl.Predicate.__hash__ = lambda self: hash(key(self))
    pddl.Predicate.__eq__ = lambda self, other: (
        isinstance(other, pddl.Predicate) and key(self) == key(other)
    )


def _serve() -> None:
    # Replies go to the real stdout only; anything an engine prints goes to stderr.
    replies = os.fdopen(os.dup(sys.stdout.fileno()), "w", buffering=1)
    sys.stdout = sys.stderr
    warnings.simplefilter("ignore")
    import unified_planning.shortcuts  # noqa: F401  (the imports a search would wait for)

    import hanoi_tamp.planning.problem  # noqa: F401

    with contextlib.suppress(ImportError):
        _compare_pyperplan_predicates_by_value()
        import up_pyperplan  # noqa: F401
    replies.write(json.dumps({"status": "ready"}) + "\n")
    for line in sys.stdin:
        try:
            reply = _solve(json.loads(line))
        except Exception as error:  # reported to the parent, which raises it
            reply = {"status": "error", "message": f"{type(error).__name__}: {error}"}
        replies.write(json.dumps(reply) + "\n")


if __name__ == "__main__":
    _serve()
