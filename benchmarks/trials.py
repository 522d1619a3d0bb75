"""Trial machinery shared by the seeded benchmarks (``wbc_bench``, ``skill_bench``).

A benchmark supplies its trials (frozen dataclasses with ``key`` and
``setting``), a frozen ``Settings`` dataclass (everything besides the trial
that changes its result) and a function running one trial.  This module turns
that into resumable runs: every finished trial is appended as one JSON line to
``<out-dir>/trials.jsonl``; a restart reuses every record there with the same
settings and runs only the rest, over a pool of spawned processes with a
progress bar.  A trial that raises becomes an ``error`` record and the run
goes on.  The summary JSON starts with a provenance header.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import math
import multiprocessing
import os
import platform
import signal
import statistics
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import MISSING, asdict, dataclass, fields
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from hanoi_tamp import __version__

RESULTS = Path(__file__).resolve().parent / "results"
DR_SETTINGS = {"both": (False, True), "on": (True,), "off": (False,)}

RunTrial = Callable[[Any, Any], dict]


# --- command line ---------------------------------------------------------------------
def add_trial_arguments(
    parser: argparse.ArgumentParser,
    scenarios: Sequence[str],
    *,
    trials_help: str,
    dr_default: str,
    quick_help: str,
) -> None:
    """``--scenarios``, ``--trials``, ``--dr``, ``--workers`` and ``--quick``."""
    parser.add_argument("--scenarios", nargs="+", choices=scenarios, default=list(scenarios))
    parser.add_argument("--trials", type=int, help=trials_help)
    parser.add_argument("--dr", choices=tuple(DR_SETTINGS), default=dr_default)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--quick", action="store_true", help=quick_help)


def add_output_arguments(parser: argparse.ArgumentParser, name: str) -> None:
    """``--out`` (the summary JSON) and ``--out-dir`` (where trials.jsonl is kept)."""
    parser.add_argument("--out", type=Path, help=f"summary JSON (results/{name}[_quick].json)")
    parser.add_argument("--out-dir", type=Path, help="where trials.jsonl is kept")


@dataclass(frozen=True)
class Options:
    """The parsed common options, with their defaults filled in."""

    out: Path
    out_dir: Path
    trials: int
    dr_settings: tuple[bool, ...]
    scenarios: list[str]


def resolve_options(
    parser: argparse.ArgumentParser,
    args: argparse.Namespace,
    name: str,
    scenarios: Sequence[str],
    full_trials: int,
) -> Options:
    """Defaults under ``results/`` (``<name>_quick`` with ``--quick``, 2 trials) and checks."""
    stem = f"{name}_quick" if args.quick else name
    n_trials = args.trials if args.trials is not None else (2 if args.quick else full_trials)
    if n_trials < 1 or args.workers < 1:
        parser.error("--trials and --workers must be at least 1")
    return Options(
        out=args.out or RESULTS / f"{stem}.json",
        out_dir=args.out_dir or RESULTS / stem,
        trials=n_trials,
        dr_settings=DR_SETTINGS[args.dr],
        scenarios=[s for s in scenarios if s in args.scenarios],
    )


# --- one trial ------------------------------------------------------------------------
class Seeded:
    """Base of a benchmark's frozen ``Trial`` dataclass: its ``dr`` flag names its setting."""

    dr: bool  # declared by the dataclass

    @property
    def setting(self) -> str:
        return "dr" if self.dr else "nominal"


def run_trial(run: RunTrial, trial, settings) -> dict:
    """``run(trial, settings)`` as a JSON-ready record; an exception becomes an ``error``."""
    began = time.perf_counter()
    record: dict = {
        "key": trial.key,
        **asdict(trial),
        "setting": trial.setting,
        "settings": asdict(settings),
    }
    try:
        record.update(run(trial, settings))
        record["error"] = None
    except Exception as error:  # a crashing trial is a result, not the end of the run
        record["error"] = f"{type(error).__name__}: {' '.join(str(error).split())}"
    record["wall_seconds"] = time.perf_counter() - began
    return record


