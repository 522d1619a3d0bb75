"""The execution trace's records: one pydantic model per line of a JSON Lines trace, versioned.

Every line is one record with a ``type`` field.  A trace starts with a
:class:`HeaderRecord` and, when the episode ran to its end, finishes with a
:class:`SummaryRecord`; in between come plans, behaviour-tree status changes,
action and skill starts and ends, replans, ground-truth events and low-rate
state samples.  Times are simulated seconds since the episode started.

``robot_true`` and ``boxes_true`` in :class:`StateSampleRecord` are ground
truth, written for metrics and plots only: the executor never reads them.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

TRACE_VERSION = 1
"""Bumped whenever a record changes shape; the reader refuses other versions."""

Pose2D = tuple[float, float, float]
"""(x m, y m, yaw rad) in the world frame."""

BoxPose = tuple[float, float, float, float]
"""(x, y, z, yaw) of a box centre in the world frame, m and rad."""


class _Record(BaseModel):
    model_config = ConfigDict(extra="forbid")

    time: float = 0.0
    """s of simulated time since the episode started."""


class StateSnapshot(BaseModel):
    """The symbolic state as perceived: towers bottom first, the grip, the robot's place."""

    model_config = ConfigDict(extra="forbid")

    towers: dict[str, list[str]]
    holding: str | None = None
    robot_at: str

    def describe(self) -> str:
        towers = " | ".join(f"{loc} [{' '.join(stack)}]" for loc, stack in self.towers.items())
        hand = f"holding {self.holding}" if self.holding else "hand empty"
        return f"{towers} · {hand} · robot at {self.robot_at}"


class SkillInvocation(BaseModel):
    """One skill run: which action it grounded, its parameters and how it ended."""

    model_config = ConfigDict(extra="forbid")

    kind: str
    action: str
    params: dict[str, Any]
    outcome: Literal["success", "failure", "timeout", "aborted"]
    reason: str = ""
    start: float
    end: float

    @property
    def duration(self) -> float:
        return self.end - self.start


class Replan(BaseModel):
    """Why the executor replanned: the stage that failed, the action and the detail."""

    model_config = ConfigDict(extra="forbid")

    time: float
    cause: str
    """The stage that failed: ``precondition``, ``grounding``, ``skill``, ``timeout``,
    ``effect``, ``goal`` or ``perception``."""
    action: str | None = None
    detail: str = ""


class GroundTruthEvent(BaseModel):
    """A fall, drop, collapse or rule violation seen by the backend's monitors (metrics only)."""

    model_config = ConfigDict(extra="forbid")

    time: float
    kind: str
    detail: str = ""


class EpisodeResult(BaseModel):
    """What one episode achieved; the executor returns it and the trace ends with it."""

    model_config = ConfigDict(extra="forbid")

    success: bool
    reason: str
    moves_completed: int = 0
    actions_completed: int = 0
    skills: list[SkillInvocation] = Field(default_factory=list)
    replans: list[Replan] = Field(default_factory=list)
    plans: int = 0
    sim_time: float = 0.0
    wall_time: float = 0.0
    final_state: StateSnapshot | None = None
    events: list[GroundTruthEvent] = Field(default_factory=list)

    def skill_counts(self) -> dict[str, tuple[int, int]]:
        """Per skill kind: (successes, invocations)."""
        counts: dict[str, tuple[int, int]] = {}
        for skill in self.skills:
            ok, total = counts.get(skill.kind, (0, 0))
            counts[skill.kind] = (ok + (skill.outcome == "success"), total + 1)
        return counts


# --- the records --------------------------------------------------------------------------


