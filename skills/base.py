"""The Skill interface: an observation in, a masked WBC directive out, at the skill rate.

A skill sees only what the robot senses and believes (:class:`Observation`):
proprioception, the controller's public diagnostics, its own believed pose and
the perceived boxes and tower locations.  It never touches the simulator, ground
truth or the controller's internals; it changes only the directive stream.
"""

from __future__ import annotations

import abc
import enum
import math
from dataclasses import dataclass, field

import numpy as np

from wbc.controller import Diagnostics
from wbc.directive import Directive
from wbc.signals import Proprioception

SKILL_DT = 0.02
"""s; skills are stepped at 50 Hz, the controller at its own (faster) rate."""

FINISH_SETTLED = 0.5
"""s the controller must report the robot settled before a skill's success counts."""
FINISH_WAIT = 5.0
"""s at most a succeeded skill waits for that; then its success counts anyway."""


class SkillStatus(enum.Enum):
    RUNNING = "running"
    SUCCESS = "success"
    FAILURE = "failure"


@dataclass(frozen=True)
class BoxObservation:
    """A perceived box in the believed world frame."""

    name: str
    pos: np.ndarray  # (3,) centre, m
    yaw: float  # rad
    size: np.ndarray  # (3,) full edges, m
    visible: bool = True  # seen in the latest perception update
    age: float = 0.0  # s since the detection this estimate comes from
    # the box's edge axis nearest vertical, pointing up (world frame, unit): a box turned
    # in the grip leans by the angle between it and the world's up
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)

    def lean_forward(self, heading: float) -> float:
        """How far (rad) the box's top leans forwards along ``heading`` (< 0: backwards)."""
        ux, uy, uz = self.up
        return math.atan2(ux * math.cos(heading) + uy * math.sin(heading), uz)


@dataclass(frozen=True)
class Obstacle:
    """A disc on the floor the robot must keep clear of (a tower's stack)."""

    name: str
    x: float
    y: float
    radius: float  # m, the stack's footprint circumradius


@dataclass
class Observation:
    """Everything a skill may use on one tick."""

    time: float  # s
    proprio: Proprioception
    diagnostics: Diagnostics  # the controller's last report (support phase, base height, hands)
    base_pose: tuple[float, float, float]  # believed (x, y, yaw) in the world
    base_height: float  # m, pelvis above the floor, from kinematics
    boxes: dict[str, BoxObservation] = field(default_factory=dict)
    towers: dict[str, tuple[float, float, float]] = field(default_factory=dict)  # (x, y, yaw)
    obstacles: list[Obstacle] = field(default_factory=list)

    def to_base(self, point: np.ndarray | tuple[float, ...]) -> np.ndarray:
        """A world point in the believed yaw-only base frame (z stays height above floor)."""
        x, y, yaw = self.base_pose
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = point[0] - x, point[1] - y
        z = point[2] if len(point) > 2 else 0.0
        return np.array([c * dx + s * dy, -s * dx + c * dy, z])

    def box_in_base(self, name: str) -> tuple[np.ndarray, float]:
        """Box centre (base frame) and yaw relative to the robot's heading."""
        if name not in self.boxes:
            raise KeyError(f"box {name!r} not perceived; perceived: {sorted(self.boxes)}")
        box = self.boxes[name]
        return self.to_base(box.pos), wrap_angle(box.yaw - self.base_pose[2])


@dataclass(frozen=True)
class SkillOutcome:
    """How a skill ended (or that it is still running), with a reason on failure."""

    status: SkillStatus
    reason: str = ""

    @property
    def done(self) -> bool:
        return self.status is not SkillStatus.RUNNING


RUNNING = SkillOutcome(SkillStatus.RUNNING)


class Settledness:
    """How long the controller has reported the robot settled (``Diagnostics.settled``).

    Ask on every tick: a gap in the asking starts the count again."""

    def __init__(self) -> None:
        self._since: float | None = None
        self._last = -math.inf

    def held(self, obs: Observation) -> float:
        """Seconds the robot has been settled up to now (0 when it is not)."""
        gap = obs.time - self._last > 1.5 * SKILL_DT
        self._last = obs.time
        if not obs.diagnostics.settled:
            self._since = None
        elif gap or self._since is None:
            self._since = obs.time
        return 0.0 if self._since is None else obs.time - self._since


class Skill(abc.ABC):
    """``start(observation, params)``, then ``step(observation) -> Directive`` until done.

    ``status`` is RUNNING until the skill ends; after SUCCESS or FAILURE,
    ``step`` keeps returning a safe holding directive.  A success counts once the
    robot has settled (``FINISH_SETTLED``): the next skill starts from still feet,
    not in the middle of a step that catches the last motion (traced, Hanoi: a Place
    stepped back during a capture step, and the GoTo after it began with a falling
    robot).
    """

    name: str = "skill"

    def __init__(self) -> None:
        self._outcome = RUNNING
        self._started_at = 0.0
        self._finishing_since: float | None = None  # succeeded; waiting to settle
        self.settledness = Settledness()

    @property
    def status(self) -> SkillOutcome:
        return self._outcome

    def elapsed(self, obs: Observation) -> float:
        return obs.time - self._started_at

    def start(self, obs: Observation, params: object) -> None:
        self._outcome = RUNNING
        self._started_at = obs.time
        self._finishing_since = None
        self._start(obs, params)

    def step(self, obs: Observation) -> Directive:
        if self._outcome.done:
            return self.hold_directive(obs)
        if self._finishing_since is not None:
            settled = self.settledness.held(obs) >= FINISH_SETTLED
            if settled or obs.time - self._finishing_since >= FINISH_WAIT:
                self._outcome = SkillOutcome(SkillStatus.SUCCESS)
            return self.hold_directive(obs)
        return self._step(obs)

    @property
    def succeeded(self) -> bool:
        """The skill has done its work (its success may still wait for the robot to settle)."""
        return self._finishing_since is not None or self._outcome.status is SkillStatus.SUCCESS

    def succeed(self, obs: Observation) -> None:
        """The work is done; the success counts once the robot has settled."""
        self._finishing_since = obs.time

    def fail(self, reason: str) -> None:
        self._outcome = SkillOutcome(SkillStatus.FAILURE, reason)

    @property
    def phase_label(self) -> str:
        """What the skill is doing now, for traces (empty for a skill without phases)."""
        return ""

    def hold_directive(self, obs: Observation) -> Directive:
        """What to send once the skill is done: stand still (subclasses keep a held box)."""
        return Directive(stand=True)

    @abc.abstractmethod
    def _start(self, obs: Observation, params: object) -> None: ...

    @abc.abstractmethod
    def _step(self, obs: Observation) -> Directive: ...


def wrap_angle(angle: float) -> float:
    """Angle in [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def wrap_quarter(angle: float) -> float:
    """Angle mod 90 degrees, in [-pi/4, pi/4): how far a square box's yaw is from ``angle``'s
    nearest quarter turn."""
    quarter = math.pi / 2
    return (angle + quarter / 2) % quarter - quarter / 2
