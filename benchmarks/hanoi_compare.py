"""Two Humanoid Hanoi result sets side by side: success, survival, pose errors, speed.

Each side is a results directory of :mod:`benchmarks.hanoi_bench` (or its
``summary.json``).  For every setting both have, the success rates are
compared with a two-sided two-proportion z-test (pooled); a difference counts
as significant at p < 0.05.  Where both directories keep their ``trials.jsonl``
and ran some of the same seeds (the same instances), those episodes are also
compared pairwise: McNemar's exact test on the seeds that succeeded on one side
only, which are listed.  A paired test sees a change that ten or twenty points
of unpaired noise would hide.

Usage (also ``hanoi-tamp bench compare A B``)::

    python -m benchmarks.hanoi_compare runs/before runs/after
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from rich.console import Console
from rich.table import Table

from hanoi_tamp.errors import BadInputError

SIGNIFICANCE = 0.05


def load_summary(path: Path) -> dict:
    """A ``summary.json`` (given, or inside the given directory); BadInputError if unreadable."""
    file = path / "summary.json" if path.is_dir() else path
    try:
        data = json.loads(file.read_text())
    except FileNotFoundError:
        raise BadInputError(f"no benchmark results at {file}") from None
    except json.JSONDecodeError as error:
        raise BadInputError(f"{file} is not a results JSON: {error}") from None
    if not isinstance(data, dict) or "results" not in data:
        raise BadInputError(f"{file} has no 'results'; give a hanoi benchmark summary")
    return data


def two_proportion_p(wins_a: int, n_a: int, wins_b: int, n_b: int) -> float | None:
    """Two-sided p-value that both success rates are the same (pooled z-test)."""
    if n_a == 0 or n_b == 0:
        return None
    pooled = (wins_a + wins_b) / (n_a + n_b)
    variance = pooled * (1 - pooled) * (1 / n_a + 1 / n_b)
    if variance == 0:
        return 1.0
    z = (wins_a / n_a - wins_b / n_b) / math.sqrt(variance)
    return math.erfc(abs(z) / math.sqrt(2))


def mcnemar_p(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p-value: the discordant pairs split as a fair coin would."""
    n = only_a + only_b
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(min(only_a, only_b) + 1)) / 2**n
    return min(1.0, 2 * tail)


