"""A robot session: one backend, one whole-body controller for the whole episode, skill ticks.

The executor and the skill benchmark drive the robot only through
:meth:`RobotSession.tick`: the skill's directive is held for one skill period
(20 ms), over which the controller runs at its own rate and the backend at the
physics rate.  :meth:`RobotSession.observe` builds what a skill may see:
proprioception, the controller's diagnostics and the latest percept.
"""

from __future__ import annotations

import math

from hanoi_tamp.backends.mujoco_backend import MujocoBackend
from hanoi_tamp.world.perception import Percept, footprint_yaw, up_axis
from skills.base import SKILL_DT, BoxObservation, Observation, Obstacle
from wbc.controller import WholeBodyController
from wbc.directive import Directive
from wbc.factory import make_controller
from wbc.signals import Proprioception

PERCEPTION_DT = 0.1  # s; perception updates at 10 Hz (AprilTag-like detection rate)
STACK_RADIUS_MARGIN = 0.0  # m; obstacle radius is the box footprint's circumradius
TOWER_MATCH_RADIUS = 0.30  # m; a perceived box this close (xy) to a tower belongs to its stack
# m; the disc of a tower with no box perceived on it: the circumradius of a 0.35 m box (the
# largest Humanoid Hanoi draws).  A stack's lower boxes are hidden under the top one, and
# a box carried in front of the camera hides the rest of the stack it was taken from
# (traced, skill benchmark goto-with-box with 2.4-3 kg boxes: knowing of no stack there,
# GoTo-with-box turned in place next to it, a knee hit the bottom box, 6 of 8 fell)
UNSEEN_STACK_RADIUS = 0.25


class RobotSession:
    """Owns the controller; ``tick(directive)`` advances one skill period.

    Example::

        session = RobotSession(MujocoBackend(instance))
        obs = session.start()
        while not skill.status.done:
            obs = session.tick(skill.step(obs))
    """

    def __init__(
        self,
        backend: MujocoBackend,
        controller: WholeBodyController | None = None,
        skill_dt: float = SKILL_DT,
    ):
        self.backend = backend
        self.controller = controller or make_controller(backend.robot, backend.control_dt)
        ratio = skill_dt / backend.control_dt
        if abs(ratio - round(ratio)) > 1e-9 or ratio < 1:
            raise ValueError(f"skill_dt {skill_dt} must be a multiple of {backend.control_dt}")
        self.control_ticks = int(round(ratio))
        self.skill_dt = skill_dt
        self.held_box: str | None = None  # set by whoever holds a box: not an obstacle
        self.proprio: Proprioception | None = None
        self.percept: Percept | None = None
        self._next_perception = 0.0
        self.fallbacks = 0

    @property
    def time(self) -> float:
        return self.backend.time

    def start(self) -> Observation:
        """Reset the backend and the controller (once per episode); the first observation."""
        self.proprio = self.backend.reset()
        targets = self.controller.reset(self.proprio)
        self.proprio = self.backend.step(targets)
        self.percept = self.backend.perceive()
        self._next_perception = self.time + PERCEPTION_DT
        return self.observe()

    def tick(self, directive: Directive) -> Observation:
        """Hold ``directive`` for one skill period; the observation after it."""
        for _ in range(self.control_ticks):
            targets = self.controller.step(self.proprio, directive)
            if self.controller.diagnostics.fallback:
                self.fallbacks += 1
            self.proprio = self.backend.step(targets)
        if self.time >= self._next_perception - 1e-9:
            self.percept = self.backend.perceive()
            self._next_perception += PERCEPTION_DT
        return self.observe()

    def fallen(self) -> bool:
        """The ground-truth monitor saw the robot fall (for ending the episode, not for skills)."""
        return any(event.kind == "fall" for event in self.backend.events)

    def observe(self) -> Observation:
        percept = self.percept
        proprio = self.proprio
        assert percept is not None and proprio is not None, "call start() first"
        boxes = {
            name: BoxObservation(
                name=name,
                pos=belief.pos.copy(),
                yaw=footprint_yaw(belief.quat),
                size=belief.size.copy(),
                visible=belief.visible,
                age=max(0.0, percept.time - belief.last_seen),
                up=up_axis(belief.quat),
            )
            for name, belief in percept.boxes.items()
        }
        towers = {name: (t.x, t.y, t.yaw) for name, t in percept.towers.items()}
        return Observation(
            time=self.time,
            proprio=proprio,
            diagnostics=self.controller.diagnostics,
            base_pose=percept.base_pose_2d,
            base_height=float(self.controller.diagnostics.base_height),
            boxes=boxes,
            towers=towers,
            obstacles=stack_obstacles(boxes, towers, exclude=self.held_box),
        )


def stack_obstacles(
    boxes: dict[str, BoxObservation],
    towers: dict[str, tuple[float, float, float]],
    exclude: str | None = None,
) -> list[Obstacle]:
    """One disc per tower and per loose box, from perception.

    A tower's disc is centred on the boxes perceived on it and covers each of them (a box
    set down off its mark moves the disc with it: traced, Hanoi seed 1014, a bottom box
    11 cm off its tower left the top box's edge outside the disc drawn round the tower's
    mark, and a walk past it took the box off with a wrist).  It is never smaller than
    :data:`UNSEEN_STACK_RADIUS`, centred on the mark when nothing is seen there: what is on
    it may be hidden."""
    on_tower: dict[str, list[tuple[float, float, float]]] = {name: [] for name in towers}
    loose: list[Obstacle] = []
    for box in boxes.values():
        if box.name == exclude:
            continue
        radius = math.hypot(box.size[0], box.size[1]) / 2 + STACK_RADIUS_MARGIN
        nearest = min(
            towers.items(),
            key=lambda item: math.hypot(item[1][0] - box.pos[0], item[1][1] - box.pos[1]),
            default=None,
        )
        if nearest is not None:
            name, (tx, ty, _) = nearest
            if math.hypot(tx - box.pos[0], ty - box.pos[1]) < TOWER_MATCH_RADIUS:
                on_tower[name].append((float(box.pos[0]), float(box.pos[1]), radius))
                continue
        loose.append(Obstacle(box.name, float(box.pos[0]), float(box.pos[1]), radius))
    discs = []
    for name, seen in on_tower.items():
        if not seen:
            discs.append(Obstacle(name, towers[name][0], towers[name][1], UNSEEN_STACK_RADIUS))
            continue
        x = sum(b[0] for b in seen) / len(seen)
        y = sum(b[1] for b in seen) / len(seen)
        radius = max(math.hypot(bx - x, by - y) + r for bx, by, r in seen)
        discs.append(Obstacle(name, x, y, max(radius, UNSEEN_STACK_RADIUS)))
    return discs + loose
