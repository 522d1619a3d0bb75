"""A fast stand-in world: boxes, towers and a robot as a symbolic state on a 2-D layout.

Its stand-in skills (:func:`symbolic_skills`) take the same parameters as the
physical ones and change the world the way a successful skill would, after a
plausible duration (walking at 0.5 m/s, two seconds per pick or place), so an
episode of 3-box Hanoi runs in well under a second.  The skills act on the
world's own state and geometry, not on the plan, so the executor's checks are
really tested.  :class:`Fault` injects failures: a skill that fails, one that
reports success without an effect, a box knocked off a tower, a dropped box, a
fall, a directive the controller refuses.

Example::

    world = SymbolicWorld.from_instance(sample_instance(seed=0),
                                        faults=[Fault("pickup", 2, "fail")])
    result = Executor(world, goal, symbolic_skills(world)).run()
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from hanoi_tamp.execution.grounding import SkillSpec
from hanoi_tamp.execution.world import BoxView, Pose2D, WorldView
from hanoi_tamp.planning import SymbolicState
from hanoi_tamp.planning.state import ROBOT_START
from hanoi_tamp.trace.schema import GroundTruthEvent, StateSampleRecord
from hanoi_tamp.world.instance import HanoiInstance
from hanoi_tamp.world.symbolic import SPOT_PREFIX
from skills.base import SKILL_DT, SkillOutcome, SkillStatus
from wbc.errors import DirectiveError

WALK_SPEED = 0.5  # m/s
TURN_RATE = 1.0  # rad/s
MANIPULATION_TIME = 2.0  # s per pickup or place
REACH = 1.0  # m from the robot to a stack it can reach
PLACE_TOLERANCE = 0.3  # m; a box set down this close to a tower stands in it
AT_RADIUS = 1.2  # m; as perception's robot_at_radius


FaultEffect = Literal["fail", "no_effect", "fall", "drop", "knock", "refuse"]
REFUSED = "refused directive"
"""What a stand-in skill sends for a ``refuse`` fault; the world's tick refuses it."""


@dataclass
class Fault:
    """Something that goes wrong during the ``occurrence``-th run of skill ``kind``.

    ``fail``: the skill fails, the world unchanged.  ``no_effect``: it reports
    success, the world unchanged.  ``fall``: the robot falls.  ``drop``: the held
    box falls to the floor beside the robot and the skill fails.  ``knock``: the
    skill succeeds but ``box`` is knocked off its stack onto the floor nearby.
    ``refuse``: the skill sends a directive the controller refuses (as the WBC does
    with a hand target beyond reach).
    """

    kind: str
    occurrence: int = 1
    effect: FaultEffect = "fail"
    box: str | None = None
    reason: str = "injected fault"


@dataclass
class SymbolicObservation:
    time: float
    base_pose: Pose2D


