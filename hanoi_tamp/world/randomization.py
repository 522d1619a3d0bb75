"""Robot dynamics randomization (DR) of the Humanoid Hanoi benchmark's with-DR setting.

The ranges are the paper's Table I; a :class:`DynamicsParams` holds one draw as
multipliers of the model's defaults, so the scene builder can apply it to any robot.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from types import MappingProxyType

import numpy as np
from pydantic import BaseModel, ConfigDict, field_validator

from hanoi_tamp.errors import BadInputError

#: Uniform DR ranges, keyed by the :class:`DynamicsParams` field they fill (paper Table I).
#: Scales are dimensionless multipliers of the model's default; ``comm_delay`` is in seconds.
DR_RANGES: Mapping[str, tuple[float, float]] = MappingProxyType(
    {
        "body_mass_scale": (0.75, 1.25),  # x default body mass
        "joint_damping_scale": (0.5, 3.5),  # x default joint damping
        "com_scale": (0.95, 1.05),  # x default CoM offset (MuJoCo body_ipos)
        "friction_scale": (0.8, 1.2),  # x default sliding friction (robot geoms, floor)
        "comm_delay": (0.002, 0.004),  # s, observation-to-action delay
    }
)


class DynamicsParams(BaseModel):
    """One set of robot dynamics, as multipliers of the model's defaults.

    Example::

        nominal = DynamicsParams.nominal(["pelvis", "torso_link"], ["left_knee_joint"])
        drawn = sample_dynamics(np.random.default_rng(0), ["pelvis"], ["left_knee_joint"])
    """

    model_config = ConfigDict(extra="forbid", use_attribute_docstrings=True)

    body_mass_scale: dict[str, float]
    """Per body name: multiplier of the body's mass."""
    joint_damping_scale: dict[str, float]
    """Per joint name: multiplier of the joint's damping."""
    com_scale: dict[str, float]
    """Per body name: multiplier of the body's CoM offset ``body_ipos``."""
    friction_scale: float
    """Multiplier of the sliding friction of the robot's geoms and the floor."""
    comm_delay: float
    """Communication delay between observation and action, in seconds."""

    @field_validator("body_mass_scale", "joint_damping_scale", "com_scale")
    @classmethod
    def _scales_positive(cls, scales: dict[str, float]) -> dict[str, float]:
        bad = {name: s for name, s in scales.items() if not s > 0}
        if bad:
            raise ValueError(f"scales must be > 0, got {bad}")
        return scales

    @field_validator("friction_scale")
    @classmethod
    def _friction_positive(cls, scale: float) -> float:
        if not scale > 0:
            raise ValueError(f"must be > 0, got {scale}")
        return scale

    @field_validator("comm_delay")
    @classmethod
    def _delay_non_negative(cls, delay: float) -> float:
        if not delay >= 0:
            raise ValueError(f"must be >= 0 s, got {delay}")
        return delay

    @classmethod
    def nominal(cls, body_names: Sequence[str], joint_names: Sequence[str]) -> DynamicsParams:
        """The model's defaults: every scale 1.0, no delay."""
        _check_unique(body_names, "body")
        _check_unique(joint_names, "joint")
        return cls(
            body_mass_scale={name: 1.0 for name in body_names},
            joint_damping_scale={name: 1.0 for name in joint_names},
            com_scale={name: 1.0 for name in body_names},
            friction_scale=1.0,
            comm_delay=0.0,
        )


def sample_dynamics(
    rng: np.random.Generator, body_names: Sequence[str], joint_names: Sequence[str]
) -> DynamicsParams:
    """Independent uniform draws from :data:`DR_RANGES`, per body and per joint.

    Draw order (fixed, so a seeded ``rng`` reproduces the draw): body masses in
    ``body_names`` order, joint dampings in ``joint_names`` order, CoM scales in
    ``body_names`` order, then the friction scale, then the delay.
    """
    _check_unique(body_names, "body")
    _check_unique(joint_names, "joint")

    def draw(field: str, n: int | None = None) -> np.ndarray:
        low, high = DR_RANGES[field]
        return rng.uniform(low, high, size=n)

    mass = draw("body_mass_scale", len(body_names))
    damping = draw("joint_damping_scale", len(joint_names))
    com = draw("com_scale", len(body_names))
    friction = float(draw("friction_scale"))
    delay = float(draw("comm_delay"))
    return DynamicsParams(
        body_mass_scale=dict(zip(body_names, mass.tolist())),
        joint_damping_scale=dict(zip(joint_names, damping.tolist())),
        com_scale=dict(zip(body_names, com.tolist())),
        friction_scale=friction,
        comm_delay=delay,
    )


def _check_unique(names: Sequence[str], kind: str) -> None:
    # Duplicates would silently collapse in the per-name dicts and shift the draw order.
    duplicated = sorted(n for n, count in Counter(names).items() if count > 1)
    if duplicated:
        raise BadInputError(f"{kind} names {duplicated} are given more than once; name each once")
