"""The MuJoCo backend: an instance's scene, PD at the physics rate, sensing, perception, monitors.

Timing: physics at 500 Hz (``PHYSICS_DT`` = 2 ms, implicit-fast integrator).
It is the lowest rate the project allows, the real gains are stable at it,
and it keeps a Hanoi episode well above real time on one core.  The
controller's period (``control_dt``, default 10 ms = 100 Hz) is a whole
number of physics steps; joint targets reach the servos after the
communication delay (0 nominal, 2-4 ms with randomization), and the PD law
is evaluated at every physics step, as a motor driver does.

Disturbances (:meth:`MujocoBackend.push`, :meth:`MujocoBackend.nudge_box`,
:meth:`MujocoBackend.pull`) apply documented external forces for tests and
benchmarks; skills and the executor never call them.
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from hanoi_tamp.backends.monitors import GroundTruthMonitor, MonitorEvent
from hanoi_tamp.errors import BadInputError
from hanoi_tamp.robots import RobotSpec, load_robot
from hanoi_tamp.world.contact_solver import DEFAULT_CONTACT_SOLVER
from hanoi_tamp.world.instance import HanoiInstance
from hanoi_tamp.world.perception import (
    GroundTruth,
    Percept,
    Perception,
    PerceptionConfig,
    TrueBox,
)
from hanoi_tamp.world.scene import HEAD_CAMERA, PHYSICS_DT, build_scene, tower_tag_point
from wbc.signals import JointTargets, Proprioception

log = logging.getLogger(__name__)

SETTLE_TIME = 0.5  # s of physics at reset so boxes and feet come to rest under load
MONITOR_DT = 0.05  # s between ground-truth checks: fine enough for metrics, cheap


@dataclass
class _Impulse:
    body: int
    force: np.ndarray
    until: float


def yaw_quat(yaw: float) -> np.ndarray:
    return np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


class MujocoBackend:
    """One simulated Humanoid Hanoi episode.

    Example::

        backend = MujocoBackend(sample_instance(seed=0))
        proprio = backend.reset()
        for _ in range(100):
            proprio = backend.step(JointTargets.hold(backend.robot.standing_q))
        percept = backend.perceive()
    """

    def __init__(
        self,
        instance: HanoiInstance,
        robot: RobotSpec | str | None = None,
        control_dt: float = 0.01,
        physics_dt: float = PHYSICS_DT,
        perception: PerceptionConfig | None = None,
        perception_seed: int | None = None,
        spec_hook: Callable[[mujoco.MjSpec], None] | None = None,
        contact_solver: str = DEFAULT_CONTACT_SOLVER,
    ):
        self.instance = instance
        self.robot = robot if isinstance(robot, RobotSpec) else load_robot(robot or instance.robot)
        self.model, self.index = build_scene(
            instance, self.robot, physics_dt, spec_hook, contact_solver
        )
        self.data = mujoco.MjData(self.model)
        substeps = control_dt / physics_dt
        if abs(substeps - round(substeps)) > 1e-9 or substeps < 1:
            raise ValueError(
                f"control_dt {control_dt} must be a multiple of physics_dt {physics_dt}"
            )
        self.substeps = int(round(substeps))
        self.control_dt = control_dt
        self._monitor_every = max(1, int(round(MONITOR_DT / control_dt)))
        self._ticks = 0
        self.delay = instance.dynamics.comm_delay if instance.dynamics else 0.0
        self.monitor = GroundTruthMonitor(self.model, self.index, instance, self.robot)
        self.perception_config = perception or PerceptionConfig()
        seed = instance.seed if perception_seed is None else perception_seed
        # Perception draws from its own stream so turning it on or off leaves physics alone.
        self._perception_rng = np.random.default_rng([seed, 7])
        self.perception = Perception(self.perception_config, self._perception_rng, self._occluded)
        # Towers do not move: their poses and tag points are fixed for the episode.
        self._towers = {t.name: (t.x, t.y, t.yaw) for t in instance.towers}
        self._tower_tags = {t.name: tower_tag_point(t.x, t.y, t.yaw) for t in instance.towers}
        self._kd = self.robot.kd
        self._limits = self.robot.torque_limits
        self._pending: deque[tuple[float, JointTargets]] = deque()
        self._impulses: list[_Impulse] = []
        self._camera = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, HEAD_CAMERA)
        self.last_torque = np.zeros(len(self.robot.joints))
        self._is_foot_geom = {}
        for side, geoms in self.index.foot_geoms.items():
            self._is_foot_geom[side] = np.zeros(self.model.ngeom, dtype=bool)
            self._is_foot_geom[side][geoms] = True

    # --- episode ----------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.data.time)

    def standing_height(self, q: np.ndarray) -> float:
        """Pelvis height at which the feet's lowest contact points touch the floor for pose q."""
        data = mujoco.MjData(self.model)  # scratch data: the simulation is not touched
        data.qpos[self.index.base_qpos : self.index.base_qpos + 7] = [0, 0, 0, 1, 0, 0, 0]
        data.qpos[self.index.joint_qpos] = q
        mujoco.mj_kinematics(self.model, data)
        lowest = min(
            data.geom_xpos[g][2] - self._geom_extent_below(g, data)
            for geoms in self.index.foot_geoms.values()
            for g in geoms
        )
        return -lowest

    def _geom_extent_below(self, geom: int, data: mujoco.MjData) -> float:
        """How far the geom reaches below its centre, for the shapes feet are made of."""
        size = self.model.geom_size[geom]
        down = np.abs(
            data.geom_xmat[geom].reshape(3, 3)[2]
        )  # |z-row|: each local axis' vertical part
        kind = self.model.geom_type[geom]
        if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            return float(size[0])
        if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            return float(size[0] + size[1] * down[2])
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            return float(down @ size)
        return float(self.model.geom_rbound[geom])

    def reset(self) -> Proprioception:
        """Put the robot at its start in the standing pose and let the scene settle."""
        # Episode set-up: the only place the simulation state is written.
        mujoco.mj_resetData(self.model, self.data)
        q = self.robot.standing_q
        x, y, yaw = self.instance.robot_start
        base = self.index.base_qpos
        self.data.qpos[base : base + 3] = [x, y, self.standing_height(q)]
        self.data.qpos[base + 3 : base + 7] = yaw_quat(yaw)
        self.data.qpos[self.index.joint_qpos] = q
        mujoco.mj_forward(self.model, self.data)
        self._pending.clear()
        self._impulses.clear()
        self._set_targets(JointTargets.hold(q))
        self.monitor.reset()
        self._ticks = 0
        hold = JointTargets.hold(q)
        for _ in range(int(round(SETTLE_TIME / self.control_dt))):
            self._advance(hold)
        self.data.time = 0.0  # the episode clock starts after settling
        self.percept = self.perception.reset(self.ground_truth())
        return self.proprioception()

    def step(self, targets: JointTargets) -> Proprioception:
        """Advance one control period with ``targets``; return what the robot senses after it."""
        self._advance(targets)
        self._ticks += 1
        if self._ticks % self._monitor_every == 0:
            self.monitor.check(self.data)
        return self.proprioception()

    def _advance(self, targets: JointTargets) -> None:
        """Step physics for one control period; targets arrive after the communication delay.

        The servos and motors are MuJoCo actuators, so the PD law runs in C at every
        physics step; Python only switches set-points and disturbances between steps.
        """
        dt = self.model.opt.timestep
        self._pending.append((self.data.time + self.delay, targets))
        remaining = self.substeps
        while remaining > 0:
            now = self.data.time
            while self._pending and self._pending[0][0] <= now + 1e-9:
                self._set_targets(self._pending.popleft()[1])
            self._set_impulses(now)
            # Run up to the next moment something changes: a delayed target or an impulse end.
            changes = [t for t, _ in self._pending] + [i.until for i in self._impulses]
            chunk = remaining
            for moment in changes:
                steps_until = int(np.ceil((moment - now) / dt - 1e-9))
                if 0 < steps_until < chunk:
                    chunk = steps_until
            mujoco.mj_step(self.model, self.data, nstep=chunk)
            remaining -= chunk
        self.last_torque = self.data.qfrc_actuator[self.index.joint_dof].copy()

    def _set_targets(self, targets: JointTargets) -> None:
        self._active = targets
        self.data.ctrl[self.index.servos] = targets.q
        feed_forward = np.zeros(len(self._kd)) if targets.tau_ff is None else targets.tau_ff.copy()
        if targets.qd is not None:
            feed_forward += self._kd * targets.qd  # the servo damps towards zero velocity
        self.data.ctrl[self.index.motors] = np.clip(feed_forward, -self._limits, self._limits)

    # --- sensing ----------------------------------------------------------
    def proprioception(self) -> Proprioception:
        adr = self.index.sensor_adr
        s = self.data.sensordata
        return Proprioception(
            time=self.time,
            q=self.data.qpos[self.index.joint_qpos].copy(),
            qd=self.data.qvel[self.index.joint_dof].copy(),
            imu_quat=s[adr["quat"] : adr["quat"] + 4].copy(),
            gyro=s[adr["gyro"] : adr["gyro"] + 3].copy(),
            accel=s[adr["acc"] : adr["acc"] + 3].copy(),
            foot_force=self.foot_forces(),
        )

    def foot_forces(self) -> dict[str, float]:
        """Normal contact force under each foot (N), as foot force sensors would give."""
        ncon = self.data.ncon
        geoms = self.data.contact.geom[:ncon]
        # With elliptic cones the first constraint row of a contact is its normal force.
        normal = self.data.efc_force[self.data.contact.efc_address[:ncon]]
        return {
            side: float(normal[is_foot[geoms].any(axis=1)].sum())
            for side, is_foot in self._is_foot_geom.items()
        }

    def ground_truth(self) -> GroundTruth:
        """The true state, for perception's model and for metrics only."""
        data, index = self.data, self.index
        base = index.base_body
        camera_pos = data.cam_xpos[self._camera].copy()
        # MuJoCo's camera looks along -z with +y up; perception wants +x forward, +z up.
        cam_mat = data.cam_xmat[self._camera].reshape(3, 3)
        forward, left, up = -cam_mat[:, 2], -cam_mat[:, 0], cam_mat[:, 1]
        camera_quat = np.zeros(4)
        mujoco.mju_mat2Quat(camera_quat, np.column_stack([forward, left, up]).flatten())
        boxes = {}
        for box in self.instance.boxes:
            body = index.box_bodies[box.name]
            boxes[box.name] = TrueBox(
                box.name, data.xpos[body].copy(), data.xquat[body].copy(), np.array(box.size)
            )
        return GroundTruth(
            time=self.time,
            base_pos=data.xpos[base].copy(),
            base_quat=data.xquat[base].copy(),
            camera_pos=camera_pos,
            camera_quat=camera_quat,
            boxes=boxes,
            towers=self._towers,
            tower_tags=self._tower_tags,
        )

    def perceive(self) -> Percept:
        """What the robot believes now (boxes, towers, its own base pose)."""
        self.percept = self.perception.update(self.ground_truth())
        return self.percept

    def _occluded(self, camera_pos: np.ndarray, point: np.ndarray, box: str | None) -> bool:
        """True if a geom other than the target box blocks the line from the camera to point."""
        direction = point - camera_pos
        distance = float(np.linalg.norm(direction))
        if distance < 1e-6:
            return False
        geom_id = np.zeros(1, dtype=np.int32)
        # Group mask: test collision-relevant groups 0-2 only (markers and tags are visual).
        groups = np.array([1, 0, 1, 0, 0, 0], dtype=np.uint8)
        hit = mujoco.mj_ray(
            self.model,
            self.data,
            camera_pos,
            direction / distance,
            groups,
            1,
            self.index.torso_body,
            geom_id,
        )
        if hit < 0 or hit > distance - 0.02:
            return False
        target = self.index.box_geoms.get(box) if box else None
        return int(geom_id[0]) != target

    @property
    def events(self) -> list[MonitorEvent]:
        return self.monitor.events

    # --- disturbances (tests and benchmarks only) -------------------------
    def push(self, impulse: np.ndarray, duration: float = 0.1) -> None:
        """Push the pelvis with ``impulse`` (N·s, world frame) spread over ``duration`` seconds."""
        self._schedule(self.index.base_body, np.asarray(impulse, float), duration)

    def pull(self, body: str, force: np.ndarray, duration: float) -> None:
        """Pull the named body with a constant ``force`` (N, world frame) for ``duration`` s:
        a load the controller is not told of (a weight hung on a hand)."""
        index = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, body)
        if index < 0:
            raise BadInputError(f"no body named {body!r} in the scene")
        force = np.asarray(force, float)
        self._schedule(index, force * duration, duration)

    def nudge_box(self, box: str, impulse: np.ndarray, duration: float = 0.05) -> None:
        """Push a box with ``impulse`` (N·s, world frame) over ``duration`` seconds."""
        self._schedule(self.index.box_bodies[box], np.asarray(impulse, float), duration)

    def _schedule(self, body: int, impulse: np.ndarray, duration: float) -> None:
        if duration <= 0:
            raise ValueError("a disturbance needs a positive duration")
        self._impulses.append(_Impulse(body, impulse / duration, self.data.time + duration))
        log.info("disturbance on body %d: %s N·s over %.3f s", body, impulse, duration)

    def _set_impulses(self, now: float) -> None:
        self._impulses = [i for i in self._impulses if i.until > now + 1e-9]
        if not self._impulses and not self.data.xfrc_applied.any():
            return
        self.data.xfrc_applied[:] = 0.0
        for impulse in self._impulses:
            self.data.xfrc_applied[impulse.body, :3] += impulse.force
