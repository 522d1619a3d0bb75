"""Reaching a box with both hands: posture from the box height, and where the hands go.

Shared by Pickup (a perceived box) and Place (the held box over its target).
The pelvis is lowered so the hands meet the box at chest level; when the pelvis
cannot go lower, the hands go below it and the torso pitches forward (arms
reach further down and forward that way). Lower still (a box on the floor),
the robot hinges at the hips: the pelvis pitches forward and moves back over
the heels while the hands go down to a hand's height above the floor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from skills.base import Observation, wrap_angle
from skills.body import G1_BODY, BodyGeometry
from skills.grip import GripConfig, squeeze_hands

GRIP_TOP_MARGIN = 0.07  # m; hands gripping higher than the centre stay this far below the top
# m from the pelvis a hand target may be: the controller refuses any beyond 0.85 m
# (``DirectiveLimits.hand_reach``).  In the floor hinge with the pelvis raised, the height
# servo's offset took one to 0.86 m, the refused Pickup left the G1 bent over with the
# box, and it fell (Hanoi DR seed 1013 at 057c112).
HAND_TARGET_REACH = 0.84
GRIP_ABOVE_CENTRE = 0.06  # m above a low box's centre the hands grip it (see posture_for)


class ReachError(ValueError):
    """The box is where the hands cannot get to; the message says why and what would be."""


@dataclass(frozen=True)
class Posture:
    """Pelvis height (m), torso pitch (rad), the hands' height above the pelvis (m) and how
    far ahead of the pelvis they reach in it (m)."""

    base_height: float
    base_pitch: float
    hand_z: float
    reach: float = G1_BODY.hand_reach
    shift: float = 0.0
    """how far the pelvis moves back over the feet on the way into the posture (m)."""

    @property
    def hinged(self) -> bool:
        """Reached with a hip hinge (a box on the floor)."""
        return self.shift > 0.0

    def reach_from_standing(self) -> float:
        """How far ahead of the standing pelvis the hands reach in this posture."""
        return self.reach - self.shift


def posture_for(
    centre_height: float, body: BodyGeometry = G1_BODY, box_height: float = 0.0
) -> Posture:
    """The posture that puts the hands at ``centre_height`` above the floor.

    Below the lowest reach, the hands grip the side faces higher, up to
    :data:`GRIP_TOP_MARGIN` below the top of a box ``box_height`` tall.
    Raises :class:`ReachError` when even that is out of reach.
    """
    lowest = body.hinge_height + body.hinge_hand_low
    top = centre_height + box_height / 2 - GRIP_TOP_MARGIN
    if box_height > 0 and centre_height < body.min_height + body.hand_low:
        # A box reached with a hip hinge is gripped above its centre: it hangs from the
        # hands instead of balancing on them (gripped at the centre, 0 of 8 floor pickups
        # held, 8 of 8 at 6 cm above).
        centre_height = max(centre_height, min(centre_height + GRIP_ABOVE_CENTRE, top))
    if centre_height < lowest <= top:
        centre_height = lowest
    squat_low = body.min_height + body.hand_low
    if centre_height < squat_low:
        return _hinge_posture(centre_height, body)
    height = min(max(centre_height - body.hand_height, body.min_height), body.nominal_height)
    hand_z = centre_height - height
    # A forward pitch carries the shoulders, and so the hands, forward: measured on the
    # G1, 0.3 rad reaches 0.49 m ahead of the pelvis at chest height against 0.46 m
    # upright, which is what the ~10 cm the pelvis moves back while reaching costs.
    # Hands below chest level pitch further.
    below = max(0.0, body.hand_height - hand_z)
    span = body.hand_height - body.hand_low
    pitch = body.reach_pitch + (body.max_reach_pitch - body.reach_pitch) * min(below / span, 1.0)
    return Posture(height, pitch, hand_z, body.hand_reach)


def _hinge_posture(centre_height: float, body: BodyGeometry) -> Posture:
    """Between the pitched squat's lowest reach and the deepest hip hinge, linearly."""
    squat_low = body.min_height + body.hand_low
    hinge_low = body.hinge_height + body.hinge_hand_low
    if centre_height < hinge_low - 1e-9:
        raise ReachError(
            f"box centre {centre_height:.2f} m above the floor is below the hands' reach "
            f"(lowest {hinge_low:.2f} m)"
        )
    t = (squat_low - centre_height) / (squat_low - hinge_low)
    height = body.min_height + t * (body.hinge_height - body.min_height)
    pitch = body.max_reach_pitch + t * (body.hinge_pitch - body.max_reach_pitch)
    reach = body.hand_reach + t * (body.hinge_reach - body.hand_reach)
    return Posture(height, pitch, centre_height - height, reach, t * body.hinge_shift)


