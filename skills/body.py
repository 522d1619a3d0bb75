"""What the skills need to know about the robot's body: a few lengths, no model.

The executor fills :class:`BodyGeometry` from the robot spec; the defaults are
the Unitree G1's (measured on its MJCF in the standing pose).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class BodyGeometry:
    """Lengths (m) of the robot as the skills see it, in the yaw-only base frame."""

    nominal_height: float = 0.757
    """pelvis height when standing."""
    min_height: float = 0.515
    """lowest pelvis height the controller accepts."""
    max_pitch: float = 1.7
    """rad, largest torso pitch the controller accepts."""
    toe_reach: float = 0.13
    """how far the toes reach ahead of the pelvis."""
    heel_reach: float = 0.06
    """how far the heels reach behind the pelvis."""
    footprint_radius: float = 0.30
    """disc around the pelvis that holds the feet, knees and swinging arms."""
    reach_pitch: float = 0.25
    """rad of torso pitch when reaching for a box at chest height."""
    max_reach_pitch: float = 0.40
    """rad of torso pitch when reaching as low as the hands go."""
    hand_height: float = 0.10
    """preferred hand height above the pelvis when holding a box (chest level)."""
    hand_low: float = -0.14
    """lowest hand height relative to the pelvis the arms reach in a pitched squat."""
    hinge_height: float = 0.53
    """pelvis height asked for when hinging at the hips to reach a box on the floor."""
    hinge_pitch: float = 1.6
    """rad of torso pitch in the deepest hip hinge (the pelvis takes what the waist cannot)."""
    hinge_hand_low: float = -0.36
    """hand height relative to the pelvis in the deepest hinge (measured on the G1: hands at
    0.178 m above the floor with the pelvis at 0.538 m, 0.55 m ahead of it; hinging deeper,
    1.7 rad, tipped it forward)."""
    hinge_reach: float = 0.58
    """how far the hands reach ahead of the pelvis in the deepest hinge (the pelvis moves
    ~0.13 m back behind the feet)."""
    hinge_shift: float = 0.13
    """how far the pelvis moves back behind the feet in the deepest hinge."""
    hand_forward: tuple[float, float] = (0.28, 0.40)
    """range of pelvis-to-box distances the skills stand at (see :mod:`skills.standoff`)."""
    hand_reach: float = 0.50
    """farthest the hands reach ahead of the pelvis at chest height, hands a box apart
    (measured on the G1: 0.43-0.46 m at 0.10 m above the pelvis, 0.35-0.37 m at its height);
    a target beyond it only pushes the box away."""
    max_box_width: float = 0.40
    """widest box that fits between the open hands."""
    min_box_width: float = 0.20
    """narrowest box the hands can squeeze without the paddles colliding."""


G1_BODY = BodyGeometry()
