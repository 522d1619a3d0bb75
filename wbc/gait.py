"""Stepping: phases, footsteps from the velocity directive, swing trajectories, DCM reference.

The gait alternates single support (``single_support`` s) and double
support (``double_support`` s).  Footsteps come from the commanded base
velocity around the body centre; the divergent component of motion (DCM)
reference is planned backwards over a short horizon of footsteps, with the
virtual repellent point on the stance foot (Englsberger et al., 2015).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

SIDE_SIGN = {"left": 1.0, "right": -1.0}
OTHER = {"left": "right", "right": "left"}


def rot_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s], [s, c]])


@dataclass
class FootPose:
    xy: np.ndarray
    yaw: float


@dataclass
class GaitConfig:
    # Measured (tests of walking 10 s and a 20 s GoTo-like program of turns, walks, back
    # and side steps, DR seeds): 0.40 + 0.10 s fell in 16 of 31 and 8 of 12 trials,
    # 0.50 + 0.03 s with excess_adjust 0.6 in 0 of 49 up to 0.4 m/s and 0 of 24 programs
    single_support: float = 0.50
    double_support: float = 0.03
    start_shift: float = 0.40  # weight shift before the first step
    step_width: float = 0.24  # m between sole centres
    min_width: float = 0.17
    swing_height: float = 0.04
    max_stride: float = 0.30  # m of body travel per step
    max_turn: float = 0.55  # rad per step
    # share of the predicted DCM error at touchdown added to a step; measured on 6 seeds of
    # turn-walk-turn GoTos at 0.25 m/s: 1.0 fell 6/6, 0.7 3/6, 0.4 1/6, 0.0 4/6 (the ZMP
    # feedback corrects the same error: the two together overcorrect)
    step_adjust: float = 0.4
    # share of the DCM error the ZMP cannot correct (it would leave the stance foot) added
    # to a step on top of that: grown to touchdown, it is where the DCM will be
    excess_adjust: float = 0.6
    max_adjust: float = 0.15  # m
    # A robot told to stand steps when its DCM is this far outside the feet (the ZMP's
    # region), m; None: it never does.  Without it a 10 N·s forward push on the standing
    # G1 fell: the ankles held the DCM just beyond the toes for 0.4 s, then it ran away
    recovery_outside: float | None = 0.01
    recovery_shift: float = 0.10  # s of weight shift before a recovery step
    recovery_swing: float = 0.30  # s of single support in a recovery step (the DCM grows
    # e^(omega t) in it: 6x in the 0.5 s of a walking step, 3x in 0.3 s)
    max_recovery_step: float = 0.40  # m from the stance foot
    # m a recovery step lands beyond the DCM: a sole's ZMP reaches only 6.7 cm ahead of
    # its centre, so a DCM arriving over the centre is still one the foot can stop
    recovery_margin: float = 0.04
    # m of DCM error from the walking plan at which a step becomes a capture step and the
    # robot stops (None: never).  Walking on the G1 keeps the error under 1-3 cm
    catch_error: float | None = 0.08
    # m of DCM error from the walking plan at the end of a double support beyond which the
    # next foot stays down until the DCM has settled (None: it always lifts)
    hold_error: float | None = 0.05
    # m of that error towards the foot about to lift beyond which it stays down as well:
    # the stance foot's ZMP cannot pull a DCM back from its far side (about 3 cm of sole
    # beside its centre, and the feedback asks 2.6 times the error).  Traced (Hanoi DR
    # 1056, a carry's final approach): 4.1 cm towards the right foot as it lifted grew to
    # 7.8 cm in its swing, the catch came at touchdown and the G1 fell sideways
    hold_toward_lift: float | None = 0.03
    # m beyond step_width a stop may leave the feet apart; wider, the gait takes another
    # step.  Traced (Hanoi nominal 1021, 1033, 1008): a turn in place ended with the feet
    # 0.28 m apart (the step adjustment had widened its last step), and the walk that
    # started from there ran its DCM off the first stance foot and fell
    stop_width_margin: float = 0.02
    max_width_steps: int = 2  # extra steps a stop takes for the width, then it takes any
    # Re-aim a capture step at the measured DCM every tick (True), or aim it once when it
    # begins and hold that (False).  Re-aimed, the swing leg's own momentum moves the
    # measured DCM the way the foot swings, which moves the target further: traced (Hanoi
    # nominal 1008, a catch in a turn in place) the foot chased it 37 cm backwards and
    # the G1 fell; aimed once it caught the DCM.  The push cases of wbc_bench (3 + 3
    # seeds) came out the same either way
    capture_reaim: bool = False
    recovery_settle: float = 0.5  # s at least on both feet after a recovery step before
    recovery_settled_error: float = 0.02  # m of DCM error, the other foot joins


@dataclass
class GaitState:
    """What the controller needs from the gait this tick."""

    stance: tuple[str, ...]
    swing: str | None = None
    swing_pos: np.ndarray | None = None
    swing_vel: np.ndarray | None = None
    swing_acc: np.ndarray | None = None
    swing_yaw: float = 0.0
    heading: float = 0.0  # planned: the mean of the feet's planned yaws (swing foot in flight)
    heading_rate: float = 0.0
    heading_acc: float = 0.0
    dcm_ref: np.ndarray = field(default_factory=lambda: np.zeros(2))
    dcm_ref_dot: np.ndarray = field(default_factory=lambda: np.zeros(2))
    support_center: np.ndarray = field(default_factory=lambda: np.zeros(2))
    phase: str = "stand"
    touchdown: str | None = None  # foot that landed this tick
    liftoff: str | None = None


def wrap(angle: float) -> float:
    """The angle in [-pi, pi)."""
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


def _beyond(vector: np.ndarray | None, limit: float | None) -> bool:
    """A planar vector longer than ``limit`` (never, with either of them None)."""
    return limit is not None and vector is not None and float(np.hypot(*vector)) > limit


def min_jerk(t: float) -> tuple[float, float, float]:
    """Position, velocity, acceleration of the 0→1 minimum-jerk profile at t ∈ [0, 1]."""
    t = min(max(t, 0.0), 1.0)
    return (
        10 * t**3 - 15 * t**4 + 6 * t**5,
        30 * t**2 - 60 * t**3 + 30 * t**4,
        60 * t - 180 * t**2 + 120 * t**3,
    )


class Gait:
    """Phase machine: stand → shift → (single support ↔ double support)* → stand."""

    def __init__(self, config: GaitConfig | None = None):
        self.config = config or GaitConfig()
        self.feet: dict[str, FootPose] = {}
        self.phase = "stand"
        self.phase_time = 0.0
        self.stance_side = "left"  # the foot carrying the body in single support
        self.target: FootPose | None = None
        self.lift_pose: FootPose | None = None
        self.stopping = False
        self.width_steps = 0  # steps this stop has taken because the feet stood too wide
        self.recovering = False  # stepping because the DCM left the feet, not on command
        self.shift_duration = self.config.start_shift
        self.capture_step = False  # this step aims at where the DCM will be at touchdown
        self.capture_aimed = False  # the capture step's target is set
        self.swing_duration = self.config.single_support
        self._dcm_ref = np.zeros(2)  # the reference given out last tick

    def reset(self, feet: dict[str, FootPose]) -> None:
        self.feet = {side: FootPose(p.xy.copy(), p.yaw) for side, p in feet.items()}
        self.phase, self.phase_time = "stand", 0.0

    # --- footsteps ----------------------------------------------------------
    def _center(self, side: str, pose: FootPose) -> np.ndarray:
        return pose.xy - rot_z(pose.yaw) @ np.array(
            [0.0, SIDE_SIGN[side] * self.config.step_width / 2]
        )

    def next_footstep(self, stance: str, pose: FootPose, velocity: np.ndarray) -> FootPose:
        """Where the other foot lands after one step, for a base velocity (vx, vy, wz)."""
        cfg = self.config
        period = cfg.single_support + cfg.double_support
        turn = float(np.clip(velocity[2] * period, -cfg.max_turn, cfg.max_turn))
        travel = velocity[:2] * period
        norm = np.linalg.norm(travel)
        if norm > cfg.max_stride:
            travel *= cfg.max_stride / norm
        swing = OTHER[stance]
        yaw = pose.yaw + turn
        center = self._center(stance, pose) + rot_z(pose.yaw + turn / 2) @ travel
        offset = rot_z(yaw) @ np.array([0.0, SIDE_SIGN[swing] * cfg.step_width / 2])
        xy = center + offset
        # Keep the feet apart sideways (in the stance foot's frame).
        lateral = (rot_z(pose.yaw).T @ (xy - pose.xy))[1] * SIDE_SIGN[swing]
        if lateral < cfg.min_width:
            xy = xy + rot_z(pose.yaw) @ np.array(
                [0.0, SIDE_SIGN[swing] * (cfg.min_width - lateral)]
            )
        return FootPose(xy, yaw)

    # --- DCM ---------------------------------------------------------------
    def _dcm(self, segments: list[tuple[np.ndarray, float]], omega: float):
        """DCM reference and its rate now, for VRP segments [(point, remaining/duration)]."""
        end = segments[-1][0]
        for vrp, duration in reversed(segments[1:]):
            end = vrp + np.exp(-omega * duration) * (end - vrp)
        vrp, remaining = segments[0]
        ref = vrp + np.exp(-omega * remaining) * (end - vrp)
        return ref, omega * (ref - vrp)

    def _support_center(self) -> np.ndarray:
        return (self.feet["left"].xy + self.feet["right"].xy) / 2

    # --- the phase machine -----------------------------------------------
    def update(
        self,
        dt: float,
        velocity: np.ndarray,
        walk: bool,
        omega: float,
        dcm_error: np.ndarray | None = None,
        dcm_excess: np.ndarray | None = None,
        dcm_outside: np.ndarray | None = None,
    ) -> GaitState:
        """Advance the phase machine; ``dcm_error`` (measured − planned) moves the next step,
        and ``dcm_excess``, the part of it beyond what the ZMP can correct, more;
        ``dcm_outside`` (the measured DCM beyond the ZMP's region) makes a standing robot
        step."""
        cfg = self.config
        self.phase_time += dt
        touchdown = liftoff = None
        waiting = self.phase == "stand" and self.recovering
        if waiting and not self._must_recover(dcm_outside) and self._settled(dcm_error):
            waiting = self.recovering = False
            if not walk and not self._feet_together(width=True):
                # The other foot joins the one that caught the robot, from standing.
                self.phase, self.phase_time, self.stopping = "shift", 0.0, True
                self.shift_duration = cfg.start_shift
        if self.phase == "stand" and walk and not waiting:
            self.phase, self.phase_time, self.stopping = "shift", 0.0, False
            self.width_steps = 0
            self.recovering, self.shift_duration = False, cfg.start_shift
            # Step first with the foot on the side we move to: the sideways velocity, plus
            # what a turn moves the feet sideways (a slight left turn while stepping right
            # lifted the left foot first, and the fine steps of GoTo are often like that).
            sideways = velocity[1] + 0.5 * cfg.step_width * velocity[2]
            self.stance_side = "right" if sideways > 0 else "left"
        elif self.phase == "stand" and self._must_recover(dcm_outside):
            # A capture step to where the DCM goes (``_capture_point``); the other foot
            # joins once the robot has settled.
            self.phase, self.phase_time, self.stopping = "shift", 0.0, True
            self.recovering, self.shift_duration = True, cfg.recovery_shift
            self.capture_step, self.capture_aimed = True, False
            self.stance_side = self._capture_stance(self._dcm_ref + dcm_error)
        if self.phase in ("single", "double", "shift") and not walk:
            self.stopping = True
        if self.phase == "shift" and self.phase_time >= self.shift_duration:
            self.phase, self.phase_time = "single", 0.0
            liftoff = self._lift(velocity)
        elif self.phase == "single" and self.phase_time >= self.swing_duration:
            self.phase, self.phase_time = "double", 0.0
            swing = OTHER[self.stance_side]
            self.feet[swing] = self.target
            touchdown = swing
        elif self.phase == "double" and self.phase_time >= cfg.double_support:
            self.stance_side = OTHER[self.stance_side]
            if self.capture_step:
                # Stand on both feet where they are until the DCM has come back between
                # them; stepping on at once left a DCM between the feet that the next
                # single support could not hold.
                self.capture_step = False
                self.phase, self.phase_time = "stand", 0.0
            elif self.stopping and self._stopped():
                self.phase, self.phase_time, self.width_steps = "stand", 0.0, 0
            elif self._must_hold(dcm_error) and not self._must_recover(dcm_outside):
                # Off the plan with the DCM still over both feet: stay on both until it
                # has settled.  Lifting the next foot lifted the one the DCM was heading
                # for (traced, Hanoi seed 1015: 7.9 cm off towards the right foot as the
                # left landed; the right lifted, a capture step began, the G1 fell).
                self.phase, self.phase_time, self.recovering = "stand", 0.0, True
            else:
                self.phase, self.phase_time = "single", 0.0
                liftoff = self._lift(np.zeros(3) if self.stopping else velocity)
        if self.phase == "single" and not self.capture_step and self._must_catch(dcm_error):
            # Walking, the DCM has run off the plan: this step catches it, and the robot
            # stands until it has settled before it walks on.
            self.capture_step = self.recovering = self.stopping = True
            self.capture_aimed = False
        if self.phase == "single":
            # Re-aim the swing foot at the latest command while it is in the air, and step
            # where the measured DCM will be at touchdown (capture-point step adjustment).
            step_velocity = np.zeros(3) if self.stopping else velocity
            target = self.next_footstep(
                self.stance_side, self.feet[self.stance_side], step_velocity
            )
            remaining = max(self.swing_duration - self.phase_time, 0.0)
            if self.capture_step and dcm_error is not None:
                if cfg.capture_reaim or not self.capture_aimed:
                    target.xy = self._capture_point(self._dcm_ref + dcm_error, omega, remaining)
                    self.capture_aimed = True
                else:
                    target = self.target
            elif dcm_error is not None:
                error = cfg.step_adjust * dcm_error
                if dcm_excess is not None:
                    error = error + cfg.excess_adjust * dcm_excess
                shift = error * np.exp(omega * remaining)
                norm = np.linalg.norm(shift)
                if norm > cfg.max_adjust:
                    shift *= cfg.max_adjust / norm
                target.xy = target.xy + shift
            self.target = target
        state = self._state(velocity, omega)
        state.touchdown, state.liftoff = touchdown, liftoff
        self._dcm_ref = state.dcm_ref
        return state

    def _capture_point(self, dcm: np.ndarray, omega: float, remaining: float) -> np.ndarray:
        """Where a recovery step lands: beside where the DCM will be at touchdown (the ZMP
        held on the stance foot), so that the DCM ends between the feet."""
        cfg = self.config
        stance = self.feet[self.stance_side]
        swing = OTHER[self.stance_side]
        predicted = stance.xy + (dcm - stance.xy) * np.exp(omega * remaining)
        local = rot_z(stance.yaw).T @ (predicted - stance.xy)
        local[0] += np.sign(local[0]) * cfg.recovery_margin
        local[1] += SIDE_SIGN[swing] * cfg.step_width / 2
        # Never across or onto the stance foot, and within the leg's reach.
        local[1] = SIDE_SIGN[swing] * max(SIDE_SIGN[swing] * local[1], cfg.min_width)
        norm = float(np.linalg.norm(local))
        if norm > cfg.max_recovery_step:
            local *= cfg.max_recovery_step / norm
        return stance.xy + rot_z(stance.yaw) @ local

    def _must_recover(self, dcm_outside: np.ndarray | None) -> bool:
        return _beyond(dcm_outside, self.config.recovery_outside)

    def _must_hold(self, dcm_error: np.ndarray | None) -> bool:
        """Off the plan at the end of a double support (``stance_side`` already the foot
        that will carry): so far, or so far towards the foot that would lift, that it
        stays down."""
        cfg = self.config
        if _beyond(dcm_error, cfg.hold_error):
            return True
        if cfg.hold_toward_lift is None or dcm_error is None:
            return False
        stance, lift = self.feet[self.stance_side], self.feet[OTHER[self.stance_side]]
        towards = lift.xy - stance.xy
        distance = float(np.linalg.norm(towards))
        return distance > 0 and float(dcm_error @ towards) / distance > cfg.hold_toward_lift

    def _must_catch(self, dcm_error: np.ndarray | None) -> bool:
        return _beyond(dcm_error, self.config.catch_error)

    def _capture_stance(self, dcm: np.ndarray) -> str:
        """The foot that carries the robot through a capture step: the one nearer the DCM
        among those whose partner can reach it without crossing over (a push to the left
        is caught by the left foot stepping, not the right crossing in front)."""

        def cost(stance: str) -> float:
            pose = self.feet[stance]
            lateral = (rot_z(pose.yaw).T @ (dcm - pose.xy))[1] * SIDE_SIGN[OTHER[stance]]
            return float(np.linalg.norm(dcm - pose.xy)) + (10.0 if lateral < 0 else 0.0)

        return min(("left", "right"), key=cost)

    def _settled(self, dcm_error: np.ndarray | None) -> bool:
        cfg = self.config
        return (
            self.phase_time >= cfg.recovery_settle
            and dcm_error is not None
            and np.hypot(*dcm_error) < cfg.recovery_settled_error
        )

    def _feet_together(self, width: bool = False, margin: float = 0.05) -> bool:
        """Side by side and parallel; with ``width``, also about a step width apart (at most
        ``margin`` wider)."""
        cfg = self.config
        left, right = self.feet["left"], self.feet["right"]
        ahead, apart = self._right_from_left()
        wide_ok = cfg.min_width - 0.01 <= apart <= cfg.step_width + margin
        return abs(ahead) < 0.03 and abs(left.yaw - right.yaw) < 0.05 and (wide_ok or not width)

    def _right_from_left(self) -> tuple[float, float]:
        """The right foot's planned position in the left foot's frame: how far ahead, and
        how far to the right (the stance width)."""
        left, right = self.feet["left"], self.feet["right"]
        rel = rot_z(left.yaw).T @ (right.xy - left.xy)
        return float(rel[0]), float(-rel[1])

    def stance_width(self) -> float:
        """Planned distance between the feet sideways (m)."""
        return self._right_from_left()[1]

    def _stopped(self) -> bool:
        """A stopping gait may stand: feet parallel and side by side, at about the step
        width (or it has already stepped for the width as often as it may; each call that
        finds the feet too wide counts one such step)."""
        cfg = self.config
        if not self._feet_together():
            return False
        if self._feet_together(width=True, margin=cfg.stop_width_margin):
            return True
        self.width_steps += 1
        return self.width_steps > cfg.max_width_steps

    def _lift(self, velocity: np.ndarray) -> str:
        stance = self.stance_side
        cfg = self.config
        self.swing_duration = cfg.recovery_swing if self.capture_step else cfg.single_support
        self.lift_pose = self.feet[OTHER[stance]]
        self.target = self.next_footstep(stance, self.feet[stance], velocity)
        return OTHER[stance]

    def _state(self, velocity: np.ndarray, omega: float) -> GaitState:
        cfg = self.config
        period = cfg.single_support + cfg.double_support
        left, right = self.feet["left"].yaw, self.feet["right"].yaw
        heading = left + 0.5 * wrap(right - left)
        if self.phase == "stand":
            center = self._support_center()
            return GaitState(
                ("left", "right"), dcm_ref=center, support_center=center, heading=heading
            )
        # VRP segments: the current one, then the predicted footsteps.
        stance = self.stance_side
        plan_velocity = np.zeros(3) if self.stopping else velocity
        if self.phase == "shift":
            segments = [(self.feet[stance].xy, period)]
            side, pose = stance, self.next_footstep(stance, self.feet[stance], plan_velocity)
        elif self.phase == "single":
            remaining = self.swing_duration - self.phase_time + cfg.double_support
            segments = [(self.feet[stance].xy, remaining)]
            side, pose = stance, self.target
        else:  # double: the swing foot has landed and is the next stance foot
            remaining = cfg.double_support - self.phase_time
            segments = [(self.feet[stance].xy, remaining)]
            side, pose = stance, self.feet[OTHER[stance]]
        for _ in range(3):
            side = OTHER[side]
            segments.append((pose.xy, period))
            pose = self.next_footstep(side, pose, plan_velocity)
        if self.stopping:
            # End between the feet once they are together.
            segments.append(((segments[-1][0] + segments[-2][0]) / 2, period))
        if self.phase == "shift":
            # Move the DCM from between the feet to where the first step needs it, with a
            # fixed virtual repellent point r: xi(t) = r + e^(w t) (xi_0 - r).
            start_ref, _ = self._dcm(segments, omega)  # the DCM the first step starts from
            start = self._support_center()
            grow = np.exp(omega * self.shift_duration)
            vrp = (start_ref - grow * start) / (1 - grow)
            ref = vrp + np.exp(omega * min(self.phase_time, self.shift_duration)) * (start - vrp)
            ref_dot = omega * (ref - vrp)
        else:
            ref, ref_dot = self._dcm(segments, omega)
        state = GaitState(
            ("left", "right") if self.phase in ("shift", "double") else (stance,),
            dcm_ref=ref,
            dcm_ref_dot=ref_dot,
            support_center=self.feet[stance].xy,
            phase=self.phase,
            heading=heading,
        )
        if self.phase == "single":
            swing = OTHER[stance]
            duration = self.swing_duration
            tau = self.phase_time / duration
            s, sd, sdd = min_jerk(tau)
            start, goal = self.lift_pose, self.target
            xy = start.xy + s * (goal.xy - start.xy)
            vxy = sd * (goal.xy - start.xy) / duration
            axy = sdd * (goal.xy - start.xy) / duration**2
            h = cfg.swing_height
            z = h * np.sin(np.pi * tau) ** 2
            vz = h * np.pi * np.sin(2 * np.pi * tau) / duration
            az = h * 2 * np.pi**2 * np.cos(2 * np.pi * tau) / duration**2
            state.swing = swing
            state.swing_pos = np.array([xy[0], xy[1], z])
            state.swing_vel = np.array([vxy[0], vxy[1], vz])
            state.swing_acc = np.array([axy[0], axy[1], az])
            turn = wrap(goal.yaw - start.yaw)
            state.swing_yaw = start.yaw + s * turn
            stance_yaw = self.feet[stance].yaw
            state.heading = stance_yaw + 0.5 * wrap(state.swing_yaw - stance_yaw)
            state.heading_rate = 0.5 * sd * turn / duration
            state.heading_acc = 0.5 * sdd * turn / duration**2
        return state