class HeaderRecord(_Record):
    """The first line: what was run, on what, with which software."""

    type: Literal["header"] = "header"
    version: int = TRACE_VERSION
    created: str = Field(default_factory=lambda: datetime.now(UTC).isoformat(timespec="seconds"))
    world: str
    """``mujoco`` (physics) or ``symbolic`` (the fast stand-in world)."""
    seed: int | None = None
    robot: str | None = None
    planner: str
    goal_source: str
    goal_pddl: str
    max_replans: int
    instance: dict[str, Any] | None = None
    """The :class:`~hanoi_tamp.world.instance.HanoiInstance` as JSON, when there is one."""
    locations: dict[str, Pose2D] = Field(default_factory=dict)
    """Tower and other named places (for plots)."""
    package_versions: dict[str, str] = Field(default_factory=dict)
    command: list[str] | None = None
    contact_solver: str | None = None
    """The physics' contact solver (``hanoi_tamp.world.scene.CONTACT_SOLVERS``); None: symbolic."""


class PlanRecord(_Record):
    """A plan the executor is about to run (the first, a given one, or a replan)."""

    type: Literal["plan"] = "plan"
    number: int
    """0 for the first plan, then one more per replan."""
    reason: Literal["initial", "given", "replan"]
    planner: str
    actions: list[dict[str, list[str]]]
    """The public plan format's ``plan`` list."""
    moves: int
    seconds: float = 0.0


class BtStatusRecord(_Record):
    """A behaviour-tree node whose status changed on a tick."""

    type: Literal["bt"] = "bt"
    node: str
    status: str
    previous: str


class ActionStartRecord(_Record):
    type: Literal["action_start"] = "action_start"
    plan: int
    index: int
    """1-based position in the plan."""
    total: int
    action: str
    move: int
    """The move this action belongs to (1-based, counted over the whole episode)."""
    moves_total: int
    """Moves completed so far plus those left in the current plan."""


class ActionEndRecord(_Record):
    type: Literal["action_end"] = "action_end"
    plan: int
    index: int
    action: str
    outcome: Literal["success", "failure"]
    stage: str = ""
    """Where it failed: ``precondition``, ``grounding``, ``skill``, ``timeout``, ``effect``."""
    reason: str = ""
    state: StateSnapshot | None = None
    """The perceived symbolic state after the action (or at its failure)."""


class SkillStartRecord(_Record):
    type: Literal["skill_start"] = "skill_start"
    invocation: int
    kind: str
    action: str
    params: dict[str, Any]


class SkillEndRecord(_Record):
    type: Literal["skill_end"] = "skill_end"
    invocation: int
    kind: str
    action: str
    outcome: Literal["success", "failure", "timeout", "aborted"]
    reason: str = ""
    start: float
    duration: float


class ReplanRecord(_Record):
    type: Literal["replan"] = "replan"
    number: int
    """1 for the first replan."""
    cause: str
    action: str | None = None
    detail: str = ""


class StateSampleRecord(_Record):
    """The robot and boxes at a low rate: believed and (for metrics only) true."""

    type: Literal["state"] = "state"
    robot_believed: Pose2D
    robot_true: Pose2D | None = None
    boxes_perceived: dict[str, BoxPose] = Field(default_factory=dict)
    boxes_true: dict[str, BoxPose] | None = None
    holding: str | None = None


class EventRecord(_Record):
    """A ground-truth monitor event (fall, drop, collapse, rule violation)."""

    type: Literal["event"] = "event"
    kind: str
    detail: str = ""


class NoteRecord(_Record):
    """Something the user should know that is not a failure (e.g. a planner fallback)."""

    type: Literal["note"] = "note"
    message: str


class ErrorRecord(_Record):
    """The episode stopped on an error (bad goal, unsolvable, invalid plan)."""

    type: Literal["error"] = "error"
    message: str
    exit_code: int


class SummaryRecord(_Record):
    type: Literal["summary"] = "summary"
    result: EpisodeResult


Record = Annotated[
    HeaderRecord
    | PlanRecord
    | BtStatusRecord
    | ActionStartRecord
    | ActionEndRecord
    | SkillStartRecord
    | SkillEndRecord
    | ReplanRecord
    | StateSampleRecord
    | EventRecord
    | NoteRecord
    | ErrorRecord
    | SummaryRecord,
    Field(discriminator="type"),
]
