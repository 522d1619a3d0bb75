"""The model-based whole-body controller: DCM walking, balance and posture through one TSID QP.

Per tick: validate and smooth the directive; advance the gait (footsteps,
swing trajectory, DCM reference); estimate the base from the IMU and the
stance feet; choose a CoM acceleration from DCM feedback; solve the QP for
accelerations, contact forces and torques; send torques as feed-forward
with PD set-points on the predicted joint motion.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np

from wbc import tsid
from wbc.controller import Diagnostics, WholeBodyController
from wbc.directive import Directive, DirectiveLimits
from wbc.estimator import BaseEstimator, yaw_of
from wbc.gait import FootPose, Gait, GaitConfig
from wbc.robot_model import SIDES, RobotModel
from wbc.signals import JointTargets, Proprioception
from wbc.support import clip_to_polygon, convex_hull

log = logging.getLogger(__name__)
GRAVITY = 9.81
IK_DAMPING = 1e-4  # of the limbs' damped least-squares IK
IK_LIMIT_MARGIN = 0.03  # rad the arm IK keeps inside the joints' ranges
IK_STEP = 0.2  # rad, the most one IK step moves a joint


@dataclass
class WBCConfig:
    """Gains and weights; defaults tuned on the G1 (see benchmarks/wbc_bench.py)."""

    dcm_gain: float = 6.0  # 1/s; lower gains let stepping drift sideways within 10 s
    com_integral: float = 0.5  # 1/s, rejects an unknown load's CoM shift
    com_integral_limit: float = 0.05  # m
    planned_heading: bool = True  # pelvis, torso and hands follow the planned heading and its rate
    com_integral_heading: bool = True  # integrate in the heading frame (a held load turns with it)
    height_kp: float = 80.0
    height_kd: float = 18.0
    orient_kp: float = 100.0
    orient_kd: float = 20.0
    swing_kp: float = 600.0
    swing_kd: float = 50.0
    hand_kp: float = 150.0
    hand_kd: float = 25.0
    posture_kp: float = 60.0
    posture_kd: float = 12.0
    w_com: float = 20.0
    w_height: float = 40.0
    w_pelvis: float = 5.0
    w_torso: float = 5.0
    w_swing: float = 60.0
    w_hand: float = 8.0
    w_arm: float = 4.0
    w_posture: float = 0.3
    qdd_regularization: float = 1e-4
    swing_position_control: bool = True
    latency_compensation: float = 0.003  # s of look-ahead; more helps under 2-4 ms delay but
    # destabilizes without any (measured: 5 ms falls within 5 s on nominal dynamics)
    damping_compensation: float = 1.0  # share of the spec's nominal joint damping fed forward
    w_posture_legs: float = 0.02  # legs follow the tasks; posture only regularizes them
    # The ZMP and the DCM's "inside the feet" kept to the soles' convex hull (True) or to
    # the box round them in the heading frame (False).  The two are the same for feet side
    # by side, but a capture step leaves them split along a diagonal, and the box covers
    # floor neither foot touches: traced (Hanoi DR seed 1024, rising from a stack Place)
    # after a 20 cm capture step the DCM was outside the hull 0.85 s before it left the
    # box, 9 cm out by then, and the step it then took came too late.  Measured and not
    # kept (Hanoi seeds 1020-1025 with DR at 647b800): 1 of 6 complete against 4 of 6
    # with the box, the new falls in lifts and a back-off (docs/wbc.md).
    support_hull: bool = False
    max_accel: float = 0.6  # m/s² ramp of the commanded base velocity
    still_speed: float = 0.03  # m/s: slower counts as not walking (for the ramp order)
    still_yaw_rate: float = 0.05  # rad/s: slower counts as not turning
    settled_dcm_error: float = 0.03  # m; standing with less DCM error counts as settled
    height_rate: float = 0.25  # m/s ramp of the base height
    pitch_rate: float = 0.6  # rad/s ramp of the torso pitch
    arm_rate: float = 2.0  # rad/s ramp of arm joint targets
    # m/s ramp of hand targets; measured: at 0.6 the G1 tipped over backwards when its
    # hands were sent 0.37 m forward at once
    hand_rate: float = 0.2
    palm_weight: float = 0.3  # m/rad: the palm orientation's weight against hand position
    palm_rate: float = 1.5  # rad/s ramp of the palm orientation, per arm IK step (of which
    # there are arm_ik_iterations a tick with the virtual arm IK)
    # Hand-held arms' joint targets from IK on the model's own arm (True) or a step from the
    # measured joints (False).  Measured on 8 floor pickups (G1, nominal): 8 of 8 lifted
    # and 6 set down again with it, 0 of 8 lifted without (the squeezed box walked the arms
    # onto their stops).
    virtual_arm_ik: bool = True
    arm_ik_iterations: int = 2  # IK steps per tick on the model's arm
    # rad/s at most at which the arm IK, with no palms asked, returns the joints its task
    # leaves free to the nominal arm posture (None: at once).  Dropping the palms from a
    # directive frees the wrists and the elbow's swivel; returned at once (the IK's 0.2
    # rad a step), they whipped the arms: traced, Hanoi DR seeds 1054 and 1057 at
    # 8161f70, rising from a stack Place, the feet's load fell from 306 to 124 N within
    # 0.07 s, a capture step followed and the box just set down was knocked off the stack.
    arm_null_rate: float | None = 2.0
    # m the arm IK's goal may lie beyond the measured hand along the line between the
    # hands; the rest of a squeeze is the hand force's (None: the whole of it is the IK's)
    squeeze_preload: float | None = 0.01
    hand_force: bool = True  # hands: servo IK + Cartesian stiffness force, not a QP task
    hand_stiffness: float = 2500.0  # N/m of the hand force towards its target
    hand_force_max: float = 80.0  # N
    hand_force_joints: int = 4  # proximal arm joints (shoulder, elbow) that exert it; the
    # wrists only hold their servo targets, so the force does not twist the palms
    # estimate what the hands carry from the arm torques and model it as point masses at
    # the hands.  Off: the CoM integral takes up the load's CoM shift instead.  Measured
    # with the 4 cm swing height: the carry course (3 kg box, nominal) walks 9.0 m off and
    # 5.3 m on; stepping in place with a 2.4 kg box just picked off a stack falls within
    # 3 s on (also with the masses only in the CoM, only in the gravity terms, or split
    # equally between the hands) and stands off; GoTo-with-box on seeds 0-9 of the skill
    # benchmark fell 9 times on, 4 off
    load_estimation: bool = False
    # torso pitch beyond this is taken by the pelvis (a hip hinge): the waist alone cannot
    # bend the G1 far enough to reach a box on the floor
    waist_pitch_share: float = 0.45
    load_filter: float = 1.0  # s, low-pass time constant of the load estimate
    max_hand_load: float = 4.0  # kg per hand
    # A joint its actuator cannot pull off a stop (held at its torque limit against the stop
    # for stop_lock_saturation of it) is planned as locked there until the model says the
    # actuator could hold it again (stop_lock_release of its limit, with the load it showed)
    stop_lock: bool = True
    stop_lock_margin: float = 0.01  # rad from the range's end that counts as on the stop
    stop_lock_saturation: float = 0.98
    stop_lock_release: float = 0.85
    stop_lock_weight: float = 200.0
    stop_lock_delay: float = 0.1  # s on the stop at the limit before it counts as held there


@dataclass(frozen=True)
class StopLock:
    """A joint held on the end of its range by a load its actuator cannot lift."""

    stop: float  # rad, the end of the range it rests on
    upper: bool  # the upper end (the stop pushes the joint down)
    load: float  # N·m beyond the model's static torque it showed when it locked


def orientation_error(desired: np.ndarray, actual: np.ndarray) -> np.ndarray:
    """Rotation vector (world) that turns ``actual`` into ``desired``."""
    quat_d, quat_a, err = np.zeros(4), np.zeros(4), np.zeros(3)
    mujoco.mju_mat2Quat(quat_d, desired.flatten())
    mujoco.mju_mat2Quat(quat_a, actual.flatten())
    mujoco.mju_subQuat(err, quat_d, quat_a)  # in actual's frame
    return actual @ err


def rotation_from_vector(vector: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector (axis times angle)."""
    quat, mat = np.zeros(4), np.zeros(9)
    angle = float(np.linalg.norm(vector))
    axis = vector / angle if angle > 1e-12 else np.array([1.0, 0.0, 0.0])
    mujoco.mju_axisAngle2Quat(quat, axis, angle)
    mujoco.mju_quat2Mat(mat, quat)
    return mat.reshape(3, 3)


