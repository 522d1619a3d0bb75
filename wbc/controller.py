"""The WholeBodyController interface: proprioception + directive in, joint targets out.

Exactly one controller lives for a whole episode.  Skills only change the
directive stream; they never reset, swap or bypass the controller.  A
learned controller would implement the same two methods.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field

import numpy as np

from wbc.directive import Directive, DirectiveLimits
from wbc.signals import JointTargets, Proprioception


@dataclass
class Diagnostics:
    """What the controller reports each tick, for traces and benchmarks."""

    time: float = 0.0
    qp_status: str = "not run"  # "solved", or why the fallback was used
    fallback: bool = False
    support: str = "double"  # "double", "left", "right" (the stance foot)
    com_error: float = 0.0  # m, planar, measured vs planned
    dcm_error: float = 0.0  # m, planar
    # standing on both feet by choice (not stepping, not recovering from a push) with a
    # small DCM error: a skill may start the next motion (controllers that cannot tell: True)
    settled: bool = True
    base_height: float = 0.0  # m, estimated
    torso_pitch: float = 0.0  # rad, measured forward pitch of the torso (as ``base_pitch``)
    base_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))  # estimated, world
    tracking: dict[str, float] = field(default_factory=dict)  # task -> error norm
    # measured hand points in the directive's base frame (from the joint encoders), m
    hands: dict[str, np.ndarray] = field(default_factory=dict)
    # measured sole centres in the same frame: while the robot stands, a point fixed to
    # the floor stays fixed to them, however the pelvis sways or its estimate jumps
    feet: dict[str, np.ndarray] = field(default_factory=dict)
    # measured pitch of each hand's long axis below horizontal (the directive's ``palms``
    # pitch), rad
    palm_pitch: dict[str, float] = field(default_factory=dict)
    solve_ms: float = 0.0


class WholeBodyController(abc.ABC):
    """Turns a masked directive into PD targets for every actuated joint."""

    #: the control period the controller is designed for, s
    control_dt: float = 0.01

    @property
    @abc.abstractmethod
    def limits(self) -> DirectiveLimits:
        """The ranges directives are validated against for this robot."""

    @abc.abstractmethod
    def reset(self, proprio: Proprioception) -> JointTargets:
        """Start an episode from the robot's current (standing) state."""

    @abc.abstractmethod
    def step(self, proprio: Proprioception, directive: Directive) -> JointTargets:
        """One control tick."""

    @property
    @abc.abstractmethod
    def diagnostics(self) -> Diagnostics:
        """Diagnostics of the last tick."""
