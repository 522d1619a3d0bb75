"""Route geometry of GoTo and GoTo-with-box over Humanoid Hanoi layouts, without physics.

For each instance (base seed + i, the same layouts as the Hanoi benchmark) and each
walk between two towers' standoffs — the robot having come to the first tower from
the origin or from either other tower — the skill backs out of the stack it leaves
(as :class:`skills.goto.GoTo` does) and plans its route to the other standoff.  Each
route is measured: how near it comes to the stack left, the third stack and the
stack walked up to, its waypoints and turns, its length, its planning time.

    python -m benchmarks.route_bench                      # 100 layouts, ~2 min
    python -m benchmarks.route_bench --instances 10 --out /tmp/routes.json
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import statistics
import time
from dataclasses import dataclass
from pathlib import Path

from rich.console import Console
from rich.progress import track
from rich.table import Table

from benchmarks import trials
from hanoi_tamp.world.instance import sample_instance
from skills.base import Obstacle
from skills.goto import BACK_OFF_TIME, GoTo, GoToWithBox
from skills.grip import carry_forward
from skills.routing import segment_distance
from skills.standoff import standoff_pose

RESULTS = Path(__file__).resolve().parent / "results" / "route_bench.json"
BASE_SEED = 1000
STACK_RADIUS = 0.25  # m, a tower's disc when its stack is not seen (the largest box's)
BOX_DEPTH = 0.32  # m, the box the standoffs are computed for
NEAR = (0.20, 0.10)  # m from a stack's disc: a route this close counts as near it


@dataclass(frozen=True)
class Walk:
    """One walk: from the standoff at ``source`` (reached from ``came_from``) to ``target``'s."""

    seed: int
    carrying: bool
    source: str
    target: str
    came_from: str


def _gap(points: list, stack: Obstacle) -> float:
    """Nearest approach of the polyline to the stack's disc (m, negative: it crosses it)."""
    centre = (stack.x, stack.y)
    return min(segment_distance(a, b, centre)[0] for a, b in zip(points, points[1:])) - stack.radius


def _turns(points: list, heading: float, turn_first: float) -> tuple[float, int]:
    """Total heading change along the polyline (rad) and the number of turns in place
    (changes beyond ``turn_first``, which GoTo turns out standing)."""
    total, turns = 0.0, 0
    for a, b in zip(points, points[1:]):
        if math.dist(a, b) < 1e-6:
            continue
        direction = math.atan2(b[1] - a[1], b[0] - a[0])
        change = abs(math.remainder(direction - heading, 2 * math.pi))
        total += change
        turns += change > turn_first
        heading = direction
    return total, turns


def measure(walk: Walk, towers: dict[str, tuple[float, float, float]]) -> dict:
    """Back out of the source stack as GoTo would, plan the route, measure it."""
    skill = GoToWithBox() if walk.carrying else GoTo()
    if walk.carrying:  # the footprint GoTo-with-box takes for a box of BOX_DEPTH
        reach = carry_forward(skill.grip, skill.palm_pitch)
        skill.footprint = max(skill.body.footprint_radius, reach + BOX_DEPTH / 2)
    stacks = {name: Obstacle(name, x, y, STACK_RADIUS) for name, (x, y, _) in towers.items()}
    obstacles = list(stacks.values())
    src, dst = towers[walk.source], towers[walk.target]
    came = (0.0, 0.0) if walk.came_from == "origin" else towers[walk.came_from][:2]
    start = standoff_pose(src[:2], src[2], BOX_DEPTH, came)
    skill.target = standoff_pose(dst[:2], dst[2], BOX_DEPTH, start[:2])
    here = start[:2]
    leaving = skill.stacks_left(start, obstacles)
    angle, distance = skill.way_out(start, leaving, obstacles) if leaving else (math.pi, 0.0)
    distance = min(distance, skill.config.back_speed * BACK_OFF_TIME)
    heading = start[2] + angle
    here = (here[0] + distance * math.cos(heading), here[1] + distance * math.sin(heading))
    began = time.perf_counter()
    waypoints = skill.route((*here, start[2]), obstacles)
    planning = time.perf_counter() - began
    points = [here, *waypoints]
    length = sum(math.dist(a, b) for a, b in zip(points, points[1:]))
    third = next(s for name, s in stacks.items() if name not in (walk.source, walk.target))
    turned, turns = _turns(points, start[2], skill.config.turn_first)
    goal_gap = math.dist(skill.target[:2], (dst[0], dst[1])) - STACK_RADIUS
    return {
        "source_gap": _gap(points, stacks[walk.source]),
        "third_gap": _gap([start[:2], *points], third),  # the back-off too
        "back_off": distance,
        "back_off_sideways": distance > 0 and abs(angle) < 0.5 * math.pi + 1e-9,
        "target_dip": goal_gap - _gap(points, stacks[walk.target]),
        "waypoints": len(waypoints),
        "turns": turns,
        "turned_deg": math.degrees(turned),
        "length": length,
        "detour": length - math.dist(here, skill.target[:2]),
        "planning_ms": planning * 1000,
    }


