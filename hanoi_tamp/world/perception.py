"""AprilTag-like perception: what the robot believes about boxes, towers and its own pose.

The backend hands :class:`Perception` the ground truth (:class:`GroundTruth`) at the
perception rate; what comes out is a :class:`Percept` with field of view, range, occlusion,
drop-outs, range-dependent noise, odometry drift and tag-based localization.  Skills and the
executor see only percepts; ground truth stays with the backend and the metrics.

Example::

    perception = Perception(PerceptionConfig(), np.random.default_rng(seed), occluded=ray_test)
    percept = perception.reset(truth)          # exact start pose, first look
    percept = perception.update(truth)         # every perception tick (10-30 Hz)
    box_in_base, box_yaw_in_base = percept.box_in_base("b1")
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from hanoi_tamp.world.localization import PoseFilter, ResetLocalizer

# occluded(camera_pos, point, box_name) -> True when the line of sight is blocked; box_name is
# None for a tower tag.  Given by the backend (a MuJoCo ray cast); None means never occluded.
OcclusionTest = Callable[[np.ndarray, np.ndarray, str | None], bool]


# --- small geometry helpers, quaternions (w, x, y, z) -------------------------------------


def wrap_angle(angle: float) -> float:
    """``angle`` wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (apply ``b`` first, then ``a``)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def quat_from_yaw(yaw: float) -> np.ndarray:
    """Rotation by ``yaw`` about world z."""
    return np.array([math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)])


def yaw_of_quat(quat: np.ndarray) -> float:
    """Heading of the rotated x axis in the world xy plane."""
    w, x, y, z = quat
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def footprint_yaw(quat: np.ndarray) -> float:
    """Heading of a box's footprint: of its axes that are not the most vertical one, the
    first's heading.  The same as :func:`yaw_of_quat` for a box standing on its bottom; a
    box rolled onto a side keeps a steady yaw (its x axis then points up, and that
    axis's heading is noise)."""
    rot = quat_to_mat(quat)
    axis = 1 if _most_vertical(rot) == 0 else 0
    return math.atan2(rot[1, axis], rot[0, axis])


def up_axis(quat: np.ndarray) -> tuple[float, float, float]:
    """A box's edge axis nearest vertical, pointing up, in the world frame (unit)."""
    rot = quat_to_mat(quat)
    up = _most_vertical(rot)
    axis = rot[:, up] * math.copysign(1.0, rot[2, up])
    return float(axis[0]), float(axis[1]), float(axis[2])


def _most_vertical(rot: np.ndarray) -> int:
    """Which of a rotation's axes (columns) is nearest the world's vertical."""
    return int(np.argmax(np.abs(rot[2])))


def quat_to_mat(quat: np.ndarray) -> np.ndarray:
    """3x3 rotation matrix of a unit quaternion."""
    w, x, y, z = quat
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


# --- ground truth (from the backend) ------------------------------------------------------


@dataclass
class TrueBox:
    """A box as the simulator has it: centre, orientation and full edge lengths."""

    name: str
    pos: np.ndarray  # (3,) world
    quat: np.ndarray  # (4,) world
    size: np.ndarray  # (3,) full edges along the box's own axes


@dataclass
class GroundTruth:
    """What the backend knows at one instant; the camera's +x looks ahead, +y left, +z up."""

    time: float
    base_pos: np.ndarray  # (3,)
    base_quat: np.ndarray  # (4,)
    camera_pos: np.ndarray  # (3,)
    camera_quat: np.ndarray  # (4,)
    boxes: dict[str, TrueBox]
    towers: dict[str, tuple[float, float, float]]  # x, y, yaw of each tower (its centre)
    # world point of each tower's tag (on its marker, beside the stack); a tower missing
    # here shows its tag at its centre on the floor
    tower_tags: dict[str, np.ndarray] = field(default_factory=dict)


# --- configuration ------------------------------------------------------------------------