def load_outcomes(path: Path) -> dict[str, dict[int, bool]]:
    """Success per seed per setting from a results directory's ``trials.jsonl`` ({} if none).

    A seed recorded twice (a run resumed after a change of settings) keeps its last record.
    """
    log = (path if path.is_dir() else path.parent) / "trials.jsonl"
    if not log.is_file():
        return {}
    out: dict[str, dict[int, bool]] = {}
    for number, line in enumerate(log.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
            out.setdefault(record["setting"], {})[int(record["seed"])] = bool(record["success"])
        except (json.JSONDecodeError, KeyError, TypeError, ValueError):
            raise BadInputError(
                f"{log} line {number} is not a hanoi benchmark trial record"
            ) from None
    return out


def paired(a: dict[int, bool], b: dict[int, bool]) -> dict | None:
    """The seeds both sides ran: how many, both/neither succeeded, which flipped, McNemar p."""
    seeds = sorted(set(a) & set(b))
    if not seeds:
        return None
    only_a = [s for s in seeds if a[s] and not b[s]]
    only_b = [s for s in seeds if b[s] and not a[s]]
    p = mcnemar_p(len(only_a), len(only_b))
    return {
        "seeds": len(seeds),
        "first_seed": seeds[0],
        "last_seed": seeds[-1],
        "both": sum(a[s] and b[s] for s in seeds),
        "neither": sum(not a[s] and not b[s] for s in seeds),
        "only_a": only_a,
        "only_b": only_b,
        "p_value": p,
        "significant": p < SIGNIFICANCE,
    }


def _mean(stat: dict | None) -> float | None:
    return None if stat is None else stat["mean"]


def compare(a: dict, b: dict, outcomes: tuple[dict, dict] = ({}, {})) -> dict:
    """Per setting in both: each side's figures, B - A, the success test and, where both
    sides' per-seed ``outcomes`` (:func:`load_outcomes`) share seeds, the paired test."""
    out = {}
    for setting in sorted(set(a["results"]) & set(b["results"])):
        sa, sb = a["results"][setting], b["results"][setting]
        p = two_proportion_p(sa["successes"], sa["episodes"], sb["successes"], sb["episodes"])
        row = {"p_value": p, "significant": p is not None and p < SIGNIFICANCE}
        figures = {
            "success_rate": (sa["success_rate"], sb["success_rate"]),
            "moves_completed_mean": (sa["moves_completed_mean"], sb["moves_completed_mean"]),
            "pose_error_x_m": (
                _mean(sa["final_pose_error"]["x_m"]),
                _mean(sb["final_pose_error"]["x_m"]),
            ),
            "pose_error_y_m": (
                _mean(sa["final_pose_error"]["y_m"]),
                _mean(sb["final_pose_error"]["y_m"]),
            ),
            "pose_error_yaw_rad": (
                _mean(sa["final_pose_error"]["yaw_rad"]),
                _mean(sb["final_pose_error"]["yaw_rad"]),
            ),
            "episode_wall_s": (_mean(sa["episode_wall_s"]), _mean(sb["episode_wall_s"])),
            "real_time_factor": (sa["real_time_factor"], sb["real_time_factor"]),
        }
        moves = zip(sa["survival_per_move"], sb["survival_per_move"])
        for k, (va, vb) in enumerate(moves, start=1):
            figures[f"survival_after_move_{k}"] = (va, vb)
        for name, (va, vb) in figures.items():
            diff = None if va is None or vb is None else vb - va
            row[name] = {"a": va, "b": vb, "b_minus_a": diff}
        row["episodes"] = {"a": sa["episodes"], "b": sb["episodes"]}
        row["paired"] = paired(outcomes[0].get(setting, {}), outcomes[1].get(setting, {}))
        out[setting] = row
    if not out:
        raise BadInputError(
            f"the result sets share no setting (A: {', '.join(a['results']) or 'none'}; "
            f"B: {', '.join(b['results']) or 'none'})"
        )
    return out


def _fmt(value) -> str:
    if value is None:
        return "-"
    return f"{value:+.3g}" if isinstance(value, float) and value < 0 else f"{value:.3g}"


def tables(result: dict, names: tuple[str, str]) -> list[Table]:
    out = []
    for setting, row in result.items():
        p = row["p_value"]
        verdict = "significant" if row["significant"] else "not significant"
        t = Table(title=f"{setting}: B - A success, unpaired p = {_fmt(p)} ({verdict})")
        for column in ("metric", f"A {names[0]}", f"B {names[1]}", "B - A"):
            t.add_column(column)
        t.add_row("episodes", str(row["episodes"]["a"]), str(row["episodes"]["b"]), "")
        for name, cell in row.items():
            if isinstance(cell, dict) and "b_minus_a" in cell:
                t.add_row(name, _fmt(cell["a"]), _fmt(cell["b"]), _fmt(cell["b_minus_a"]))
        out.append(t)
        pairs = row["paired"]
        if pairs is not None:
            verdict = "significant" if pairs["significant"] else "not significant"
            t = Table(
                title=f"{setting}, paired on {pairs['seeds']} shared seeds "
                f"({pairs['first_seed']}-{pairs['last_seed']}): McNemar p = "
                f"{_fmt(pairs['p_value'])} ({verdict})"
            )
            for column in ("outcome", "episodes", "seeds"):
                t.add_column(column)
            t.add_row("both succeeded", str(pairs["both"]), "")
            t.add_row("neither", str(pairs["neither"]), "")
            for side, key in (("A", "only_a"), ("B", "only_b")):
                seeds = pairs[key]
                t.add_row(f"only {side} succeeded", str(len(seeds)), " ".join(map(str, seeds)))
            out.append(t)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("a", type=Path)
    parser.add_argument("b", type=Path)
    parser.add_argument("--json", type=Path, help="also write the comparison here")
    args = parser.parse_args(argv)
    try:
        outcomes = (load_outcomes(args.a), load_outcomes(args.b))
        result = compare(load_summary(args.a), load_summary(args.b), outcomes)
    except BadInputError as error:
        print(f"error: {error}", file=sys.stderr)
        return error.exit_code
    console = Console()
    for t in tables(result, (str(args.a), str(args.b))):
        console.print(t)
    if args.json:
        args.json.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