class SymbolicWorld:
    """Towers at fixed poses, boxes as stacks, a robot pose; perception is exact."""

    name = "symbolic"

    def __init__(
        self,
        towers: dict[str, Pose2D],
        stacks: dict[str, list[str]],
        sizes: dict[str, tuple[float, float, float]],
        robot_start: Pose2D = (0.0, 0.0, 0.0),
        faults: list[Fault] | None = None,
    ):
        self.towers = dict(towers)
        self.sizes = dict(sizes)
        self.initial = {loc: list(stacks.get(loc, [])) for loc in towers}
        self.robot_start = robot_start
        self.faults = list(faults or [])
        self.held_box: str | None = None  # the executor's belief; the world keeps its own
        self.reset()

    @classmethod
    def from_instance(cls, instance: HanoiInstance, faults: list[Fault] | None = None):
        """The instance's towers, boxes (all at its start tower) and robot start."""
        towers = {t.name: (t.x, t.y, t.yaw) for t in instance.towers}
        stack = [b.name for b in reversed(instance.boxes)]
        sizes = {b.name: tuple(b.size) for b in instance.boxes}
        return cls(towers, {instance.start_tower: stack}, sizes, instance.robot_start, faults)

    def reset(self) -> None:
        self._time = 0.0
        self.stacks = {loc: list(s) for loc, s in self.initial.items()}
        self.loose: dict[str, tuple[float, float]] = {}  # box on the floor away from towers
        self.holding: str | None = None
        self.pose: Pose2D = self.robot_start
        self.is_fallen = False
        self._events: list[GroundTruthEvent] = []
        self._runs: dict[str, int] = {}

    # --- the World protocol -------------------------------------------------
    @property
    def time(self) -> float:
        return self._time

    def start(self) -> SymbolicObservation:
        self.reset()
        return self.observe()

    def tick(self, directive: Any) -> SymbolicObservation:
        if directive == REFUSED:
            raise DirectiveError("hand right target 0.90 m from the base is beyond reach")
        self._time = round(self._time + SKILL_DT, 9)
        return self.observe()

    def observe(self) -> SymbolicObservation:
        return SymbolicObservation(self._time, self.pose)

    def idle_directive(self) -> None:
        return None

    def fallen(self) -> bool:
        return self.is_fallen

    def events(self) -> list[GroundTruthEvent]:
        return self._events

    def box_poses(self) -> dict[str, tuple[float, float, float, float]]:
        poses = {}
        for loc, stack in self.stacks.items():
            x, y, yaw = self.towers[loc]
            z = 0.0
            for box in stack:
                height = self.sizes[box][2]
                poses[box] = (x, y, z + height / 2, yaw)
                z += height
        for box, (x, y) in self.loose.items():
            poses[box] = (x, y, self.sizes[box][2] / 2, 0.0)
        if self.holding is not None:
            x, y, yaw = self.pose
            poses[self.holding] = (x + 0.35 * math.cos(yaw), y + 0.35 * math.sin(yaw), 0.9, yaw)
        return poses

    def perceive(self) -> WorldView:
        towers = {loc: list(s) for loc, s in self.stacks.items()}
        locations = dict(self.towers)
        for box, (x, y) in sorted(self.loose.items()):
            towers[SPOT_PREFIX + box] = [box]
            locations[SPOT_PREFIX + box] = (x, y, 0.0)
        x, y, _ = self.pose
        near = {
            loc: math.hypot(px - x, py - y)
            for loc, (px, py, _) in locations.items()
            if math.hypot(px - x, py - y) <= AT_RADIUS
        }
        robot_at = min(near, key=near.__getitem__) if near else ROBOT_START
        locations[ROBOT_START] = self.robot_start
        others = [ROBOT_START] if robot_at == ROBOT_START else []
        order = sorted(self.sizes, key=lambda b: (max(self.sizes[b][:2]), b))
        state = SymbolicState(order, towers, robot_at, self.holding, others)
        boxes = {
            name: BoxView(name, pose[:3], pose[3], self.sizes[name])
            for name, pose in self.box_poses().items()
        }
        return WorldView(self._time, state, self.pose, locations, boxes)

    def state_sample(self) -> StateSampleRecord:
        poses = self.box_poses()
        return StateSampleRecord(
            time=self._time,
            robot_believed=self.pose,
            robot_true=self.pose,
            boxes_perceived=poses,
            boxes_true=poses,
            holding=self.holding,
        )

    # --- what the stand-in skills do ----------------------------------------
    def fault_for(self, kind: str) -> Fault | None:
        self._runs[kind] = self._runs.get(kind, 0) + 1
        return next(
            (f for f in self.faults if f.kind == kind and f.occurrence == self._runs[kind]), None
        )

    def where(self, box: str) -> str | None:
        return next((loc for loc, s in self.stacks.items() if box in s), None)

    def knock_off(self, box: str) -> None:
        loc = self.where(box)
        if loc is not None:
            self.stacks[loc].remove(box)
            tx, ty, _ = self.towers[loc]
            # Off to the side, out of every tower's radius.
            self.loose[box] = (tx + 0.6 * math.cos(self.towers[loc][2] + 1.2), ty + 0.6)
            self._events.append(GroundTruthEvent(time=self._time, kind="collapse", detail=box))

    def drop_held(self) -> None:
        if self.holding is not None:
            x, y, yaw = self.pose
            # Beside the robot, where no tower is (it stands in front of one).
            side = yaw + math.pi / 2
            self.loose[self.holding] = (x + 0.5 * math.cos(side), y + 0.5 * math.sin(side))
            self._events.append(GroundTruthEvent(time=self._time, kind="drop", detail=self.holding))
            self.holding = None