def walks(instances: int, base_seed: int) -> list[tuple[Walk, dict]]:
    out = []
    for seed in range(base_seed, base_seed + instances):
        instance = sample_instance(seed, n_boxes=3, robot="g1", dr=False)
        towers = {t.name: (t.x, t.y, t.yaw) for t in instance.towers}
        for carrying in (False, True):
            for source, target, came in itertools.product(towers, towers, ["origin", *towers]):
                if source != target and came != source:
                    out.append((Walk(seed, carrying, source, target, came), towers))
    return out


def summarize(rows: list[dict]) -> dict:
    def stats(key: str) -> dict:
        values = sorted(r[key] for r in rows)
        return {
            "min": values[0],
            "p5": values[int(0.05 * (len(values) - 1))],
            "median": statistics.median(values),
            "max": values[-1],
        }

    near = {
        f"{key}_below_{limit:.2f}": sum(r[key] < limit for r in rows)
        for key in ("source_gap", "third_gap")
        for limit in NEAR
    }
    return {
        "routes": len(rows),
        "source_gap": stats("source_gap"),
        "third_gap": stats("third_gap"),
        **near,
        "target_dip_over_3cm": sum(r["target_dip"] > 0.03 for r in rows),
        "back_off": stats("back_off"),
        "back_off_mean": statistics.fmean(r["back_off"] for r in rows),
        "back_offs_sideways": sum(r["back_off_sideways"] for r in rows),
        "waypoints_mean": statistics.fmean(r["waypoints"] for r in rows),
        "waypoints_max": max(r["waypoints"] for r in rows),
        "turns_mean": statistics.fmean(r["turns"] for r in rows),
        "turned_deg_mean": statistics.fmean(r["turned_deg"] for r in rows),
        "length_mean": statistics.fmean(r["length"] for r in rows),
        "length": stats("length"),
        "detour": stats("detour"),
        "detours_over_1m": sum(r["detour"] > 1.0 for r in rows),
        "planning_ms_median": statistics.median(r["planning_ms"] for r in rows),
    }


def table(summary: dict) -> Table:
    t = Table(title="routes between Hanoi standoffs (gaps: m from a stack's disc)")
    t.add_column("")
    for mode in summary:
        t.add_column(mode, justify="right")
    lines = [
        ("routes", "routes", "{:d}"),
        ("nearest to the stack left", "source_gap.min", "{:.3f}"),
        ("routes within 0.20 / 0.10 m of it", "source_gap_below", ""),
        ("nearest to the third stack", "third_gap.min", "{:.3f}"),
        ("routes within 0.20 / 0.10 m of it", "third_gap_below", ""),
        ("nearer the target stack than the goal (>3 cm)", "target_dip_over_3cm", "{:d}"),
        ("back-off (mean, m)", "back_off_mean", "{:.3f}"),
        ("back-off (max, m)", "back_off.max", "{:.3f}"),
        ("back-offs sideways", "back_offs_sideways", "{:d}"),
        ("waypoints (mean)", "waypoints_mean", "{:.2f}"),
        ("turns in place (mean)", "turns_mean", "{:.2f}"),
        ("length (mean, m)", "length_mean", "{:.2f}"),
        ("detour beyond straight (max, m)", "detour.max", "{:.2f}"),
        ("detours over 1 m", "detours_over_1m", "{:d}"),
        ("planning (median, ms)", "planning_ms_median", "{:.1f}"),
    ]
    for label, key, fmt in lines:
        cells = []
        for s in summary.values():
            if key.endswith("_below"):
                cells.append(" / ".join(str(s[f"{key}_{limit:.2f}"]) for limit in NEAR))
            elif "." in key:
                part, stat = key.split(".")
                cells.append(fmt.format(s[part][stat]))
            else:
                cells.append(fmt.format(s[key]))
        t.add_row(label, *cells)
    return t


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=100, help="layouts (default 100)")
    parser.add_argument("--base-seed", type=int, default=BASE_SEED, help="seed of layout 0")
    parser.add_argument("--out", type=Path, default=RESULTS, help="summary JSON")
    args = parser.parse_args(argv)
    if args.instances < 1:
        parser.error("--instances must be at least 1")
    console = Console()
    started = time.perf_counter()
    rows: dict[str, list[dict]] = {"goto": [], "goto_with_box": []}
    for walk, towers in track(walks(args.instances, args.base_seed), description="routes"):
        rows["goto_with_box" if walk.carrying else "goto"].append(measure(walk, towers))
    summary = {mode: summarize(r) for mode, r in rows.items()}
    result = {
        **trials.provenance("route_bench", "benchmarks.route_bench", argv, git=True),
        "settings": {
            "instances": args.instances,
            "base_seed": args.base_seed,
            "stack_radius": STACK_RADIUS,
            "box_depth": BOX_DEPTH,
        },
        "wall_seconds": time.perf_counter() - started,
        "summary": summary,
        "errors": [],
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    console.print(table(summary))
    console.print(f"results: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
