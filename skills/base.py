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


class Skill(abc.ABC):
    """``start(observation, params)``, then ``step(observation) -> Directive`` until done.

    ``status`` is RUNNING until the skill ends; after SUCCESS or FAILURE,
    ``step`` keeps returning a safe holding directive.
    """

    name: str = "skill"

    def __init__(self) -> None:
        self._outcome = RUNNING
        self._started_at = 0.0

    @property
    def status(self) -> SkillOutcome:
        return self._outcome

    def elapsed(self, obs: Observation) -> float:
        return obs.time - self._started_at

    def start(self, obs: Observation, params: object) -> None:
        self._outcome = RUNNING
        self._started_at = obs.time
        self._start(obs, params)

    def step(self, obs: Observation) -> Directive:
        if self._outcome.done:
            return self.hold_directive(obs)
        return self._step(obs)

    def succeed(self) -> None:
        self._outcome = SkillOutcome(SkillStatus.SUCCESS)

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
