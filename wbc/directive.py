"""The masked motion directive: what a skill asks of the body, component by component.

Every component has a value and an active flag.  Active components are
obeyed; inactive ones are completed by the controller (nominal posture,
balance).  Directives may change every control tick; the controller
smooths what jumps.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from wbc.errors import DirectiveError

SIDES = ("left", "right")


@dataclass(frozen=True)
class DirectiveLimits:
    """The ranges a directive is checked against; built per robot by the controller."""

    vx: tuple[float, float] = (-0.4, 0.7)  # m/s, base frame
    vy: tuple[float, float] = (-0.4, 0.4)  # m/s
    yaw_rate: tuple[float, float] = (-1.2, 1.2)  # rad/s
    base_height: tuple[float, float] = (0.45, 0.80)  # m, pelvis above the floor
    base_pitch: tuple[float, float] = (-0.1, 0.6)  # rad, forward positive
    hand_reach: float = 0.85  # m, max distance of a hand target from the base origin (a hip
    # hinge puts the hands 0.58 m ahead of and 0.39 m below the pelvis, wider than a box apart)
    palm_pitch: tuple[float, float] = (-0.8, 1.6)  # rad, hands' long axis below horizontal
    palm_yaw: tuple[float, float] = (-0.8, 0.8)  # rad, palms' turn from facing across the base
    arm_joints: dict[str, tuple[float, float]] = field(default_factory=dict)  # name -> range
    arm_side: dict[str, str] = field(default_factory=dict)  # joint name -> 'left'/'right'


@dataclass
class Directive:
    """A masked directive; fields left ``None`` are inactive.

    Example::

        walk = Directive(velocity=(0.3, 0.0, 0.0), stand=False)
        squat = Directive(stand=True, base_height=0.55, base_pitch=0.3)
        grip = Directive(stand=True, hands={"left": (0.35, 0.17, 0.0), "right": (0.35, -0.17, 0.0)})
    """

    velocity: tuple[float, float, float] | None = None  # (vx, vy, yaw rate), base frame
    stand: bool = True  # True: stand still with feet together; False: step (walk)
    base_height: float | None = None  # pelvis height, m
    base_pitch: float | None = None  # torso pitch, rad
    arm_joints: dict[str, float] = field(default_factory=dict)  # active per joint present
    hands: dict[str, tuple[float, float, float]] = field(default_factory=dict)  # base frame, m
    # (pitch, yaw) of both hands, rad, with hand targets only: the hands' long axes pitched
    # down by ``pitch`` and the palms facing each other across the base turned by ``yaw``.
    # Without it a hand's orientation is free, and a box squeezed between the palms turns
    # with the forearms (in a hip hinge the palms turned to face fore and aft).
    palms: tuple[float, float] | None = None

    @property
    def velocity_active(self) -> bool:
        return self.velocity is not None

    def planar_velocity(self) -> np.ndarray:
        """(vx, vy, yaw rate), zero if inactive or standing."""
        if self.velocity is None or self.stand:
            return np.zeros(3)
        return np.asarray(self.velocity, dtype=float)

    def validate(self, limits: DirectiveLimits) -> Directive:
        """Raise DirectiveError naming the first bad component; return self when valid."""
        if self.velocity is not None:
            if len(self.velocity) != 3:
                raise DirectiveError(f"velocity must be (vx, vy, yaw_rate), got {self.velocity}")
            for name, value, (low, high) in zip(
                ("vx", "vy", "yaw_rate"),
                self.velocity,
                (limits.vx, limits.vy, limits.yaw_rate),
            ):
                _check_range(name, value, low, high)
        if self.base_height is not None:
            _check_range("base_height", self.base_height, *limits.base_height)
        if self.base_pitch is not None:
            _check_range("base_pitch", self.base_pitch, *limits.base_pitch)
        for joint, value in self.arm_joints.items():
            if joint not in limits.arm_joints:
                known = ", ".join(sorted(limits.arm_joints)) or "none"
                raise DirectiveError(f"unknown arm joint {joint!r}; valid: {known}")
            _check_range(joint, value, *limits.arm_joints[joint])
        for side, target in self.hands.items():
            if side not in SIDES:
                raise DirectiveError(f"unknown hand {side!r}; valid: left, right")
            if len(target) != 3 or not np.all(np.isfinite(target)):
                raise DirectiveError(f"hand {side} target must be 3 finite numbers, got {target}")
            reach = float(np.linalg.norm(target))
            if reach > limits.hand_reach:
                raise DirectiveError(
                    f"hand {side} target {reach:.2f} m from the base is beyond reach "
                    f"({limits.hand_reach:.2f} m)"
                )
            clashing = [j for j in self.arm_joints if limits.arm_side.get(j) == side]
            if clashing:
                raise DirectiveError(
                    f"both arm joints ({clashing[0]}) and a hand position are active for the "
                    f"{side} arm; give one or the other"
                )
        if self.palms is not None:
            if len(self.palms) != 2:
                raise DirectiveError(f"palms must be (pitch, yaw), got {self.palms}")
            if not self.hands:
                raise DirectiveError("palms needs hand targets: give hands as well, or no palms")
            _check_range("palm pitch", self.palms[0], *limits.palm_pitch)
            _check_range("palm yaw", self.palms[1], *limits.palm_yaw)
        return self


def _check_range(name: str, value: float, low: float, high: float) -> None:
    if not np.isfinite(value) or not low <= value <= high:
        raise DirectiveError(f"{name} = {value} is out of range [{low:g}, {high:g}]")
