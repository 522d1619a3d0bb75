"""A trace as a readable timeline: plans, actions with skills and outcomes, states, replans."""

from __future__ import annotations

from hanoi_tamp.trace.reader import Trace
from hanoi_tamp.trace.schema import (
    ActionEndRecord,
    ErrorRecord,
    EventRecord,
    NoteRecord,
    PlanRecord,
    ReplanRecord,
    SkillEndRecord,
    SummaryRecord,
)


def summary_line(result) -> str:
    head = "goal reached" if result.success else f"failed: {result.reason}"
    replans = len(result.replans)
    failures = sum(s.outcome != "success" for s in result.skills)
    return (
        f"{head} · {result.moves_completed} moves, {result.actions_completed} actions · "
        f"{replans} replan{'s' * (replans != 1)} · {failures} skill failure{'s' * (failures != 1)}"
        f" · sim {result.sim_time:.1f} s · wall {result.wall_time:.1f} s"
    )


def timeline(trace: Trace, states: bool = True) -> str:
    """One line per plan, action (with its skill run), replan, note and event; then the result."""
    h = trace.header
    lines = [
        f"trace v{h.version} · world {h.world} · seed {h.seed} · robot {h.robot} · "
        f"planner {h.planner} · goal {h.goal_source} {h.goal_pddl}"
    ]
    skill_of: dict[str, SkillEndRecord] = {}
    for record in trace.records:
        t = f"{record.time:8.2f}"
        if isinstance(record, PlanRecord):
            lines.append(
                f"{t}  plan {record.number} ({record.reason}, {record.planner}): "
                f"{len(record.actions)} actions, {record.moves} moves"
            )
        elif isinstance(record, SkillEndRecord):
            skill_of[record.action] = record
        elif isinstance(record, ActionEndRecord):
            skill = skill_of.pop(record.action, None)
            run = ""
            if skill is not None:
                run = f"  {skill.kind} {skill.outcome} in {skill.duration:.1f} s"
                if skill.reason and skill.outcome != "success":
                    run += f" ({skill.reason})"
            outcome = "ok" if record.outcome == "success" else f"FAILED at {record.stage}"
            lines.append(f"{t}  {record.index:3d} {record.action:28s} {outcome}{run}")
            if record.outcome != "success" and record.reason:
                lines.append(f"{'':10s}      {record.reason}")
            if states and record.state is not None:
                lines.append(f"{'':10s}      {record.state.describe()}")
        elif isinstance(record, ReplanRecord):
            lines.append(f"{t}  replan {record.number} after {record.cause}: {record.detail}")
        elif isinstance(record, NoteRecord):
            lines.append(f"{t}  note: {record.message}")
        elif isinstance(record, EventRecord):
            lines.append(f"{t}  ground truth: {record.kind} {record.detail}".rstrip())
        elif isinstance(record, ErrorRecord):
            lines.append(f"{t}  error (exit {record.exit_code}): {record.message}")
        elif isinstance(record, SummaryRecord):
            lines.append(f"{t}  result: {summary_line(record.result)}")
    if trace.result is None:
        lines.append("(no summary: the run did not reach its end)")
    if trace.truncated:
        lines.append("(the last line was cut off; the run was interrupted)")
    return "\n".join(lines) + "\n"
