"""Humanoid Hanoi instances: the scene parameters of one episode, their file form and sampler.

:func:`sample_instance` draws from the published simulation distribution
(:data:`SAMPLING`); a :class:`HanoiInstance` saved as JSON replays the same episode.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError, field_validator, model_validator

from hanoi_tamp.config_files import describe_validation_error, read_model_file
from hanoi_tamp.errors import BadInputError
from hanoi_tamp.world.randomization import DynamicsParams, sample_dynamics

POINT_MASS = 0.3
"""kg; the point mass at the centre of every box's bottom face (the items inside)."""


@dataclass(frozen=True)
class SamplingDistribution:
    """The published simulation instance distribution (all ranges uniform, SI units)."""

    radius: tuple[float, float] = (1.5, 2.5)
    """m; workspace radius, the towers stand on the circle of this radius about the origin."""
    n_towers: int = 3
    min_tower_separation: float = 0.9
    """m; every pairwise (chord) distance; polar angles are rejection-sampled until it holds."""
    size_bins: dict[str, tuple[float, float]] = field(
        default_factory=lambda: {
            "small": (0.26, 0.29),
            "medium": (0.29, 0.32),
            "large": (0.32, 0.35),
        }
    )
    """m; per category, each edge drawn independently within the bin."""
    size_range: tuple[float, float] = (0.26, 0.35)
    """m; split into N equal consecutive bins for N != 3 boxes."""
    mass: tuple[float, float] = (0.5, 3.0)
    """kg; total box mass, including :data:`POINT_MASS`."""
    friction: tuple[float, float] = (0.5, 0.7)
    """Sliding friction coefficient of the box."""
    rolling_friction: float = 0.02
    torsional_friction: float = 0.005


SAMPLING = SamplingDistribution()


class BoxSpec(BaseModel):
    """One box: full edge lengths (m), total mass (kg) and friction coefficients."""

    model_config = ConfigDict(extra="forbid", use_attribute_docstrings=True)

    name: str
    size: tuple[float, float, float]
    """m; full edge lengths along x, y, z."""
    mass: float
    """kg; total, including the :data:`POINT_MASS` at the bottom-face centre."""
    friction: float
    """Sliding friction coefficient."""
    rolling_friction: float = SAMPLING.rolling_friction
    torsional_friction: float = SAMPLING.torsional_friction
    category: str
    """``small``/``medium``/``large`` for three boxes, ``size-k`` (k from 1) otherwise."""

    @field_validator("size")
    @classmethod
    def _size_positive(cls, size: tuple[float, float, float]) -> tuple[float, float, float]:
        if not all(edge > 0 for edge in size):
            raise ValueError(f"every edge must be > 0 m, got {list(size)}")
        return size

    @field_validator("mass")
    @classmethod
    def _mass_holds_point_mass(cls, mass: float) -> float:
        if not mass >= POINT_MASS:
            raise ValueError(f"must be >= {POINT_MASS} kg (the point mass inside), got {mass}")
        return mass

    @field_validator("friction", "rolling_friction", "torsional_friction")
    @classmethod
    def _friction_non_negative(cls, value: float) -> float:
        if not value >= 0:
            raise ValueError(f"must be >= 0, got {value}")
        return value


class TowerSpec(BaseModel):
    """A tower location on the floor: position (m) and yaw (rad, facing outward)."""

    model_config = ConfigDict(extra="forbid", use_attribute_docstrings=True)

    name: str
    x: float
    y: float
    yaw: float
    """rad; outward from the centre, i.e. the polar angle of (x, y)."""


