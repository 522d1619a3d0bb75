"""Planning time and plan length for Hanoi N = 3..8, for every planner and optimal variant.

Each (planner, N) is solved ``--repeats`` times under a per-problem time
budget; the median wall time is reported.  Once a planner misses the budget
at some N it is not tried on larger N: that N is where it stops scaling.

    python -m benchmarks.planning_bench                 # full run, ~5 min
    python -m benchmarks.planning_bench --max-boxes 4 --repeats 1 --budget 10
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from hanoi_tamp import __version__
from hanoi_tamp.errors import HanoiTampError, UnsolvableError
from hanoi_tamp.planning import get_planner, hanoi_problem, planner_names

RESULTS = Path(__file__).resolve().parent / "results" / "planning_bench.json"


def variants() -> list[tuple[str, bool]]:
    """(planner, optimal) pairs: every planner, plus its optimal variant where it has one."""
    pairs = []
    for name in planner_names():
        pairs.append((name, False))
        planner = get_planner(name)
        if planner.has_optimal and name != "recursion":  # recursion is already minimal
            pairs.append((name, True))
    return pairs


def run(min_boxes: int, max_boxes: int, repeats: int, budget: float) -> list[dict]:
    rows: list[dict] = []
    pairs = variants()
    with Progress(transient=True) as progress:
        task = progress.add_task("planning", total=len(pairs) * (max_boxes - min_boxes + 1))
        for name, optimal in pairs:
            planner = get_planner(name)
            label = f"{name}-opt" if optimal else name
            stopped = False
            for n in range(min_boxes, max_boxes + 1):
                progress.update(task, description=f"{label} N={n}")
                row = {"planner": label, "boxes": n, "status": "skipped"}
                if not stopped:
                    row = _measure(planner, label, optimal, n, repeats, budget)
                    stopped = row["status"] != "solved"
                rows.append(row)
                progress.advance(task)
    return rows


def _measure(planner, label: str, optimal: bool, n: int, repeats: int, budget: float) -> dict:
    problem = hanoi_problem(n)
    times, lengths, moves = [], set(), set()
    status = "solved"
    for _ in range(repeats):
        start = time.perf_counter()
        try:
            result = planner.solve(problem, optimal=optimal, timeout=budget)
        except UnsolvableError as error:
            status = error.status
            break
        except HanoiTampError as error:
            status = f"error: {error}"
            break
        times.append(time.perf_counter() - start)  # search + clean-up + validation
        lengths.add(len(result.plan))
        moves.add(result.plan.moves)
    row = {"planner": label, "boxes": n, "status": status, "repeats": len(times)}
    if times:
        row.update(
            median_seconds=statistics.median(times),
            min_seconds=min(times),
            max_seconds=max(times),
            actions=sorted(lengths),
            moves=sorted(moves),
            minimal_moves=2**n - 1,
        )
    return row


def table(rows: list[dict]) -> Table:
    out = Table(title="Hanoi planning: median wall time (s) / moves (minimal 2^N - 1)")
    boxes = sorted({r["boxes"] for r in rows})
    out.add_column("planner")
    for n in boxes:
        out.add_column(f"N={n}", justify="right")
    for label in dict.fromkeys(r["planner"] for r in rows):
        cells = []
        for n in boxes:
            row = next(r for r in rows if r["planner"] == label and r["boxes"] == n)
            if row["status"] == "solved":
                cells.append(f"{row['median_seconds']:.2f} / {','.join(map(str, row['moves']))}")
            else:
                cells.append(row["status"])
        out.add_row(label, *cells)
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--min-boxes", type=int, default=3)
    parser.add_argument("--max-boxes", type=int, default=8)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--budget", type=float, default=60.0, help="seconds per solve")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    started = time.time()
    rows = run(args.min_boxes, args.max_boxes, args.repeats, args.budget)
    result = {
        "benchmark": "planning",
        "hanoi_tamp": __version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "settings": vars(args) | {"out": str(args.out)},
        "wall_seconds": time.time() - started,
        "rows": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    console = Console(width=max(Console().width, 110))
    console.print(table(rows))
    console.print(f"results: {args.out}")


if __name__ == "__main__":
    main()
