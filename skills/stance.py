"""Targets held fixed to the standing feet, read in the moving base frame.

While the robot stands, the floor under its feet does not move, but the base frame the
skills command the hands in does: the pelvis sways as the body bends, and the believed
base pose jumps when a tower tag corrects it.  A target on the floor converted through
the believed pose each tick moves with both.  Traced (Hanoi DR seed 2039, the large
box's floor Place): a tag fix 1.5 s into lowering moved the target 6 cm towards the
robot, the hands drew the box back, the pelvis swayed forwards to balance it, which drew
the target in further, and the box came down on a knee; the G1 fell forwards.

A :class:`StancePoint` records where a base-frame point is relative to the soles when
captured (their midpoint and the heading square to the line between them) and gives it
back in the base frame of any later tick from the soles measured then -- as long as
neither foot has moved: once one steps (a capture step), the feet no longer mark the
floor they marked, and the caller falls back on the believed pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from skills.base import Observation, wrap_angle

FOOT_MOVED = 0.02
"""m the distance between the soles may change before a foot counts as having moved."""
FOOT_TURNED = 0.15
"""rad the line between the soles may turn (the pelvis yawing over them) likewise."""


def _feet_frame(obs: Observation) -> tuple[np.ndarray, float, float] | None:
    """Midpoint (x, y) of the soles in the base frame, the feet's heading and the
    distance between them; None without both feet."""
    feet = obs.diagnostics.feet
    if set(feet) != {"left", "right"}:
        return None
    left, right = np.asarray(feet["left"], float), np.asarray(feet["right"], float)
    across = left[:2] - right[:2]
    apart = float(np.hypot(*across))
    if apart < 1e-3:
        return None
    return (left[:2] + right[:2]) / 2, math.atan2(across[1], across[0]) - math.pi / 2, apart


@dataclass(frozen=True)
class StancePoint:
    """A point (and a yaw) fixed to the feet: its offset from their midpoint, in their frame."""

    offset: np.ndarray  # (x, y) in the feet frame
    height: float  # z, passed through (heights are above the floor)
    yaw: float  # rad, relative to the feet's heading
    heading: float  # rad, the feet's heading in the base frame when captured
    apart: float  # m between the soles when captured

    @classmethod
    def capture(cls, obs: Observation, point, yaw: float) -> StancePoint | None:
        """``point`` and ``yaw`` (base frame, now) held to the feet; None without feet."""
        frame = _feet_frame(obs)
        if frame is None:
            return None
        middle, heading, apart = frame
        c, s = math.cos(heading), math.sin(heading)
        dx, dy = float(point[0]) - middle[0], float(point[1]) - middle[1]
        offset = np.array([c * dx + s * dy, -s * dx + c * dy])
        return cls(offset, float(point[2]), wrap_angle(yaw - heading), heading, apart)

    def in_base(self, obs: Observation) -> tuple[np.ndarray, float] | None:
        """The held point and yaw in this tick's base frame; None if the feet are not known
        or one of them has moved since the capture."""
        frame = _feet_frame(obs)
        if frame is None:
            return None
        middle, heading, apart = frame
        turned = abs(wrap_angle(heading - self.heading))
        if abs(apart - self.apart) > FOOT_MOVED or turned > FOOT_TURNED:
            return None
        c, s = math.cos(heading), math.sin(heading)
        x, y = self.offset
        point = np.array([middle[0] + c * x - s * y, middle[1] + s * x + c * y, self.height])
        return point, wrap_angle(self.yaw + heading)