# --- resumable runs -------------------------------------------------------------------
def load_finished(path: Path, settings) -> dict[str, dict]:
    """Records already in ``path`` for ``settings``, by trial key (torn lines are skipped)."""
    if not path.exists():
        return {}
    finished = {}
    for line in path.read_text().splitlines():
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue  # a line cut short when a run was killed
        matches = isinstance(record, dict) and "key" in record
        if matches and same_settings(record, settings):
            finished[record["key"]] = record
    return finished


# Settings whose default changed after records without them were written, and what those
# records ran with: the contact solver became a setting under noslip, its default since
# became hard-friction (the solver every result since the eighth session was measured with)
RAN_BEFORE_THE_FIELD = {"contact_solver": "noslip"}


def recorded_settings(settings_class, given: dict) -> dict:
    """``given`` (a record's settings) completed with what it ran under for each field of
    ``settings_class`` it lacks: the field's default, or what ran before the field."""
    defaults = {f.name: f.default for f in fields(settings_class) if f.default is not MISSING}
    before = {k: v for k, v in RAN_BEFORE_THE_FIELD.items() if k in defaults}
    return {**defaults, **before, **given}


def same_settings(record: dict, settings) -> bool:
    """Whether ``record`` ran under ``settings`` (a settings dataclass).

    A setting added to the dataclass after the record was written reads as its default
    (fields are only added with the default that reproduces what ran before) unless that
    default has changed since (:data:`RAN_BEFORE_THE_FIELD`).
    """
    given = record.get("settings")
    if not isinstance(given, dict):
        return False
    return recorded_settings(type(settings), given) == asdict(settings)


class TrialLog:
    """Appends one JSON line per finished trial, so a killed run loses only running trials.

    ``code`` (see :func:`code_stamp`) is added to each record: a run resumed in a later
    session may run its remaining trials on other code, and the summary says so.
    """

    def __init__(self, path: Path, code: dict | None = None):
        self.path, self.code = path, code
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.exists() and path.stat().st_size and not path.read_bytes().endswith(b"\n"):
            with path.open("a") as f:
                f.write("\n")  # end a torn last line so the next record starts clean

    def append(self, record: dict) -> None:
        if self.code is not None:
            record.setdefault("code", self.code)
        with self.path.open("a") as f:
            f.write(json.dumps(record) + "\n")


def importable(function: Callable) -> Callable:
    """``function`` from its module imported by name, so spawned workers can import it.

    Under ``python -m benchmarks.x`` the script's functions live in ``__main__``.
    """
    if function.__module__ != "__main__":
        return function
    spec = getattr(sys.modules["__main__"], "__spec__", None)
    if spec is None:
        return function
    return getattr(importlib.import_module(spec.name), function.__qualname__)


class Finished:
    """Collects finished trial records: logs each, advances the progress bar, labels it.

    ``status(records so far)`` (default: the last key) is the label.  Shared by
    :func:`run_all` and by other runners (e.g. a cluster's).
    """

    def __init__(self, log: TrialLog, progress, total: int, status=None):
        self.log, self.progress, self.status = log, progress, status
        self.records: list[dict] = []
        self.task = progress.add_task("trials", total=total)

    def __call__(self, record: dict) -> None:
        self.log.append(record)
        self.records.append(record)
        label = self.status(self.records) if self.status is not None else record["key"]
        self.progress.update(self.task, advance=1, description=label)


def run_all(
    trials: Sequence,
    settings,
    workers: int,
    log: TrialLog,
    progress,
    run_one: Callable[[Any, Any], dict],
    serial: Sequence = (),
    status: Callable[[list[dict]], str] | None = None,
) -> list[dict]:
    """Run ``trials`` on ``workers`` processes, then ``serial`` here one at a time.

    ``run_one(trial, settings)`` returns a trial's record; each is logged as it
    finishes.  ``status(records so far)`` (default: the last key) labels the
    progress bar.  Returns the records in the order they finished.
    """
    done = Finished(log, progress, len(trials) + len(serial), status)

    if workers > 1 and len(trials) > 1:
        worker = importable(run_one)
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(
            min(workers, len(trials)),
            mp_context=context,
            initializer=exit_with_parent,
            initargs=(os.getpid(),),
        ) as pool:
            futures = [pool.submit(worker, t, settings) for t in trials]
            try:
                for future in as_completed(futures):
                    done(future.result())
            except KeyboardInterrupt:
                stop_workers(pool)
                raise
    else:
        for trial in trials:
            done(run_one(trial, settings))
    for trial in serial:
        done(run_one(trial, settings))
    return done.records