class PerceptionConfig(BaseModel):
    """Noise, field of view and drift of the perception model (defaults: a head camera with
    AprilTags and legged odometry).

    Noise stds grow linearly with the camera-to-tag range: ``base + per_m * range``.
    Odometry drift is a random walk whose variance grows linearly with the path length and
    the angle turned, so the std after ``D`` metres is ``odom_pos_drift_per_m * sqrt(D)``
    whatever the update rate.
    """

    model_config = ConfigDict(extra="forbid")

    noise_free: bool = Field(False, description="no noise, drop-outs or drift; FOV still applies")
    omniscient: bool = Field(
        False, description="every box and tower tag detected every update (debugging)"
    )
    horizontal_fov: float = Field(1.5, gt=0.0, lt=math.pi, description="rad, full angle")
    vertical_fov: float = Field(1.2, gt=0.0, lt=math.pi, description="rad, full angle")
    max_range: float = Field(4.0, gt=0.0, description="m, camera to tag centre")
    min_range: float = Field(0.15, ge=0.0, description="m; closer tags do not fit the image")
    pos_noise_base: float = Field(0.004, ge=0.0, description="m, position std per axis")
    pos_noise_per_m: float = Field(0.004, ge=0.0, description="m of std per m of range")
    yaw_noise_base: float = Field(0.01, ge=0.0, description="rad, yaw std")
    yaw_noise_per_m: float = Field(0.005, ge=0.0, description="rad of std per m of range")
    size_noise: float = Field(
        0.002, ge=0.0, description="m, std of a box's edge error (drawn once per box)"
    )
    dropout_prob: float = Field(
        0.02, ge=0.0, le=1.0, description="chance a visible tag is missed, per tag per update"
    )
    odom_pos_drift_per_m: float = Field(
        0.02, ge=0.0, description="m, xy std per axis after 1 m travelled"
    )
    odom_yaw_drift_per_rad: float = Field(
        0.02, ge=0.0, description="rad, yaw std after turning 1 rad"
    )
    odom_yaw_drift_per_m: float = Field(
        0.01, ge=0.0, description="rad, yaw std after 1 m travelled"
    )
    localization: Literal["filter", "reset"] = Field(
        "filter",
        description="how the pose estimate uses tower-tag fixes: 'filter' fuses them with "
        "odometry (a Kalman filter), 'reset' jumps to each fix",
    )


# --- beliefs ------------------------------------------------------------------------------


@dataclass
class BoxBelief:
    """A box as the robot believes it, in the believed world frame."""

    name: str
    pos: np.ndarray  # (3,)
    quat: np.ndarray  # (4,)
    size: np.ndarray  # (3,) full edges
    last_seen: float  # time of the detection this estimate comes from
    visible: bool  # detected in the latest update


@dataclass
class TowerBelief:
    """A tower location as the robot believes it (from the prior map until first seen)."""

    name: str
    x: float
    y: float
    yaw: float
    last_seen: float  # -inf while only the prior map is known
    visible: bool


@dataclass
class Percept:
    """Everything the robot believes after one perception update.

    ``boxes`` holds only boxes seen at least once; a box out of view keeps its last estimate
    with ``visible`` False.  ``known_boxes`` are the box ids the task declares (every tag id),
    seen or not, so that unseen boxes can be named.
    """

    time: float
    base_pos: np.ndarray  # (3,) believed; z is the true base height (from kinematics)
    base_yaw: float
    base_quat: np.ndarray  # (4,) believed
    boxes: dict[str, BoxBelief]
    towers: dict[str, TowerBelief]
    localized: bool  # a tower tag corrected the base pose in this update
    known_boxes: list[str] = field(default_factory=list)

    @property
    def base_pose_2d(self) -> tuple[float, float, float]:
        """Believed base ``(x, y, yaw)`` in the world."""
        return float(self.base_pos[0]), float(self.base_pos[1]), float(self.base_yaw)

    def box_in_base(self, name: str) -> tuple[np.ndarray, float]:
        """Box centre and yaw in the believed base frame.

        The frame is yaw-only, with its origin on the floor under the believed base, so the
        returned z is the box centre's height above the floor.
        """
        if name not in self.boxes:
            raise KeyError(f"box {name!r} has not been seen; seen boxes: {sorted(self.boxes)}")
        box = self.boxes[name]
        c, s = math.cos(self.base_yaw), math.sin(self.base_yaw)
        dx, dy = box.pos[0] - self.base_pos[0], box.pos[1] - self.base_pos[1]
        pos = np.array([c * dx + s * dy, -s * dx + c * dy, box.pos[2]])
        return pos, wrap_angle(footprint_yaw(box.quat) - self.base_yaw)

    def to_dict(self) -> dict:
        """Plain JSON-ready form (for traces)."""
        return {
            "time": self.time,
            "base_pos": self.base_pos.tolist(),
            "base_yaw": self.base_yaw,
            "base_quat": self.base_quat.tolist(),
            "localized": self.localized,
            "known_boxes": list(self.known_boxes),
            "boxes": {
                n: {
                    "pos": b.pos.tolist(),
                    "quat": b.quat.tolist(),
                    "size": b.size.tolist(),
                    "last_seen": b.last_seen,
                    "visible": b.visible,
                }
                for n, b in self.boxes.items()
            },
            "towers": {
                n: {"x": t.x, "y": t.y, "yaw": t.yaw, "last_seen": t.last_seen}
                | {"visible": t.visible}
                for n, t in self.towers.items()
            },
        }


