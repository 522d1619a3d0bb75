"""A trace as a picture: the skill timeline above a top view of the robot's path and the towers."""

from __future__ import annotations

from pathlib import Path

from hanoi_tamp.execution.errors import ToolUnavailableError
from hanoi_tamp.trace.reader import Trace
from hanoi_tamp.trace.schema import ReplanRecord, SkillEndRecord, StateSampleRecord

LANES = ("goto", "goto_with_box", "pickup", "place")
COLOURS = {"success": "tab:green", "failure": "tab:red", "timeout": "tab:orange"}


def plot_trace(trace: Trace, out: Path | str) -> Path:
    """Write a PNG with the skill timeline and the top view; returns the path."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise ToolUnavailableError("trace plot needs matplotlib: pip install matplotlib") from None
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    skills = list(trace.of_type(SkillEndRecord))
    samples = list(trace.of_type(StateSampleRecord))
    fig, (timeline, top) = plt.subplots(
        2, 1, figsize=(9, 10), gridspec_kw={"height_ratios": [1, 2.4]}
    )
    lanes = list(LANES) + sorted({s.kind for s in skills} - set(LANES))
    for skill in skills:
        lane = lanes.index(skill.kind)
        timeline.broken_barh(
            [(skill.start, max(skill.duration, 0.05))],
            (lane - 0.35, 0.7),
            facecolors=COLOURS.get(skill.outcome, "tab:gray"),
            edgecolors="black",
            linewidth=0.4,
        )
    for replan in trace.of_type(ReplanRecord):
        timeline.axvline(replan.time, color="tab:purple", linestyle="--", linewidth=1)
        timeline.text(replan.time, len(lanes) - 0.5, f" replan {replan.number}", fontsize=7)
    timeline.set_yticks(range(len(lanes)), lanes)
    timeline.set_ylim(-0.6, len(lanes) - 0.2)
    timeline.set_xlabel("simulated time (s)")
    timeline.set_title("skills (green success, red failure, orange timeout)")

    for name, (x, y, _) in trace.header.locations.items():
        marker = "o" if name == "origin" else "s"
        top.plot(x, y, marker, color="tab:brown", markersize=14, alpha=0.5)
        top.annotate(name, (x, y), textcoords="offset points", xytext=(8, 8))
    if samples:
        believed = [s.robot_believed for s in samples]
        top.plot(
            [p[0] for p in believed],
            [p[1] for p in believed],
            "-",
            color="tab:blue",
            label="robot (believed)",
        )
        true = [s.robot_true for s in samples if s.robot_true is not None]
        if true:
            top.plot(
                [p[0] for p in true],
                [p[1] for p in true],
                "--",
                color="tab:gray",
                linewidth=1,
                label="robot (true)",
            )
        last = samples[-1]
        boxes = last.boxes_true if last.boxes_true is not None else last.boxes_perceived
        for name, (x, y, _z, _yaw) in boxes.items():
            top.plot(x, y, "x", color="black")
            top.annotate(name, (x, y), textcoords="offset points", xytext=(-12, -12), fontsize=8)
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_title("top view: towers, robot path, final box positions")
    top.legend(loc="best", fontsize=8)
    title = f"{trace.header.goal_source} · seed {trace.header.seed} · {trace.header.world}"
    result = trace.result
    if result is not None:
        title += " · " + ("goal reached" if result.success else f"failed: {result.reason}")
    fig.suptitle(title[:120])
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