class SymbolicSkill:
    """A stand-in skill: waits its duration, then applies its effect to the world (or fails)."""

    name = "symbolic"

    def __init__(self, world: SymbolicWorld, kind: str):
        self.world, self.kind = world, kind
        self._outcome = SkillOutcome(SkillStatus.RUNNING)
        self._params: dict[str, Any] = {}

    @property
    def status(self) -> SkillOutcome:
        return self._outcome

    def start(self, obs: SymbolicObservation, params: dict[str, Any]) -> None:
        self._params = dict(params)
        self._outcome = SkillOutcome(SkillStatus.RUNNING)
        self._fault = self.world.fault_for(self.kind)
        self._done_at = obs.time + self._duration()

    def _duration(self) -> float:
        if self.kind in ("goto", "goto_with_box"):
            x, y, yaw = self.world.pose
            tx, ty, tyaw = self._params["target"]
            turn = abs(math.remainder(tyaw - yaw, 2 * math.pi))
            return math.hypot(tx - x, ty - y) / WALK_SPEED + turn / TURN_RATE + SKILL_DT
        return MANIPULATION_TIME

    def step(self, obs: SymbolicObservation) -> str | None:
        if self._outcome.status is not SkillStatus.RUNNING:
            return None
        if self._fault is not None and self._fault.effect == "refuse":
            return REFUSED
        if obs.time + 1e-9 >= self._done_at:
            self._finish()
        return None

    def fail(self, reason: str) -> None:
        self._end(SkillStatus.FAILURE, reason)

    def _end(self, status: SkillStatus, reason: str = "") -> None:
        self._outcome = SkillOutcome(status, reason)

    def _finish(self) -> None:
        world, fault = self.world, self._fault
        if fault is not None and fault.effect in ("fail", "fall", "drop"):
            if fault.effect == "fall":
                world.is_fallen = True
                world._events.append(GroundTruthEvent(time=world.time, kind="fall"))
            if fault.effect == "drop":
                world.drop_held()
            return self._end(SkillStatus.FAILURE, fault.reason)
        if fault is not None and fault.effect == "no_effect":
            return self._end(SkillStatus.SUCCESS)
        reason = getattr(self, f"_do_{self.kind}")()
        if fault is not None and fault.effect == "knock" and fault.box:
            world.knock_off(fault.box)
        self._end(SkillStatus.FAILURE if reason else SkillStatus.SUCCESS, reason or "")

    # Each returns a failure reason, or None on success.
    def _do_goto(self) -> str | None:
        if self.world.holding is not None:
            return f"walking without carry directive while holding {self.world.holding}"
        self.world.pose = tuple(self._params["target"])
        return None

    def _do_goto_with_box(self) -> str | None:
        if self.world.holding != self._params["box"]:
            return f"not holding {self._params['box']}"
        self.world.pose = tuple(self._params["target"])
        return None

    def _do_pickup(self) -> str | None:
        world, box = self.world, self._params["box"]
        if world.holding is not None:
            return f"hands are full ({world.holding})"
        x, y, _ = world.pose
        loc = world.where(box)
        if loc is not None:
            if world.stacks[loc][-1] != box:
                return f"{box} is under another box"
            bx, by, _ = world.towers[loc]
        elif box in world.loose:
            bx, by = world.loose[box]
        else:
            return f"{box} not found"
        if math.hypot(bx - x, by - y) > REACH:
            return f"{box} is out of reach"
        if loc is not None:
            world.stacks[loc].pop()
        else:
            del world.loose[box]
        world.holding = box
        return None

    def _do_place(self) -> str | None:
        world, box = self.world, self._params["box"]
        if world.holding != box:
            return f"not holding {box}"
        lx, ly, _ = self._params["location"]
        x, y, _ = world.pose
        if math.hypot(lx - x, ly - y) > REACH:
            return "the place location is out of reach"
        onto = self._params.get("onto")
        if onto is not None:
            loc = world.where(onto)
            if loc is None or world.stacks[loc][-1] != onto:
                return f"{onto} is not the top of a stack"
        else:
            loc = min(world.towers, key=lambda t: math.dist(world.towers[t][:2], (lx, ly)))
            if math.dist(world.towers[loc][:2], (lx, ly)) > PLACE_TOLERANCE:
                world.loose[box] = (lx, ly)
                world.holding = None
                return None
        world.stacks[loc].append(box)
        world.holding = None
        return None


def symbolic_skills(world: SymbolicWorld) -> dict[str, SkillSpec]:
    """Stand-in GoTo, GoToWithBox, Pickup and Place acting on ``world``."""
    return {
        kind: SkillSpec(lambda kind=kind: SymbolicSkill(world, kind), dict)
        for kind in ("goto", "goto_with_box", "pickup", "place")
    }
