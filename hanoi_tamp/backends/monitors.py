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
        self._is_body_geom = np.zeros(model.ngeom, dtype=bool)  # robot, not feet or hands
        self._is_body_geom[list(self._robot_geoms - self._feet_and_hands())] = True
        self.reset()

    def _feet_and_hands(self) -> set[int]:
        """Collision geoms allowed on the floor: the feet, and the hands (reaching low)."""
        m = self.model
        allowed = {int(g) for geoms in self.index.foot_geoms.values() for g in geoms}
        hands = {
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, h.body)
            for h in self.robot.hands.values()
        }
        for g in self._robot_geoms:
            body = int(m.geom_bodyid[g])
            while body > 0 and body not in hands:
                body = int(m.body_parentid[body])
            if body in hands:
                allowed.add(int(g))
        return allowed

    def reset(self) -> None:
        self.events: list[MonitorEvent] = []
        self._latched: set[tuple[str, str]] = set()
        self._last_support: dict[str, Support] = {}
        self._unsupported_since: dict[str, float] = {}
        self._robot_touch: dict[str, float] = {}

    # --- state queries ----------------------------------------------------
    def robot_fallen(self, data: mujoco.MjData) -> str | None:
        """Why the robot is down (pelvis low or tipped, a knee or body on the floor), or None."""
        base = self.index.base_body
        height = data.xpos[base][2]
        if height < self.robot.fall.min_base_height:
            return f"pelvis at {height:.2f} m"
        tilt = _tilt(data.xmat[base].reshape(3, 3)[:, 2])
        if tilt > self.robot.fall.max_tilt:
            return f"pelvis tilted {tilt:.2f} rad"
        pairs = data.contact.geom[: data.ncon]
        floor = self.index.floor_geom
        for g1, g2 in pairs[(pairs == floor).any(axis=1)]:
            other = g2 if g1 == floor else g1
            if self._is_body_geom[other]:
                body = self.model.body(int(self.model.geom_bodyid[other])).name
                return f"{body} on the floor"
        return None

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
        down = self.robot_fallen(data)
        if down is not None:
            self._record("fall", "robot", now, down)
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