# --- the model ----------------------------------------------------------------------------


def _pose_2d(pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    return np.array([pos[0], pos[1], yaw_of_quat(quat)])


class Perception:
    """Turns ground truth into what the robot believes, update by update.

    Rules:

    * A tag is detected when its centre (a box's centre; a tower's tag on its floor marker,
      beside the stack, see :attr:`GroundTruth.tower_tags`) is within
      ``[min_range, max_range]`` of the camera, inside the pinhole field of view, not
      occluded, and not dropped out.  ``omniscient`` skips all of these tests.
    * Between updates the believed base pose integrates the true planar displacement (in the
      previous base frame) plus odometry noise.  When a tower tag is detected, the closest
      detected tower gives a pose fix: the true pose plus that tag's noise.  The robot's
      estimator (:mod:`hanoi_tamp.world.localization`) fuses fixes with odometry in a Kalman
      filter, whose noise model is this configuration's; ``localization="reset"`` instead
      jumps to each fix, discarding the drift accumulated so far and keeping the fix's noise.
    * A detection is the true pose plus range-dependent noise, expressed in the world through
      the believed base pose: the believed world is the true one moved by the planar error
      ``believed_base * true_base^-1``, the same for boxes, towers and the base, so relative
      poses carry only tag noise while absolute ones carry the drift.
    * Towers start from a prior map given at :meth:`reset` (by default the true tower poses);
      a detection replaces the believed tower pose, so it lives in the robot's (possibly
      drifted) frame like the boxes.
    * A box's size is its true size plus an error drawn once, at its first detection.
    """

    def __init__(
        self,
        config: PerceptionConfig,
        rng: np.random.Generator,
        occluded: OcclusionTest | None = None,
    ):
        self.config = config
        self.rng = rng
        self.occluded = occluded
        self._belief: np.ndarray | None = None  # believed base (x, y, yaw)
        self._localizer: ResetLocalizer | None = None
        self._last_true = np.zeros(3)
        self._boxes: dict[str, BoxBelief] = {}
        self._towers: dict[str, TowerBelief] = {}
        self._size_error: dict[str, np.ndarray] = {}
        self._known_boxes: list[str] = []
        self._blind_until = -math.inf

    # -- public --

    def blind(self, until: float) -> None:
        """Miss every tag until simulated time ``until``: a camera drop-out, for tests and
        benchmarks. Odometry and the remembered boxes carry on."""
        self._blind_until = until

    def reset(
        self,
        truth: GroundTruth,
        tower_map: dict[str, tuple[float, float, float]] | None = None,
    ) -> Percept:
        """Start an episode: the start pose is known exactly, then the robot looks once.

        The first look is noisy but drops no tag in view (a short look standing still).
        ``tower_map`` is the prior map of tower poses (x, y, yaw); None takes the true ones.
        """
        self._last_true = _pose_2d(truth.base_pos, truth.base_quat)
        self._belief = self._last_true.copy()
        exact = self.config.noise_free or self.config.localization == "reset"
        self._localizer = (ResetLocalizer if exact else PoseFilter)(tuple(self._belief))
        self._boxes = {}
        self._size_error = {}
        self._known_boxes = sorted(truth.boxes)
        self._blind_until = -math.inf
        prior = truth.towers if tower_map is None else tower_map
        self._towers = {
            name: TowerBelief(name, float(x), float(y), float(yaw), -math.inf, False)
            for name, (x, y, yaw) in prior.items()
        }
        # The first look is taken standing still for a moment, so a tag in view is never
        # dropped; no localization either, as it would only add noise to an exact pose.
        return self._observe(truth, localize=False, dropouts=False)

    def update(self, truth: GroundTruth) -> Percept:
        """One perception tick: odometry, tag detection, localization, memory."""
        if self._belief is None:
            raise RuntimeError("Perception.update() called before reset()")
        self._integrate_odometry(_pose_2d(truth.base_pos, truth.base_quat))
        return self._observe(truth, localize=True, dropouts=True)

    # -- internals --

    def _noise(self, std: float, size: int | None = None) -> np.ndarray | float:
        """Gaussian noise; exactly zero (and no random draw) in noise-free mode."""
        if self.config.noise_free or std == 0.0:
            return 0.0 if size is None else np.zeros(size)
        return self.rng.normal(0.0, std, size)

    def _tag_std(self, distance: float) -> tuple[float, float]:
        cfg = self.config
        return (
            cfg.pos_noise_base + cfg.pos_noise_per_m * distance,
            cfg.yaw_noise_base + cfg.yaw_noise_per_m * distance,
        )

    def _detect(
        self, truth: GroundTruth, point: np.ndarray, box: str | None, dropouts: bool
    ) -> float | None:
        """Range to the tag when it is detected this update, else None."""
        cfg = self.config
        if dropouts and truth.time < self._blind_until:
            return None
        offset = np.asarray(point, dtype=float) - truth.camera_pos
        distance = float(np.linalg.norm(offset))
        if cfg.omniscient:
            return distance
        in_camera = quat_to_mat(truth.camera_quat).T @ offset
        if not cfg.min_range <= distance <= cfg.max_range or in_camera[0] <= 0.0:
            return None
        # Pinhole image: the tag's image coordinates must fall inside the sensor.
        if abs(in_camera[1]) > in_camera[0] * math.tan(0.5 * cfg.horizontal_fov):
            return None
        if abs(in_camera[2]) > in_camera[0] * math.tan(0.5 * cfg.vertical_fov):
            return None
        if self.occluded is not None and self.occluded(
            truth.camera_pos.copy(), np.asarray(point, dtype=float).copy(), box
        ):
            return None
        dropped = (
            dropouts
            and not cfg.noise_free
            and cfg.dropout_prob > 0.0
            and self.rng.random() < cfg.dropout_prob
        )
        return None if dropped else distance

    def _integrate_odometry(self, true_pose: np.ndarray) -> None:
        cfg = self.config
        prev = self._last_true
        c, s = math.cos(prev[2]), math.sin(prev[2])
        dxw, dyw = true_pose[0] - prev[0], true_pose[1] - prev[1]
        step = np.array([c * dxw + s * dyw, -s * dxw + c * dyw, wrap_angle(true_pose[2] - prev[2])])
        travelled = math.hypot(step[0], step[1])
        # Random-walk noise: variance proportional to the step, so drift is rate-independent.
        pos_std = cfg.odom_pos_drift_per_m * math.sqrt(travelled)
        yaw_std = math.sqrt(
            cfg.odom_yaw_drift_per_rad**2 * abs(step[2]) + cfg.odom_yaw_drift_per_m**2 * travelled
        )
        step[:2] += self._noise(pos_std, 2)
        step[2] += self._noise(yaw_std)
        self._localizer.predict(step, np.array([pos_std**2, pos_std**2, yaw_std**2]))
        self._belief = self._localizer.pose
        self._last_true = true_pose

    def _observe(self, truth: GroundTruth, localize: bool, dropouts: bool) -> Percept:
        true_pose = _pose_2d(truth.base_pos, truth.base_quat)
        self._last_true = true_pose

        for belief in self._towers.values():
            belief.visible = False
        tower_hits: dict[str, float] = {}
        for name in sorted(truth.towers):
            x, y, _ = truth.towers[name]
            tag = truth.tower_tags.get(name, np.array([x, y, 0.0]))
            distance = self._detect(truth, tag, None, dropouts)
            if distance is not None:
                tower_hits[name] = distance

        localized = localize and bool(tower_hits)
        if localized:
            pos_std, yaw_std = self._tag_std(min(tower_hits.values()))
            fix = true_pose.copy()
            fix[:2] += self._noise(pos_std, 2)
            fix[2] = wrap_angle(fix[2] + self._noise(yaw_std))
            self._localizer.correct(fix, np.array([pos_std**2, pos_std**2, yaw_std**2]))
            self._belief = self._localizer.pose

        # The planar error that maps the true world into the believed one.
        err_yaw = wrap_angle(self._belief[2] - true_pose[2])
        ce, se = math.cos(err_yaw), math.sin(err_yaw)

        def to_believed(p: np.ndarray) -> np.ndarray:
            dx, dy = p[0] - true_pose[0], p[1] - true_pose[1]
            return np.array(
                [
                    self._belief[0] + ce * dx - se * dy,
                    self._belief[1] + se * dx + ce * dy,
                    p[2],
                ]
            )

        for name, distance in tower_hits.items():
            x, y, yaw = truth.towers[name]
            pos_std, yaw_std = self._tag_std(distance)
            measured = np.array([x, y, 0.0])
            measured[:2] += self._noise(pos_std, 2)
            believed = to_believed(measured)
            self._towers[name] = TowerBelief(
                name,
                float(believed[0]),
                float(believed[1]),
                wrap_angle(yaw + self._noise(yaw_std) + err_yaw),
                truth.time,
                True,
            )

        for belief in self._boxes.values():
            belief.visible = False
        for name in sorted(truth.boxes):
            if name not in self._known_boxes:
                self._known_boxes.append(name)
            box = truth.boxes[name]
            distance = self._detect(truth, box.pos, name, dropouts)
            if distance is None:
                continue
            pos_std, yaw_std = self._tag_std(distance)
            measured = np.asarray(box.pos, dtype=float) + self._noise(pos_std, 3)
            yaw_error = self._noise(yaw_std) + err_yaw
            quat = quat_mul(quat_from_yaw(yaw_error), np.asarray(box.quat, dtype=float))
            if name not in self._size_error:
                self._size_error[name] = np.asarray(self._noise(self.config.size_noise, 3))
            self._boxes[name] = BoxBelief(
                name,
                to_believed(measured),
                quat / np.linalg.norm(quat),
                np.asarray(box.size, dtype=float) + self._size_error[name],
                truth.time,
                True,
            )
        return self._snapshot(truth, localized)

    def _snapshot(self, truth: GroundTruth, localized: bool) -> Percept:
        """A percept that later updates cannot mutate."""
        base_yaw = float(self._belief[2])
        err_yaw = wrap_angle(base_yaw - yaw_of_quat(truth.base_quat))
        return Percept(
            time=truth.time,
            base_pos=np.array([self._belief[0], self._belief[1], truth.base_pos[2]]),
            base_yaw=base_yaw,
            base_quat=quat_mul(quat_from_yaw(err_yaw), np.asarray(truth.base_quat, dtype=float)),
            boxes={
                n: BoxBelief(n, b.pos.copy(), b.quat.copy(), b.size.copy(), b.last_seen, b.visible)
                for n, b in self._boxes.items()
            },
            towers={
                n: TowerBelief(n, t.x, t.y, t.yaw, t.last_seen, t.visible)
                for n, t in self._towers.items()
            },
            localized=localized,
            known_boxes=list(self._known_boxes),
        )