@dataclass(frozen=True)
class BoxGrasp:
    """A box as the hands see it: centre in the base frame, width between the hands, depth."""

    centre: np.ndarray  # (3,) x, y in the base frame, z above the floor
    yaw: float  # rad, of the grasped faces relative to the heading, within ±45°
    width: float  # m, between the squeezed faces
    depth: float  # m, along the heading
    height: float  # m, vertical edge


def box_grasp(obs: Observation, name: str) -> BoxGrasp:
    """The perceived box in the grasp's terms (which faces the hands close on)."""
    centre, yaw = obs.box_in_base(name)
    size = obs.boxes[name].size
    # The faces square to the heading are the nearest multiple of 90° away.
    quarter = round(yaw / (math.pi / 2))
    rel = wrap_angle(yaw - quarter * math.pi / 2)
    along_x, along_y = (size[0], size[1]) if quarter % 2 == 0 else (size[1], size[0])
    return BoxGrasp(centre, rel, float(along_y), float(along_x), float(size[2]))


def hand_targets(
    grasp: BoxGrasp,
    posture: Posture,
    grip: GripConfig,
    inset: float,
    forward: float | None = None,
) -> dict:
    """Hands on the box's side faces (``inset`` > 0 squeezes), rotated with the box's yaw.

    ``forward`` (base frame x) moves them along the faces, towards the near face if it is
    short of the centre.
    """
    along = 0.0 if forward is None else forward - grasp.centre[0]
    base = squeeze_hands(grasp.width, along, posture.hand_z, inset)
    c, s = math.cos(grasp.yaw), math.sin(grasp.yaw)
    hands = {}
    for side, (a, y, z) in base.items():
        # Rotate the hand offsets about the box centre so both palms meet their faces.
        x = min(grasp.centre[0] + c * a - s * y, posture.reach)
        hands[side] = (float(x), float(grasp.centre[1] + s * a + c * y), float(z))
    return hands


class HandServo:
    """Closes the gap between commanded and measured hand height.

    Holding a box, the hands sit a few cm off their height targets (the load and the
    arm servos' compliance); the skill corrects the targets it sends by the integral
    of the measured error.  Sideways is left alone (there the gap is the squeeze),
    and so is forward (a hand short of its target would push the box away).  What it sends
    is kept within the controller's reach (:func:`within_reach`).
    """

    def __init__(self, gain: float = 1.5, limit: float = 0.08, band: float = 0.03):
        self.gain = gain  # 1/s
        self.limit = limit  # m
        # m of error integrated at most: a target that jumps (a phase change) is the
        # controller's to reach at its hand rate, not the servo's to wind up on (traced,
        # skill bench pickup-floor seed 3: a 0.55 m jump wound it up 8 cm in 0.1 s and the
        # 3 kg box shot up and pulled the G1 over backwards)
        self.band = band
        self.offset = {"left": np.zeros(3), "right": np.zeros(3)}
        self.time: float | None = None

    def command(self, obs: Observation, desired: dict) -> dict:
        dt = 0.0 if self.time is None else obs.time - self.time
        self.time = obs.time
        out = {}
        for side, target in desired.items():
            measured = obs.diagnostics.hands.get(side)
            if measured is not None:
                error = np.asarray(target) - np.asarray(measured)
                error[:2] = 0.0  # forward: a hand short of its target would push the box
                error = np.clip(error, -self.band, self.band)
                self.offset[side] = np.clip(
                    self.offset[side] + self.gain * error * dt, -self.limit, self.limit
                )
            out[side] = within_reach(np.asarray(target) + self.offset[side])
        return out


def within_reach(target: np.ndarray, reach: float = HAND_TARGET_REACH) -> tuple:
    """``target`` (base frame) no further than ``reach`` from the pelvis: raised, where it
    is below and beyond (the arms go no lower there anyway), else drawn in."""
    x, y, z = (float(v) for v in target)
    if x * x + y * y + z * z <= reach * reach:
        return (x, y, z)
    level = reach * reach - x * x - y * y
    if z < 0.0 and level > 0.0:
        return (x, y, -math.sqrt(level))
    scale = reach / math.sqrt(x * x + y * y + z * z)
    return (x * scale, y * scale, z * scale)