@lru_cache(maxsize=16)
def _eye(k: int) -> np.ndarray:
    eye = np.eye(k)
    eye.flags.writeable = False  # shared between calls
    return eye


@lru_cache(maxsize=16)
def _damping_eye(k: int) -> np.ndarray:
    """The limb IK's damping term for ``k`` free joints (kept: it is the same every step)."""
    eye = IK_DAMPING * np.eye(k)
    eye.flags.writeable = False
    return eye


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = (
        np.cos(roll),
        np.sin(roll),
        np.cos(pitch),
        np.sin(pitch),
        np.cos(yaw),
        np.sin(yaw),
    )
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


class ModelBasedWBC(WholeBodyController):
    """The shared controller for every skill.

    Example::

        wbc = ModelBasedWBC(load_robot("g1"))
        targets = wbc.reset(backend.reset())
        while True:
            targets = wbc.step(backend.step(targets), Directive(velocity=(0.3, 0, 0), stand=False))
    """

    def __init__(
        self,
        robot_spec,
        control_dt: float = 0.01,
        config: WBCConfig | None = None,
        gait: GaitConfig | None = None,
    ):
        self.spec = robot_spec
        self.control_dt = control_dt
        self.config = config or WBCConfig()
        self.robot = RobotModel(robot_spec)
        self._ik_data = mujoco.MjData(self.robot.model)  # the arm IK's scratch kinematics
        self._ik_jacp = np.zeros((3, self.robot.nv))
        self._ik_jacr = np.zeros((3, self.robot.nv))
        self.estimator = BaseEstimator(self.robot)
        self.gait = Gait(gait)
        self.kd = np.asarray(robot_spec.kd, dtype=float)
        self.kp = np.asarray(robot_spec.kp, dtype=float)
        self.joint_damping = np.array([j.damping for j in robot_spec.joints])
        self.torque_limits = np.asarray(robot_spec.torque_limits, dtype=float)
        self.nominal_q = np.asarray(robot_spec.standing_q, dtype=float)
        self.actuated = self.robot.dof_adr
        self._unactuated = np.setdiff1d(np.arange(self.robot.nv), self.actuated)
        # The sole rectangles shrunk to 85 % about the sole centre: the support the ZMP keeps to.
        self._shrunk_soles = {}
        for side in SIDES:
            shrunk = self.robot.sole_points[side].copy()
            shrunk[:, :2] *= 0.85
            self._shrunk_soles[side] = shrunk
        arms = [j for j in robot_spec.joints if j.group == "arms"]
        ranges = {j.name: tuple(self.robot.joint_range[i]) for i, j in enumerate(robot_spec.joints)}
        self._limits = DirectiveLimits(
            base_height=(
                0.64 * robot_spec.nominal_base_height,
                robot_spec.nominal_base_height + 0.02,
            ),
            base_pitch=(-0.1, 1.7),
            arm_joints={j.name: ranges[j.name] for j in arms},
            arm_side={j.name: j.side for j in arms},
        )
        # The arm IK keeps its targets this far inside the joints' ranges.
        self._ik_low = self.robot.joint_range[:, 0] + IK_LIMIT_MARGIN
        self._ik_high = self.robot.joint_range[:, 1] - IK_LIMIT_MARGIN
        self._arm_index = {j.name: i for i, j in enumerate(robot_spec.joints) if j.group == "arms"}
        self._arm_side_indices = {
            side: [
                i for i, j in enumerate(robot_spec.joints) if j.group == "arms" and j.side == side
            ]
            for side in SIDES
        }
        self._leg_indices = [i for i, j in enumerate(robot_spec.joints) if j.group == "legs"]
        # Joints whose stops may carry a load (see _update_stop_locks): the body's, not the
        # arms' (their servos track the hand IK, which keeps them inside their ranges).
        self._lockable = np.array([j.group != "arms" for j in robot_spec.joints])
        arm_dofs = self.robot.dof_adr[
            [i for i, j in enumerate(robot_spec.joints) if j.group == "arms"]
        ]
        self._balance_mask = np.ones(self.robot.nv)
        self._balance_mask[arm_dofs] = 0.0
        self._reach_mask = np.zeros(self.robot.nv)
        reach = [i for i, j in enumerate(robot_spec.joints) if j.group in ("arms", "waist")]
        self._reach_mask[self.robot.dof_adr[reach]] = 1.0
        self._leg_side_indices = {
            side: np.array(
                [i for i, j in enumerate(robot_spec.joints) if j.group == "legs" and j.side == side]
            )
            for side in SIDES
        }
        self._diag = Diagnostics()
        self._last: JointTargets | None = None

    @property
    def limits(self) -> DirectiveLimits:
        return self._limits

    @property
    def diagnostics(self) -> Diagnostics:
        return self._diag

    # --- episode ------------------------------------------------------------
    def reset(self, proprio: Proprioception) -> JointTargets:
        state = self.estimator.reset(proprio)
        self.robot.kinematics(state.pos, state.quat, proprio.q)
        feet = {}
        for side in SIDES:
            sole = self.robot.sole(side)
            feet[side] = FootPose(
                sole[:2].copy(), yaw_of(self.robot.rotation(self.robot.foot[side]))
            )
        self.gait.reset(feet)
        self.base_height = float(state.pos[2])
        self.nominal_height = self.base_height
        self.height_ref = self.base_height
        self.pitch_ref = 0.0
        self.velocity_ref = np.zeros(3)
        self.arm_ref = self.nominal_q.copy()
        self.hand_ref: dict[str, np.ndarray] = {}
        # Joint targets of each hand-held arm's last tick: the IK keeps the arm's redundant
        # directions (elbow swivel, wrists) there instead of where the load pushed them.
        self.arm_hold: dict[str, np.ndarray] = {}
        self.arm_virtual: dict[str, np.ndarray] = {}  # the arm IK's own configuration
        self.palm_ref: dict[str, np.ndarray] = {}  # hand orientations (base frame) the IK holds
        self.com_integral = np.zeros(2)
        self._dcm_error = np.zeros(2)
        self._dcm_excess = np.zeros(2)
        self._dcm_outside = np.zeros(2)
        self._last_qdd: np.ndarray | None = None
        self.hand_load = {side: 0.0 for side in SIDES}  # kg, estimated, at each hand point
        self.stop_locks: dict[int, StopLock] = {}  # by joint index
        self._pressed_since: dict[int, float] = {}  # joint -> when it began to strain at a stop
        self._jacobians: dict[str, np.ndarray] = {}
        self.heading = float(np.mean([p.yaw for p in feet.values()]))
        self._last = JointTargets(proprio.q.copy())
        self._diag = Diagnostics(time=proprio.time, qp_status="reset")
        return self._last

    # --- directive smoothing ------------------------------------------------
    def _smooth(self, directive: Directive) -> None:
        cfg, dt = self.config, self.control_dt
        target_v = np.array(directive.planar_velocity(), dtype=float)
        # From a walk to a turn in place, or back, the one motion ramps down before the
        # other ramps up: together they swing the body round over feet that are still
        # carrying it forwards.
        moving = np.hypot(*self.velocity_ref[:2]) > cfg.still_speed
        turning = abs(self.velocity_ref[2]) > cfg.still_yaw_rate
        if moving and np.hypot(*target_v[:2]) <= cfg.still_speed:
            target_v[2] = np.clip(
                target_v[2], -abs(self.velocity_ref[2]), abs(self.velocity_ref[2])
            )
        if turning and abs(target_v[2]) <= cfg.still_yaw_rate and not moving:
            target_v[:2] = 0.0
        step = np.array([cfg.max_accel, cfg.max_accel, 2 * cfg.max_accel]) * dt
        self.velocity_ref += np.clip(target_v - self.velocity_ref, -step, step)
        height = directive.base_height if directive.base_height is not None else self.nominal_height
        pitch = directive.base_pitch if directive.base_pitch is not None else 0.0
        # Height and pitch ramp together, arriving at the same time: straightening the legs
        # under a torso still bent over tips the G1 forwards (measured: rising from a hip
        # hinge at the separate rates fell at 1.5 rad of pelvis tilt).
        dh, dp = height - self.height_ref, pitch - self.pitch_ref
        duration = max(abs(dh) / cfg.height_rate, abs(dp) / cfg.pitch_rate, dt)
        share = min(1.0, dt / duration)
        self.height_ref += share * dh
        self.pitch_ref += share * dp
        arm_goal = self.nominal_q.copy()
        for name, value in directive.arm_joints.items():
            arm_goal[self._arm_index[name]] = value
        for side in self.hand_ref:
            # An arm under hand control is where its hand put it: when the hands are let go,
            # its joint targets ramp from there (a jump back to the posture swung the G1 over).
            arm = self._arm_side_indices[side]
            self.arm_ref[arm] = self._measured_q[arm]
        self.arm_ref += np.clip(arm_goal - self.arm_ref, -cfg.arm_rate * dt, cfg.arm_rate * dt)
        for side, target in directive.hands.items():
            goal = np.asarray(target, dtype=float)
            current = self.hand_ref.get(side)
            if current is None:
                current = self._hand_in_base(side)
            self.hand_ref[side] = current + np.clip(
                goal - current, -cfg.hand_rate * dt, cfg.hand_rate * dt
            )
        for side in list(self.hand_ref):
            if side not in directive.hands:
                del self.hand_ref[side]
                self.arm_hold.pop(side, None)
                self.arm_virtual.pop(side, None)
        if directive.palms is None:
            self.palm_ref.clear()

    def _heading_rotation(self) -> np.ndarray:
        c, s = np.cos(self.heading), np.sin(self.heading)
        return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])

    def _in_base(self, point: np.ndarray) -> np.ndarray:
        """A world point (from kinematics) in the directive's base frame."""
        return self._heading_rotation().T @ (point - self.estimator.state.pos)

    def _hand_in_base(self, side: str) -> np.ndarray:
        return self._in_base(self.robot.hand_point(side))

    def _palm_pitch(self, side: str) -> float:
        """The measured pitch of a hand's long axis below horizontal (as in ``palms``)."""
        return self._pitch_of(self.robot.hand[side])

    def _pitch_of(self, body: int) -> float:
        """The measured pitch of a body's x axis below horizontal, in the heading frame."""
        rot = self._heading_rotation().T @ self.robot.data.xmat[body].reshape(3, 3)
        return float(np.arcsin(np.clip(-rot[2, 0], -1.0, 1.0)))

    # --- the tick -----------------------------------------------------------
    def step(self, proprio: Proprioception, directive: Directive) -> JointTargets:
        directive.validate(self._limits)
        cfg, dt, robot = self.config, self.control_dt, self.robot
        self._measured_q = proprio.q
        self._smooth(directive)
        walk = not directive.stand and directive.velocity is not None
        if not walk and self.gait.phase != "stand" and not self.gait.recovering:
            # Told to stand while stepping: step on while the velocity ramps down.  Stopped
            # at once from 0.4 m/s, the G1 fell: one step cannot catch that DCM.
            walk = (
                np.hypot(*self.velocity_ref[:2]) > cfg.still_speed
                or abs(self.velocity_ref[2]) > cfg.still_yaw_rate
            )
        com_height = max(self.robot.com()[2], 0.3) if self.estimator.state is not None else 0.65
        omega = np.sqrt(GRAVITY / com_height)
        gait = self.gait.update(
            dt,
            self.velocity_ref,
            walk,
            omega,
            self._dcm_error,
            self._dcm_excess,
            self._dcm_outside,
        )
        if gait.liftoff:
            self.estimator.lift(gait.liftoff)
        state = self.estimator.update(proprio, gait.stance)
        if cfg.stop_lock:
            self._update_stop_locks(proprio)
        q, qd = proprio.q, proprio.qd
        lead = cfg.latency_compensation
        if lead > 0 and self._last_qdd is not None:
            # Plan for the state the torques will act on, not the one measured a moment ago.
            q = q + qd * lead + 0.5 * self._last_qdd[self.actuated] * lead**2
            qd = qd + self._last_qdd[self.actuated] * lead
            state.vel = state.vel + self._last_qdd[:3] * lead
        robot.set_state(state.pos, state.quat, state.vel, state.omega_local, q, qd)
        if gait.touchdown:
            self.estimator.touchdown(gait.touchdown, robot.sole(gait.touchdown))
            pose = self.gait.feet[gait.touchdown]
            pose.xy = robot.sole(gait.touchdown)[:2].copy()
        v = robot.data.qvel.copy()
        self._hand_jacobians: dict[str, np.ndarray] = {}
        if cfg.load_estimation:
            self._estimate_load(proprio)
        heading_rate = heading_acc = 0.0
        if cfg.planned_heading:
            self.heading = gait.heading
            heading_rate, heading_acc = gait.heading_rate, gait.heading_acc
        else:
            feet_yaw = [yaw_of(robot.rotation(robot.foot[s])) for s in SIDES]
            self.heading = float(np.arctan2(np.sin(feet_yaw).sum(), np.cos(feet_yaw).sum()))

        tasks: list[tsid.Task] = []
        # CoM: DCM feedback picks the ZMP, the LIPM gives the acceleration.
        J_com = robot.com_jacobian()
        com = robot.com()
        M, bias = robot.M, robot.bias
        loads = {side: m for side, m in self.hand_load.items() if m > 0.05}
        if loads:
            # What the hands carry, as point masses at the hand points: in the dynamics (so
            # the torques hold it) and in the CoM that balance moves over the feet.
            M, bias = M.copy(), bias.copy()
            total = robot.mass
            com = com * robot.mass
            J_com = J_com * robot.mass
            for side, m in loads.items():
                J = self._hand_jacobian(side)[:3]
                M += m * J.T @ J
                bias += m * GRAVITY * J[2]
                com += m * robot.hand_point(side)
                J_com += m * J
                total += m
            com, J_com = com / total, J_com / total
        com_vel = J_com @ v
        dcm = com[:2] + com_vel[:2] / omega
        dcm_error = dcm - gait.dcm_ref
        self._dcm_error = dcm_error
        rot2 = self._heading_rotation()[:2, :2] if cfg.com_integral_heading else np.eye(2)
        self.com_integral += cfg.com_integral * (rot2.T @ dcm_error) * dt
        lim = cfg.com_integral_limit
        self.com_integral = np.clip(self.com_integral, -lim, lim)
        zmp = (
            gait.dcm_ref
            - gait.dcm_ref_dot / omega
            + (1 + cfg.dcm_gain / omega) * dcm_error
            + rot2 @ self.com_integral
        )
        wanted = zmp
        zmp, dcm_inside = self._clip_to_support(np.array([zmp, dcm]), gait.stance)
        # The DCM error the clipped ZMP leaves uncorrected: only a step can take it up.
        self._dcm_excess = (wanted - zmp) / (1 + cfg.dcm_gain / omega)
        self._dcm_outside = dcm - dcm_inside  # beyond the ZMP's reach: a capture step's cue
        com_acc = omega**2 * (com[:2] - zmp) - self._drift("com", J_com, v)[:2]
        # Arms are for manipulation: the CoM is moved with the legs and the base.
        tasks.append(tsid.Task("com", J_com[:2] * self._balance_mask, com_acc, cfg.w_com))
        # Base height.
        J_base = robot.jacobian(robot.base)
        base_z = state.pos[2]
        height_acc = cfg.height_kp * (self.height_ref - base_z) - cfg.height_kd * state.vel[2]
        tasks.append(tsid.Task("height", J_base[2:3], np.array([height_acc]), cfg.w_height))
        # Pelvis upright along the heading; torso pitched as asked.
        for name, body, pitch, weight in (
            ("pelvis", robot.base, max(0.0, self.pitch_ref - cfg.waist_pitch_share), cfg.w_pelvis),
            ("torso", robot.torso, self.pitch_ref, cfg.w_torso),
        ):
            J = robot.jacobian(body)[3:]
            err = orientation_error(rpy_matrix(0.0, pitch, self.heading), robot.rotation(body))
            turning = np.array([0.0, 0.0, heading_rate])
            acc = (
                cfg.orient_kp * err
                + cfg.orient_kd * (turning - J @ v)
                + np.array([0.0, 0.0, heading_acc])
                - self._drift(name, J, v)
            )
            tasks.append(tsid.Task(name, J, acc, weight))
        # Swing foot.
        contacts: list[tsid.Contact] = []
        for side in gait.stance:
            J6 = robot.jacobian(robot.foot[side], robot.sole_offset[side])
            corners = [robot.jacobian(robot.foot[side], p)[:3] for p in robot.sole_points[side]]
            # The contact rows ask J qdd = -damping * J v; fold J̇ v into the velocity term.
            drift = self._drift(f"foot_{side}", J6, v)
            sole_yaw = yaw_of(robot.rotation(robot.foot[side]))
            contacts.append(
                tsid.Contact(side, J6, J6 @ v + drift / tsid.CONTACT_DAMPING, corners, sole_yaw)
            )
        if gait.swing is not None:
            side = gait.swing
            J6 = robot.jacobian(robot.foot[side], robot.sole_offset[side])
            pos = robot.sole(side)
            vel6 = J6 @ v
            acc_lin = (
                gait.swing_acc
                + cfg.swing_kp * (gait.swing_pos - pos)
                + cfg.swing_kd * (gait.swing_vel - vel6[:3])
            )
            err = orientation_error(
                rpy_matrix(0, 0, gait.swing_yaw), robot.rotation(robot.foot[side])
            )
            acc_ang = cfg.swing_kp * err - cfg.swing_kd * vel6[3:]
            acc6 = np.concatenate([acc_lin, acc_ang]) - self._drift(f"foot_{side}", J6, v)
            tasks.append(tsid.Task("swing", J6, acc6, cfg.w_swing))
            swing_ik = self._swing_leg_ik(side, J6, gait, dt)
        else:
            swing_ik = None
        # Hands in the base (heading) frame, else arm joints.
        heading_rot = self._heading_rotation()
        hand_sides = set(self.hand_ref)
        hand_ik: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        hand_force: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for side, target in self.hand_ref.items():
            J_full = self._hand_jacobian(side)[:3]
            goal = state.pos + heading_rot @ target
            acc = cfg.hand_kp * (goal - robot.hand_point(side)) - cfg.hand_kd * (J_full @ v)
            # Hands move with the arms and the waist only; legs and base keep balancing.
            J = J_full * self._reach_mask
            arm = np.array(self._arm_side_indices[side])
            if cfg.virtual_arm_ik:
                ik_goal = self._squeeze_limited(side, goal, heading_rot)
                q_goal = self._virtual_arm_ik(side, arm, ik_goal, heading_rot, directive.palms)
            else:
                J_ik, error = J_full, goal - robot.hand_point(side)
                if directive.palms is not None:
                    J_ik, error = self._with_palm_task(
                        side,
                        heading_rot,
                        directive.palms,
                        error,
                        self.robot.rotation(self.robot.hand[side]),
                        self._hand_jacobian(side),
                    )
                q_goal = self._limb_ik(arm, J_ik, error, hold=self.arm_hold.get(side))
            self.arm_hold[side] = q_goal
            hand_ik[side] = (arm, q_goal)
            if cfg.hand_force:
                force = cfg.hand_stiffness * (goal - robot.hand_point(side))
                norm = np.linalg.norm(force)
                if norm > cfg.hand_force_max:
                    force *= cfg.hand_force_max / norm
                proximal = arm[: cfg.hand_force_joints]
                hand_force[side] = (proximal, J_full[:, self.actuated[proximal]].T @ force)
            else:
                tasks.append(tsid.Task(f"hand_{side}", J, acc, cfg.w_hand))
        nv, nj = robot.nv, robot.nj
        posture_acc = cfg.posture_kp * (self.arm_ref - proprio.q) - cfg.posture_kd * proprio.qd
        J_post = np.zeros((nj, nv))
        J_post[np.arange(nj), self.actuated] = 1.0
        weights = np.full(nj, cfg.w_posture)
        weights[self._leg_indices] = cfg.w_posture_legs
        for side in SIDES:
            if side not in hand_sides:
                weights[self._arm_side_indices[side]] = cfg.w_arm
            elif cfg.hand_force:
                # The servos move these arms; the QP only plans them not accelerating.
                arm = self._arm_side_indices[side]
                weights[arm] = cfg.w_arm
                posture_acc[arm] = -cfg.posture_kd * proprio.qd[arm]
        tasks.append(
            tsid.Task(
                "posture", J_post * np.sqrt(weights)[:, None], posture_acc * np.sqrt(weights), 1.0
            )
        )

        upper, lower = self.torque_limits, -self.torque_limits
        if self.stop_locks:
            # Locked joints stay where their stops hold them; the stop takes what the model
            # does not know of, so the torque away from the stop is not bounded in the plan.
            locked = np.array(sorted(self.stop_locks))
            J_lock = np.zeros((len(locked), nv))
            J_lock[np.arange(len(locked)), self.actuated[locked]] = 1.0
            lock_acc = -cfg.posture_kd * proprio.qd[locked]
            tasks.append(tsid.Task("stop_lock", J_lock, lock_acc, cfg.stop_lock_weight))
            upper, lower = upper.copy(), lower.copy()
            for j, lock in self.stop_locks.items():
                if lock.upper:
                    lower[j] *= 10.0  # the upper stop pushes the joint down
                else:
                    upper[j] *= 10.0  # the lower stop pushes it up
        solution = tsid.solve(
            M,
            bias,
            self.actuated,
            tasks,
            contacts,
            upper,
            regularization=cfg.qdd_regularization,
            torque_lower=lower,
            unactuated=self._unactuated,
        )
        dcm_norm = float(np.linalg.norm(dcm_error))
        standing = self.gait.phase == "stand" and not self.gait.recovering
        diag = Diagnostics(
            time=proprio.time,
            support=self._support_name(gait),
            dcm_error=dcm_norm,
            settled=standing and dcm_norm < cfg.settled_dcm_error,
            com_error=float(np.linalg.norm(com[:2] - gait.dcm_ref)),
            base_height=float(base_z),
            torso_pitch=self._pitch_of(robot.torso),
            base_velocity=state.vel.copy(),
            hands={side: self._hand_in_base(side) for side in SIDES},
            feet={side: self._in_base(robot.sole(side)) for side in SIDES},
            palm_pitch={side: self._palm_pitch(side) for side in ("left", "right")},
        )
        if solution is None:
            diag.qp_status, diag.fallback = "infeasible: holding the last targets", True
            if not self._diag.fallback:  # say it once per streak, not every tick
                log.warning("WBC QP failed at t=%.2f; holding the last targets", proprio.time)
            self._diag = diag
            return self._last
        diag.qp_status, diag.solve_ms = solution.status, solution.solve_ms
        diag.tracking = {
            "dcm": diag.dcm_error,
            "height": abs(self.height_ref - base_z),
            "load_kg": sum(self.hand_load.values()),
        }
        self._diag = diag
        self._last_qdd = solution.qdd
        qdd = solution.qdd[self.actuated]
        half = dt / 2
        targets = JointTargets(
            q=proprio.q + proprio.qd * half + 0.5 * qdd * half**2,
            qd=proprio.qd + qdd * half,
            tau_ff=solution.tau + cfg.damping_compensation * self.joint_damping * proprio.qd,
        )
        for side in SIDES:
            if side not in hand_sides:
                # Arms given joint targets (or left to the nominal posture) are held by their
                # servos: joint friction is comparable to the small torques arms need.
                arm = self._arm_side_indices[side]
                targets.q[arm] = self.arm_ref[arm]
                targets.qd[arm] = 0.0
        for arm, q_goal in hand_ik.values():
            # Hand-held arms: the servos track the hand target's inverse kinematics.
            targets.q[arm] = q_goal
            targets.qd[arm] = 0.0
        for arm, tau in hand_force.values():
            targets.tau_ff[arm] += tau
        for j, lock in self.stop_locks.items():
            # Held on the stop: the servo presses it there rather than chasing the plan.
            targets.q[j] = lock.stop
            targets.qd[j] = 0.0
        if swing_ik is not None and cfg.swing_position_control:
            # The swing leg is light and fast: its servos track the foot trajectory
            # kinematically at the physics rate, the QP torques only feed forward.
            joints, q_goal, qd_goal = swing_ik
            targets.q[joints] = q_goal
            targets.qd[joints] = qd_goal
        self._last = targets
        return targets

    def _hand_jacobian(self, side: str) -> np.ndarray:
        """6×nv Jacobian of a hand point at this tick's state (computed once per tick)."""
        J = self._hand_jacobians.get(side)
        if J is None:
            J = self.robot.jacobian(self.robot.hand[side], self.robot.hand_offset[side])
            self._hand_jacobians[side] = J
        return J

    def _squeeze_limited(self, side: str, goal: np.ndarray, heading_rot: np.ndarray) -> np.ndarray:
        """The arm IK's goal: ``goal`` but at most ``squeeze_preload`` beyond the measured hand
        along the line between the hands.  A squeeze is then the hand force's; as a servo
        offset it bent the arm at its softest joint and turned the palm off the box face."""
        limit = self.config.squeeze_preload
        if limit is None or len(self.hand_ref) != 2:
            return goal
        across = heading_rot @ (self.hand_ref["left"] - self.hand_ref["right"])
        norm = float(np.linalg.norm(across[:2]))
        if norm < 1e-6:
            return goal
        across = across / norm
        measured = self.robot.hand_point(side)
        depth = float(across @ (goal - measured))
        return goal - across * (depth - np.clip(depth, -limit, limit))

    def _virtual_arm_ik(
        self,
        side: str,
        arm: np.ndarray,
        goal: np.ndarray,
        heading_rot: np.ndarray,
        palms: tuple[float, float] | None,
    ) -> np.ndarray:
        """Joint targets of a hand-held arm: IK on the model's arm, not the measured one.

        The targets are a configuration of the arm (on the measured body) that puts the hand
        at ``goal`` with the palms' orientation, refined a step each tick from the last.  A
        box between the hands stops the real arm short of it; the servos' offset from the
        targets is then the squeeze, and nothing the box does to the arm moves the targets
        (taken from the measured joints, a squeezed box walked the arm onto its stops).
        """
        robot, d, cfg = self.robot, self._ik_data, self.config
        adr = robot.qpos_adr[arm]
        null_limit = None
        # Only without palms: limited with them too (62e2023), 2 of the first 12 Hanoi
        # episodes and a replay of a third fell in a floor Place's hip hinge, where none
        # had fallen before; the trouble was the drop, not the hold
        if cfg.arm_null_rate is not None and palms is None:
            null_limit = cfg.arm_null_rate * self.control_dt / cfg.arm_ik_iterations
        q_virtual = self.arm_virtual.get(side)
        if q_virtual is None:
            q_virtual = robot.data.qpos[adr].copy()
        d.qpos[:] = robot.data.qpos
        for _ in range(self.config.arm_ik_iterations):
            d.qpos[adr] = q_virtual
            mujoco.mj_kinematics(robot.model, d)
            mujoco.mj_comPos(robot.model, d)
            body = robot.hand[side]
            rot = d.xmat[body].reshape(3, 3).copy()
            point = d.xpos[body] + rot @ robot.hand_offset[side]
            jacp, jacr = self._ik_jacp, self._ik_jacr
            mujoco.mj_jac(robot.model, d, jacp, jacr, point, body)
            J, error = jacp, goal - point
            if palms is not None:
                J, error = self._with_palm_task(
                    side, heading_rot, palms, error, rot, np.vstack([jacp, jacr])
                )
            # What the task leaves free (the elbow's swivel; more without palms) goes back
            # to the nominal arm posture.
            q_virtual = self._limb_ik(
                arm, J, error, hold=self.nominal_q[arm], q=q_virtual, null_limit=null_limit
            )
        self.arm_virtual[side] = q_virtual
        return q_virtual.copy()

    def _with_palm_task(
        self,
        side: str,
        heading_rot: np.ndarray,
        palms: tuple[float, float],
        error: np.ndarray,
        actual: np.ndarray,
        J6: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The hand IK's Jacobian and error with the palm orientation's rows appended."""
        cfg = self.config
        pitch, yaw = palms
        desired = rpy_matrix(0.0, pitch, yaw)
        # The reference (base frame) turns from where the hand was towards the desired
        # orientation at a bounded rate; the error to it is not clipped, so the wrists stay
        # stiff against a box that pushes them.
        ref = self.palm_ref.get(side)
        if ref is None:
            ref = heading_rot.T @ actual
        step = heading_rot.T @ orientation_error(heading_rot @ desired, heading_rot @ ref)
        angle = float(np.linalg.norm(step))
        limit = cfg.palm_rate * self.control_dt
        if angle > limit:
            step *= limit / angle
        ref = rotation_from_vector(step) @ ref
        self.palm_ref[side] = ref
        turn = orientation_error(heading_rot @ ref, actual)
        w = cfg.palm_weight
        return np.vstack([J6[:3], w * J6[3:]]), np.concatenate([error, w * turn])

    def _update_stop_locks(self, proprio: Proprioception) -> None:
        """Lock joints an unmodelled load holds on a stop; release them once they could hold.

        A joint resting on the end of its range with its actuator at the torque limit,
        pulling away, is carried by the stop: planned as free, the QP would move the body
        with a joint that cannot move (traced: a 3 kg box in the G1's hip hinge held the
        waist pitch on its stop at 50 N·m, and the plan that counted on it tipped the robot
        over backwards as it rose).
        """
        cfg = self.config
        applied = self._applied_torque(proprio)
        if applied is None:
            return
        # What the model needs to hold each joint still (gravity, last tick's state).
        static = self.robot.bias[self.actuated]
        q, limits = proprio.q, self.torque_limits
        low, high = self.robot.joint_range[:, 0], self.robot.joint_range[:, 1]
        at_high = q >= high - cfg.stop_lock_margin
        at_low = q <= low + cfg.stop_lock_margin
        for j, lock in list(self.stop_locks.items()):
            on_stop = at_high[j] if lock.upper else at_low[j]
            holdable = abs(static[j] + lock.load) < cfg.stop_lock_release * limits[j]
            if not on_stop or holdable:
                del self.stop_locks[j]
        pulling = cfg.stop_lock_saturation * limits
        held = self._lockable & (
            (at_high & (applied <= -pulling)) | (at_low & (applied >= pulling))
        )
        for j in list(self._pressed_since):
            if not held[j]:
                del self._pressed_since[j]
        for j in np.flatnonzero(held):
            j = int(j)
            since = self._pressed_since.setdefault(j, proprio.time)
            # Straining briefly is the actuator moving it off; staying is a load it cannot lift.
            if j not in self.stop_locks and proprio.time - since >= cfg.stop_lock_delay:
                # At least this much load beyond the model's: the actuator's whole torque
                # did not take the joint off its stop.
                upper = bool(at_high[j])
                stop = float(high[j] if upper else low[j])
                self.stop_locks[j] = StopLock(stop, upper, float(applied[j] - static[j]))

    def _applied_torque(self, proprio: Proprioception) -> np.ndarray | None:
        """The torque each servo exerted on the last targets (None before the first)."""
        last = self._last
        if last is None or last.tau_ff is None:
            return None
        qd_target = np.zeros_like(proprio.qd) if last.qd is None else last.qd
        torque = self.kp * (last.q - proprio.q) + self.kd * (qd_target - proprio.qd) + last.tau_ff
        return np.clip(torque, -self.torque_limits, self.torque_limits)

    def _estimate_load(self, proprio: Proprioception) -> None:
        """What each hand carries (kg), from the torque its arm's servos exert beyond the model's.

        The servos' torque follows from the last targets and the measured joints; the model
        (without load) needs M q̈ + h + damping q̇ for the last planned accelerations.  The
        wrench at the hand point that explains the difference (least squares over the arm's
        joints) has the carried weight in its vertical force.
        """
        cfg, robot = self.config, self.robot
        torque = self._applied_torque(proprio)
        if torque is None or self._last_qdd is None:
            return
        alpha = min(1.0, self.control_dt / cfg.load_filter)
        for side in SIDES:
            arm = np.array(self._arm_side_indices[side])
            dofs = self.actuated[arm]
            applied = torque[arm]
            needed = (
                robot.M[dofs] @ self._last_qdd
                + robot.data.qfrc_bias[dofs]
                + self.joint_damping[arm] * proprio.qd[arm]
            )
            J = self._hand_jacobian(side)[:, dofs]  # 6×k
            # Jᵀ w = needed - applied  (the external wrench w on the hand).
            wrench = np.linalg.solve(J @ J.T + 1e-3 * np.eye(6), J @ (needed - applied))
            mass = float(np.clip(-wrench[2] / GRAVITY, 0.0, cfg.max_hand_load))
            self.hand_load[side] += alpha * (mass - self.hand_load[side])

    def _limb_ik(
        self,
        joints: np.ndarray,
        jacobian: np.ndarray,
        error: np.ndarray,
        hold: np.ndarray | None = None,
        q: np.ndarray | None = None,
        null_limit: float | None = None,
    ) -> np.ndarray:
        """One damped least-squares step: joint positions of ``joints`` that remove ``error``.

        ``hold``: joint positions the step returns to in the task's null space.  Without it
        the redundant joints' targets are wherever they are now, which leaves them limp: a
        held box twisted the G1's wrists by up to 80° over a 25 s carry and slipped out.
        A joint the step would take past its range stops at the limit, and the others make
        up for it (unchecked, a hand pose out of reach walked the G1's elbow and shoulder
        onto their stops and the palm turned over).  ``null_limit``: rad the null-space
        return may move a joint in this step.
        """
        J = jacobian[:, self.actuated[joints]]
        if q is None:
            q = self.robot.data.qpos[self.robot.qpos_adr[joints]]
        low, high = self._ik_low[joints], self._ik_high[joints]
        step = np.zeros(len(joints))
        fixed = np.zeros(len(joints), dtype=bool)
        for _ in range(len(joints)):
            free = ~fixed
            Jf = J[:, free]
            k = int(free.sum())
            damped = Jf.T @ Jf + _damping_eye(k)
            wanted = np.linalg.solve(damped, Jf.T @ (error - J[:, fixed] @ step[fixed]))
            if hold is not None:
                null = _eye(k) - np.linalg.solve(damped, Jf.T) @ Jf
                back = null @ (hold - q)[free]
                largest = float(np.abs(back).max(initial=0.0))
                if null_limit is not None and largest > null_limit:
                    back *= null_limit / largest
                wanted += back
            largest = float(np.abs(wanted).max(initial=0.0))
            # Scaled, not clipped joint by joint: a clipped step points elsewhere.
            step[free] = wanted * min(1.0, IK_STEP / largest) if largest > 0 else wanted
            target = q + step
            over = free & ((target < low) | (target > high))
            if not over.any():
                break
            step[over] = np.clip(target, low, high)[over] - q[over]
            fixed |= over
        return q + step

    def _swing_leg_ik(self, side: str, J6: np.ndarray, gait, dt: float):
        """Joint targets that put the swing foot on its trajectory half a tick ahead."""
        robot = self.robot
        joints = self._leg_side_indices[side]
        pos_goal = gait.swing_pos + gait.swing_vel * dt / 2
        err_pos = pos_goal - robot.sole(side)
        err_rot = orientation_error(
            rpy_matrix(0.0, 0.0, gait.swing_yaw), robot.rotation(robot.foot[side])
        )
        q_goal = self._limb_ik(joints, J6, np.concatenate([err_pos, err_rot]))
        # Joint velocities for the foot velocity, relative to the (estimated) moving base.
        J = J6[:, self.actuated[joints]]
        relative = np.concatenate([gait.swing_vel, np.zeros(3)]) - J6[:, :6] @ robot.data.qvel[:6]
        qd_goal = np.linalg.solve(J.T @ J + 1e-4 * np.eye(len(joints)), J.T @ relative)
        return joints, q_goal, qd_goal

    def _drift(self, name: str, jacobian: np.ndarray, v: np.ndarray) -> np.ndarray:
        """J̇·v by finite differences of the Jacobian between ticks (zero on the first)."""
        previous = self._jacobians.get(name)
        self._jacobians[name] = jacobian
        if previous is None or previous.shape != jacobian.shape:
            return np.zeros(jacobian.shape[0])
        return (jacobian - previous) @ v / self.control_dt

    def _support_name(self, gait) -> str:
        return "double" if len(gait.stance) == 2 else gait.stance[0]

    def _clip_to_support(self, points_xy: np.ndarray, stance: tuple[str, ...]) -> np.ndarray:
        """Each point (rows) kept inside the (slightly shrunk) stance soles' support."""
        robot = self.robot
        points = np.array(
            [
                robot.point(robot.foot[side], corner)[:2]
                for side in stance
                for corner in self._shrunk_soles[side]
            ]
        )
        if self.config.support_hull:
            return clip_to_polygon(points_xy, convex_hull(points))
        # The box round the soles, axis-aligned in the heading frame (the old rule).
        rot = self._heading_rotation()[:2, :2]
        centre = points.mean(0)
        local = (points - centre) @ rot
        z = (np.atleast_2d(points_xy) - centre) @ rot
        z = np.clip(z, local.min(0), local.max(0))
        return centre + z @ rot.T