def exit_with_parent(parent: int, period: float = 1.0) -> None:
    """In a worker: end this process once ``parent`` (the run's process) is gone.

    A killed run's workers otherwise go on with the trials already handed to them and write
    their traces into the directory a resumed run is using (seen: a torn trace).
    """

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(period)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def stop_workers(pool: ProcessPoolExecutor) -> None:
    """Drop the queued trials and end the running ones (their records are not written).

    ``shutdown`` alone lets every running trial finish first: an episode takes minutes.
    """
    # The executor has no public way to end its workers before Python 3.14; shutdown
    # forgets them, so they are taken first.
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()


@contextlib.contextmanager
def sigterm_interrupts() -> Iterator[None]:
    """Inside: SIGTERM (``kill``) stops the run the way Ctrl-C does."""
    if threading.current_thread() is not threading.main_thread():
        yield  # signal handlers can only be set from the main thread
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    before = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, before)


@dataclass
class Outcome:
    """A resumed run: a record per finished trial asked for (in order), and what was run or
    reused.  ``missing`` trials had not finished when an interrupted run stopped."""

    records: list[dict]
    run: int
    reused: int
    started: float  # time.time() when the run began
    log: Path
    missing: int = 0
    interrupted: bool = False

    def report(self) -> dict:
        """The summary JSON's run fields: wall time, trials run, reused and missing, the
        code they ran on, errors."""
        return {
            "wall_seconds": time.time() - self.started,
            "trials_run": self.run,
            "trials_reused": self.reused,
            "trials_missing": self.missing,
            "interrupted": self.interrupted,
            "trials_by_code": trials_by_code(self.records),
            "errors": [
                {"key": r["key"], "error": r["error"]} for r in self.records if r.get("error")
            ],
        }


def run_resumable(
    trials: Sequence,
    settings,
    out_dir: Path,
    workers: int,
    run_one: Callable[[Any, Any], dict],
    console: Console,
    serial: Callable[[Any], bool] | None = None,
    status: Callable[[list[dict]], str] | None = None,
    runner: Callable[..., list[dict]] | None = None,
    partial_on_interrupt: bool = False,
) -> Outcome:
    """Run the ``trials`` not yet in ``<out_dir>/trials.jsonl`` with a progress bar.

    Trials for which ``serial`` is true run last, one at a time, in this process.
    ``runner`` replaces :func:`run_all` (same arguments), e.g. to run on a cluster.
    ``partial_on_interrupt``: Ctrl-C or SIGTERM ends the run with the trials finished so
    far (``Outcome.interrupted``) instead of raising ``KeyboardInterrupt``.
    """
    log = TrialLog(out_dir / "trials.jsonl", code_stamp())
    finished = load_finished(log.path, settings)
    todo = [t for t in trials if t.key not in finished]
    console.print(
        f"{len(trials)} trials, {len(trials) - len(todo)} already in {log.path}, "
        f"{len(todo)} to run on {workers} workers"
    )
    earlier = set(trials_by_code(finished.values()))
    if todo and earlier - {code_label(log.code)}:
        console.print(
            f"[yellow]note: the {len(finished)} finished trials ran on "
            f"{', '.join(sorted(earlier))}; the rest run on {code_label(log.code)}"
        )
    alone = [t for t in todo if serial is not None and serial(t)]
    pooled = [t for t in todo if not (serial is not None and serial(t))]
    started = time.time()
    interrupted = False
    guard = sigterm_interrupts() if partial_on_interrupt else contextlib.nullcontext()
    try:
        with guard, Progress(console=console, transient=True) as progress:
            new = (runner or run_all)(
                pooled, settings, workers, log, progress, run_one, alone, status
            )
    except KeyboardInterrupt:
        if not partial_on_interrupt:
            raise
        interrupted = True
        # What finished before the interrupt is in the log (the runner's list is lost).
        new = [r for k, r in load_finished(log.path, settings).items() if k not in finished]
    by_key = finished | {r["key"]: r for r in new}
    records = [by_key[t.key] for t in trials if t.key in by_key]
    return Outcome(
        records,
        len(new),
        len(trials) - len(todo),
        started,
        log.path,
        missing=len(trials) - len(records),
        interrupted=interrupted,
    )