class HanoiInstance(BaseModel):
    """Everything that varies between episodes: towers, boxes, start, goal and dynamics.

    Example::

        instance = sample_instance(seed=7)
        instance.save("episode_7.json")
        assert HanoiInstance.load("episode_7.json") == instance
    """

    model_config = ConfigDict(extra="forbid", use_attribute_docstrings=True)

    version: int = 1
    """File format version; this build reads version 1."""
    seed: int
    """The seed :func:`sample_instance` drew it from."""
    robot: str = "g1"
    radius: float
    """m; the circle the towers stand on."""
    towers: list[TowerSpec]
    """``l1, l2, l3``."""
    boxes: list[BoxSpec]
    """``b1`` (smallest) .. ``bN`` (largest); all start stacked at ``start_tower``."""
    start_tower: str = "l1"
    goal_tower: str = "l3"
    robot_start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """(x m, y m, yaw rad) in the world frame."""
    dynamics: DynamicsParams | None = None
    """Robot dynamics; None means the model's nominal parameters (the no-DR setting)."""
    start_platform: float = 0.0
    """m; height of a static platform under the start tower's stack (0: none, boxes on the
    floor).  For skill benchmarks that need a box at an arbitrary support height; the
    sampler never sets it, and files without the field load with 0."""

    @field_validator("version")
    @classmethod
    def _known_version(cls, version: int) -> int:
        if version != 1:
            raise ValueError(f"{version} is not supported; this build reads version 1")
        return version

    @field_validator("start_platform")
    @classmethod
    def _platform_non_negative(cls, height: float) -> float:
        if not height >= 0:
            raise ValueError(f"must be >= 0 m (0: no platform), got {height}")
        return height

    @field_validator("radius")
    @classmethod
    def _radius_positive(cls, radius: float) -> float:
        if not radius > 0:
            raise ValueError(f"must be > 0 m, got {radius}")
        return radius

    @field_validator("towers", "boxes")
    @classmethod
    def _names_unique(cls, items: list[TowerSpec] | list[BoxSpec]) -> list:
        counts = Counter(item.name for item in items)
        duplicated = sorted(name for name, count in counts.items() if count > 1)
        if duplicated:
            raise ValueError(f"names {duplicated} appear more than once; names must be unique")
        return items

    @model_validator(mode="after")
    def _start_and_goal_towers(self) -> HanoiInstance:
        names = [tower.name for tower in self.towers]
        for role in ("start_tower", "goal_tower"):
            if getattr(self, role) not in names:
                raise ValueError(f"{role} {getattr(self, role)!r} is not one of the towers {names}")
        if self.start_tower == self.goal_tower:
            raise ValueError(
                f"start_tower and goal_tower are both {self.start_tower!r}; they must differ"
            )
        return self

    @property
    def dr_enabled(self) -> bool:
        """True in the with-DR setting (``dynamics`` is set)."""
        return self.dynamics is not None

    def tower(self, name: str) -> TowerSpec:
        """The tower called ``name``."""
        for tower in self.towers:
            if tower.name == name:
                return tower
        raise BadInputError(
            f"unknown tower {name!r}; valid: {[tower.name for tower in self.towers]}"
        )

    def save(self, path: Path | str) -> None:
        """Write the instance as indented JSON."""
        Path(path).write_text(self.model_dump_json(indent=2) + "\n")

    @classmethod
    def load(cls, path: Path | str) -> HanoiInstance:
        """Read a JSON instance file; one-line :class:`BadInputError` naming file and field."""
        return read_model_file(path, cls, "instance")


def sample_instance(
    seed: int,
    n_boxes: int = 3,
    robot: str = "g1",
    dr: bool = False,
    body_names: Sequence[str] = (),
    joint_names: Sequence[str] = (),
    goal_tower: str = "l3",
) -> HanoiInstance:
    """Draw one instance from :data:`SAMPLING`, reproducibly from ``seed``.

    One ``np.random.default_rng(seed)`` supplies everything, in this order:
    the radius; the three polar angles (redrawn together until every pair is
    at least ``min_tower_separation`` apart); then per box ``b1..bN`` its
    three edges, mass and friction; and last, if ``dr``, the dynamics
    (:func:`sample_dynamics`).  DR being last means turning it on leaves the
    scene of a seed unchanged.  For ``n_boxes != 3`` the size range is cut
    into ``n_boxes`` equal bins, the smallest for ``b1``.
    """
    if n_boxes < 1:
        raise BadInputError(f"n_boxes must be at least 1, got {n_boxes}")
    if seed < 0:
        raise BadInputError(f"seed must be a non-negative integer, got {seed}")
    if dr and not body_names:
        raise BadInputError("dr=True needs the robot's body names to randomize; none were given")
    rng = np.random.default_rng(seed)

    radius = float(rng.uniform(*SAMPLING.radius))
    angles = _tower_angles(rng, radius)
    towers = [
        TowerSpec(name=f"l{i}", x=radius * np.cos(a), y=radius * np.sin(a), yaw=a)
        for i, a in enumerate(angles, start=1)
    ]

    boxes = []
    for i, (category, (low, high)) in enumerate(_size_bins(n_boxes), start=1):
        size = tuple(rng.uniform(low, high, size=3).tolist())
        mass = float(rng.uniform(*SAMPLING.mass))
        friction = float(rng.uniform(*SAMPLING.friction))
        boxes.append(
            BoxSpec(name=f"b{i}", size=size, mass=mass, friction=friction, category=category)
        )

    dynamics = sample_dynamics(rng, body_names, joint_names) if dr else None
    try:
        return HanoiInstance(
            seed=seed,
            robot=robot,
            radius=radius,
            towers=towers,
            boxes=boxes,
            goal_tower=goal_tower,
            dynamics=dynamics,
        )
    except ValidationError as error:
        raise BadInputError(
            f"cannot sample an instance: {describe_validation_error(error)}"
        ) from None


def _tower_angles(rng: np.random.Generator, radius: float) -> list[float]:
    """Polar angles in [-pi, pi) of the towers, rejection-sampled for the minimum separation."""
    # With r >= 1.5 m and 0.9 m separation at least half of all draws are accepted,
    # so the loop ends after a few tries.
    while True:
        angles = rng.uniform(-np.pi, np.pi, size=SAMPLING.n_towers)
        points = radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)
        gaps = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)
        pairwise = gaps[np.triu_indices(SAMPLING.n_towers, k=1)]
        if pairwise.min() >= SAMPLING.min_tower_separation:
            return angles.tolist()


def _size_bins(n_boxes: int) -> list[tuple[str, tuple[float, float]]]:
    """(category, edge range in m) per box, smallest first."""
    if n_boxes == 3:
        return list(SAMPLING.size_bins.items())
    edges = np.linspace(*SAMPLING.size_range, n_boxes + 1)
    return [(f"size-{k + 1}", (float(edges[k]), float(edges[k + 1]))) for k in range(n_boxes)]
