"""Several Humanoid Hanoi result sets' survival curves on one chart.

A run of :mod:`benchmarks.hanoi_bench` draws its own settings' curves; runs
made separately (one with randomization, one without, or two commits) are
overlaid here, every setting of every run as its own curve, with the
published final success rates as reference lines.

Usage (also ``hanoi-tamp bench survival``)::

    python -m benchmarks.hanoi_survival runs/nominal runs/dr --out survival.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from benchmarks.hanoi_bench import survival_chart
from benchmarks.hanoi_compare import load_summary
from hanoi_tamp.errors import BadInputError


def curves_of(paths: list[Path], labels: list[str] | None = None) -> list[tuple[str, str, dict]]:
    """``(label, setting, setting summary)`` for every setting of every result set."""
    if labels is not None and len(labels) != len(paths):
        raise BadInputError(
            f"{len(labels)} labels for {len(paths)} result sets; give one --label per set"
        )
    curves = []
    for i, path in enumerate(paths):
        name = labels[i] if labels else path.name
        for setting, s in load_summary(path)["results"].items():
            if not s.get("episodes"):
                continue
            curves.append((f"{name}, {setting} (n={s['episodes']})", setting, s))
    if not curves:
        raise BadInputError(f"no episodes in {', '.join(map(str, paths))}")
    return curves


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", type=Path, nargs="+", help="results directories or summary.json")
    parser.add_argument("--out", type=Path, required=True, help="the chart (.png)")
    parser.add_argument(
        "--label", action="append", help="one per run, in order (default: its name)"
    )
    args = parser.parse_args(argv)
    try:
        curves = curves_of(args.runs, args.label)
    except BadInputError as error:
        print(f"error: {error}", file=sys.stderr)
        return error.exit_code
    survival_chart(curves, args.out)
    for label, _, s in curves:
        print(f"{label}: {100 * s['success_rate']:.0f} % complete")
    print(f"chart: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