# --- the summary JSON -----------------------------------------------------------------
def git_state() -> dict:
    """The commit the benchmark ran at and the files that differed from it (best effort)."""
    import subprocess

    root = Path(__file__).resolve().parent.parent
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.splitlines()
    except (OSError, subprocess.CalledProcessError):
        return {"commit": None, "modified": None}
    return {"commit": commit, "modified": [line[3:] for line in dirty]}


def code_stamp() -> dict:
    """What a trial record says about the code it ran on: the commit, and whether files
    differed from it."""
    state = git_state()
    # Results appended to a committed trials.jsonl do not change the code
    changed = [f for f in state["modified"] or () if not f.startswith("benchmarks/results/")]
    return {"commit": state["commit"], "modified": bool(changed)}


def code_label(code: dict | None) -> str:
    """``code`` as a short label: the commit's first 7 digits, ``+modified`` if dirty."""
    if not code or not code.get("commit"):
        return "unrecorded"
    return code["commit"][:7] + ("+modified" if code.get("modified") else "")


def trials_by_code(records) -> dict[str, int]:
    """How many of ``records`` ran on each code state (see :func:`code_label`)."""
    return dict(Counter(code_label(record.get("code")) for record in records))


# The numerical packages a trial's result depends on besides mujoco: episodes are
# bit-reproducible on one install, and a different wheel of any of them changes them.
RESULT_PACKAGES = ("numpy", "scipy", "qpsolvers", "daqp", "torch")


def package_versions() -> dict[str, str | None]:
    """Installed versions of :data:`RESULT_PACKAGES` (None: not installed)."""
    from importlib import metadata

    versions: dict[str, str | None] = {}
    for name in RESULT_PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def provenance(benchmark: str, module: str, argv: list[str] | None, git: bool = False) -> dict:
    """The header: versions, machine, (git state,) and the command line."""
    import mujoco

    header = {
        "benchmark": benchmark,
        "hanoi_tamp": __version__,
        "mujoco": mujoco.__version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "packages": package_versions(),
    }
    if git:
        header["git"] = git_state()
    header["command"] = f"python -m {module} " + " ".join(argv or sys.argv[1:])
    return header


def write_result(
    out: Path,
    result: dict,
    console: Console,
    tables: Sequence[Table],
    log: Path,
    notes: Sequence[str] = (),
) -> None:
    """Write the summary JSON, then print the tables, ``notes``, errors and where it went."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + "\n")
    for t in tables:
        console.print(t)
    for note in notes:
        console.print(note)
    if result["errors"]:
        console.print(f"{len(result['errors'])} trials raised; first: {result['errors'][0]}")
    console.print(f"results: {out}  (trials: {log})")


def rate(part: int, whole: int) -> float | None:
    """``part / whole``, None for nothing."""
    return part / whole if whole else None


def stats(values: Sequence[float | None]) -> dict | None:
    """Count, mean, median, 95th percentile (nearest rank), min and max of the values
    that are not None; None for none."""
    values = [float(v) for v in values if v is not None]
    if not values:
        return None
    ordered = sorted(values)
    return {
        "n": len(values),
        "mean": statistics.fmean(values),
        "median": statistics.median(values),
        "p95": ordered[min(len(ordered) - 1, math.ceil(0.95 * len(ordered)) - 1)],
        "min": ordered[0],
        "max": ordered[-1],
    }
