"""The physics world: a :class:`~hanoi_tamp.backends.session.RobotSession` over MuJoCo.

Perception goes through :func:`~hanoi_tamp.world.symbolic.symbolic_state_from_percept`;
ground truth (true poses, monitor events) is read only for the trace's state
samples and events.  Whether the robot still holds the box it grasped is
judged from perception and proprioception: the box must be seen near the hands, and the
hands must not have closed on nothing (a dropped box is often out of the camera's view, so
its last detection still puts it in the hands).
"""

from __future__ import annotations

import math
from typing import Any

from hanoi_tamp.execution.world import BoxView, WorldView
from hanoi_tamp.planning.state import ROBOT_START
from hanoi_tamp.trace.schema import GroundTruthEvent, StateSampleRecord
from hanoi_tamp.world.perception import footprint_yaw, quat_to_mat, yaw_of_quat
from hanoi_tamp.world.symbolic import symbolic_state_from_percept

HELD_MAX_DISTANCE = 0.8  # m, base to box centre (xy) for a box still in the hands
HELD_MIN_BOTTOM = 0.2  # m, the held box's bottom face above the floor
LOOK_DOWN_PITCH = 0.4  # rad of torso pitch to look at the floor in front of the feet


class SessionWorld:
    """Adapts a RobotSession (and optionally a video recorder) to the executor's World."""

    name = "mujoco"

    def __init__(self, session, video=None):
        self.session = session
        self.video = video

    @property
    def held_box(self) -> str | None:
        return self.session.held_box

    @held_box.setter
    def held_box(self, box: str | None) -> None:
        self.session.held_box = box

    @property
    def time(self) -> float:
        return self.session.time

    def start(self):
        obs = self.session.start()
        self._capture()
        return obs

    def tick(self, directive: Any):
        obs = self.session.tick(directive)
        self._capture()
        return obs

    def _capture(self) -> None:
        if self.video is not None:
            self.video.maybe_capture(self.session.backend.data)

    def observe(self):
        return self.session.observe()

    def idle_directive(self):
        from wbc.directive import Directive

        return Directive(stand=True)

    def fallen(self) -> bool:
        return self.session.fallen()

    def events(self) -> list[GroundTruthEvent]:
        return [
            GroundTruthEvent(time=e.time, kind=e.kind, detail=e.detail)
            for e in self.session.backend.events
        ]

    def _still_held(self, percept) -> str | None:
        box = self.session.held_box
        if box is None or box not in percept.boxes:
            return None
        from skills.grip import GripConfig, hands_closed_on

        belief = percept.boxes[box]
        x, y, _ = percept.base_pose_2d
        half_height = 0.5 * float(abs(quat_to_mat(belief.quat)[2]) @ belief.size)
        near = math.hypot(belief.pos[0] - x, belief.pos[1] - y) <= HELD_MAX_DISTANCE
        narrowest = float(min(belief.size[0], belief.size[1]))
        closed = hands_closed_on(self.session.observe(), narrowest, GripConfig())
        if near and belief.pos[2] - half_height >= HELD_MIN_BOTTOM and not closed:
            return box
        self.session.held_box = None  # seen away from the hands: it is no longer held
        return None

    def look_down_directive(self):
        """Stand with the torso (and its camera) pitched down, to see the floor at the feet."""
        from wbc.directive import Directive

        return Directive(stand=True, base_pitch=LOOK_DOWN_PITCH)

    def look_targets(self):
        """Poses to look for unseen boxes from, one at a time (a generator: each is worked
        out from what has been seen by the time it is asked for).

        First the robot turns where it stands towards each tower (from the prior map); then
        it walks to the standoff of each tower with a stack seen on it.  A tall stack's top
        is above the head camera's view from afar: the G1's camera looks 0.8 rad down with
        a 0.6 rad half-angle, so from the start, 2.1 m away, a four-box stack's top box (its
        centre 1.09 m up, Hanoi 4 seed 0) sat 40° above the optical axis and was never seen;
        at a standoff, 0.45 m away, 29°.
        """
        from skills.standoff import standoff_pose

        percept = self.session.percept
        x, y, _ = percept.base_pose_2d
        for t in list(percept.towers.values()):
            yield (x, y, math.atan2(t.y - y, t.x - x))
        percept = self.session.percept  # a new one since the turns: what they saw
        # The stacks as the planner's state would have them, leaving out what is unseen
        seen = symbolic_state_from_percept(
            percept, holding=self._still_held(percept), allow_unseen=True, allow_unplaced=True
        ).state
        for name, stack in seen.towers.items():
            if name not in percept.towers or not stack:
                continue  # a spot off the towers, or an empty tower
            tower, boxes = percept.towers[name], [percept.boxes[b] for b in stack]
            footprints = tuple(
                (b.pos[0], b.pos[1], footprint_yaw(b.quat), b.size[0], b.size[1]) for b in boxes
            )
            widest = max(max(f[3], f[4]) for f in footprints)
            x, y, _ = percept.base_pose_2d
            yield standoff_pose((tower.x, tower.y), tower.yaw, widest, (x, y), stack=footprints)

    def perceive(self) -> WorldView:
        percept = self.session.percept
        perceived = symbolic_state_from_percept(percept, holding=self._still_held(percept))
        locations = {name: (t.x, t.y, t.yaw) for name, t in percept.towers.items()}
        locations.update(perceived.spots)
        locations[ROBOT_START] = tuple(self.session.backend.instance.robot_start)
        boxes = {
            name: BoxView(
                name,
                tuple(float(v) for v in b.pos),
                footprint_yaw(b.quat),
                tuple(float(v) for v in b.size),
                b.visible,
            )
            for name, b in percept.boxes.items()
        }
        return WorldView(percept.time, perceived.state, percept.base_pose_2d, locations, boxes)

    def state_sample(self) -> StateSampleRecord:
        percept = self.session.percept
        truth = self.session.backend.ground_truth()  # for the trace only
        true_yaw = yaw_of_quat(truth.base_quat)
        return StateSampleRecord(
            time=self.time,
            robot_believed=percept.base_pose_2d,
            robot_true=(float(truth.base_pos[0]), float(truth.base_pos[1]), true_yaw),
            boxes_perceived={
                n: (*(float(v) for v in b.pos), footprint_yaw(b.quat))
                for n, b in percept.boxes.items()
            },
            boxes_true={
                n: (*(float(v) for v in b.pos), footprint_yaw(b.quat))
                for n, b in truth.boxes.items()
            },
            holding=self.session.held_box,
        )
