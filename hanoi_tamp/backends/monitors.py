"""Ground-truth monitors for metrics: falls, drops, collapses, Hanoi-rule violations.

They read the simulator's true state and exist only to score episodes;
skills and the executor never see them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np

from hanoi_tamp.robots import RobotSpec
from hanoi_tamp.world.instance import HanoiInstance
from hanoi_tamp.world.scene import SceneIndex

TOWER_RADIUS = 0.30  # m; a box whose centre is this close (xy) to a tower is at that tower
UNSUPPORTED_DROP_TIME = 0.3  # s without any contact: the box was dropped, not set down
TIPPED_ANGLE = 0.45  # rad (~26°) of box tilt that counts as knocked over
ROBOT_CONTACT_MEMORY = 1.0  # s; a box the robot touched this recently is not 'collapsed'

EventKind = Literal["fall", "drop", "collapse", "rule_violation"]
SupportKind = Literal["floor", "box", "held", "none"]


@dataclass(frozen=True)
class MonitorEvent:
    kind: EventKind
    time: float
    detail: str


@dataclass(frozen=True)
class Support:
    """What a box rests on: the floor (at a tower or not), another box, the robot only, nothing."""

    kind: SupportKind
    under: str | None = None  # the box below, for kind 'box'
    tower: str | None = None  # the tower the box is at, if any
    touched_by_robot: bool = False
    on_platform: bool = False  # kind 'floor' on the instance's start platform, not the floor


def _tilt(z_axis: np.ndarray) -> float:
    return float(np.arccos(np.clip(z_axis[2], -1.0, 1.0)))


class GroundTruthMonitor:
    """Watches one episode; :meth:`check` records each kind of failure once per box/robot."""

    def __init__(
        self,
        model: mujoco.MjModel,
        index: SceneIndex,
        instance: HanoiInstance,
        robot: RobotSpec,
    ):
        self.model = model
        self.index = index
        self.instance = instance
        self.robot = robot
        self._geom_to_box = {g: name for name, g in index.box_geoms.items()}
        self._robot_geoms = set(index.robot_geoms.tolist())
        self._is_box_geom = np.zeros(model.ngeom, dtype=bool)
        self._is_box_geom[list(index.box_geoms.values())] = True
        self._rank = {b.name: i for i, b in enumerate(instance.boxes)}  # b1 smallest
        self.reset()

    def reset(self) -> None:
        self.events: list[MonitorEvent] = []
        self._latched: set[tuple[str, str]] = set()
        self._last_support: dict[str, Support] = {}
        self._unsupported_since: dict[str, float] = {}
        self._robot_touch: dict[str, float] = {}

    # --- state queries ----------------------------------------------------
    def robot_fallen(self, data: mujoco.MjData) -> bool:
        base = self.index.base_body
        height = data.xpos[base][2]
        tilt = _tilt(data.xmat[base].reshape(3, 3)[:, 2])
        return bool(height < self.robot.fall.min_base_height or tilt > self.robot.fall.max_tilt)

    def tower_of(self, xy: np.ndarray) -> str | None:
        for tower in self.instance.towers:
            if np.hypot(xy[0] - tower.x, xy[1] - tower.y) < TOWER_RADIUS:
                return tower.name
        return None

    def supports(self, data: mujoco.MjData) -> dict[str, Support]:
        """Per box: what it rests on, from the active contacts."""
        below: dict[str, set[str]] = {name: set() for name in self.index.box_geoms}
        on_floor: set[str] = set()
        on_platform: set[str] = set()
        touched: set[str] = set()
        pairs = data.contact.geom[: data.ncon]
        involves_box = self._is_box_geom[pairs].any(axis=1)
        for g1, g2 in pairs[involves_box]:
            for mine, other in ((g1, g2), (g2, g1)):
                box = self._geom_to_box.get(int(mine))
                if box is None:
                    continue
                if other == self.index.floor_geom:
                    on_floor.add(box)
                elif self.index.platform_geom >= 0 and other == self.index.platform_geom:
                    on_platform.add(box)  # the start platform stands in for the floor
                elif other in self._robot_geoms:
                    touched.add(box)
                elif other in self._geom_to_box:
                    under = self._geom_to_box[int(other)]
                    z_under = data.xpos[self.index.box_bodies[under]][2]
                    if z_under < data.xpos[self.index.box_bodies[box]][2]:
                        below[box].add(under)
        result = {}
        for box, body in self.index.box_bodies.items():
            tower = self.tower_of(data.xpos[body][:2])
            robot = box in touched
            if box in on_floor or box in on_platform:
                platform = box not in on_floor
                result[box] = Support("floor", None, tower, robot, on_platform=platform)
            elif below[box]:
                under = min(below[box], key=lambda b: abs(data.xpos[self.index.box_bodies[b]][2]))
                result[box] = Support("box", under, tower, robot)
            elif robot:
                result[box] = Support("held", None, tower, True)
            else:
                result[box] = Support("none", None, tower, False)
        return result

    def box_tilt(self, data: mujoco.MjData, box: str) -> float:
        return _tilt(data.xmat[self.index.box_bodies[box]].reshape(3, 3)[:, 2])

    # --- events -----------------------------------------------------------
    def _record(self, kind: EventKind, key: str, time: float, detail: str) -> None:
        if (kind, key) not in self._latched:
            self._latched.add((kind, key))
            self.events.append(MonitorEvent(kind, time, detail))

    def check(self, data: mujoco.MjData) -> list[MonitorEvent]:
        """Update with the current state; return the events first seen now."""
        before = len(self.events)
        now = data.time
        if self.robot_fallen(data):
            self._record(
                "fall", "robot", now, f"pelvis at {data.xpos[self.index.base_body][2]:.2f} m"
            )
        supports = self.supports(data)
        for box, support in supports.items():
            if support.touched_by_robot:
                self._robot_touch[box] = now
            recently_touched = now - self._robot_touch.get(box, -np.inf) < ROBOT_CONTACT_MEMORY
            if support.kind == "none":
                since = self._unsupported_since.setdefault(box, now)
                if now - since > UNSUPPORTED_DROP_TIME:
                    self._record("drop", box, now, f"{box} unsupported for {now - since:.2f} s")
            else:
                self._unsupported_since.pop(box, None)
            if support.kind == "floor" and support.tower is None:
                kind = "drop" if recently_touched else "collapse"
                self._record(kind, box, now, f"{box} on the floor away from every tower")
            previous = self._last_support.get(box)
            fell_off = previous is not None and previous.kind == "box" and support.kind == "floor"
            if fell_off and not recently_touched:
                self._record("collapse", box, now, f"{box} fell off {previous.under}")
            if self.box_tilt(data, box) > TIPPED_ANGLE and not support.touched_by_robot:
                self._record("collapse", box, now, f"{box} tipped over")
            if support.kind == "box" and self._rank[box] > self._rank[support.under]:
                self._record(
                    "rule_violation", box, now, f"{box} rests on the smaller {support.under}"
                )
            self._last_support[box] = support
        return self.events[before:]
