"""Whole-body controller benchmark: the five scenarios of issue 4, seeded, nominal and with DR.

Every trial is one fresh episode (``MujocoBackend`` on the seed's instance
with its towers moved 40 m away, one controller from ``make_controller``),
driven by a directive program.  Ground truth is read for metrics only; falls
are the backend monitor's ``fall`` events.  Seeds are 0..N-1; seed s gives
the same scene with and without DR, and the same DR draw as the Hanoi task.

1. ``push``.  Case ``stand``: stand still 60 s.  Cases
   ``stand-{sagittal,lateral}-{10,15,20,30}``: a fresh reset per push (pushes
   never accumulate), stand 3 s so the controller has settled after reset,
   one pelvis push of that many N·s over 0.1 s, then 5 s to recover.  Cases
   ``walk-{sagittal,lateral}-10``: stand 1 s, walk at 0.4 m/s, after 4 s of
   walking a 10 N·s push, 5 s more walking, 2 s standing.  Sagittal is along
   the base heading at the moment of the push, lateral to its left; the sense
   alternates with the seed (even: forward / left, odd: backward / right), so
   both senses get half the trials.  A push is survived if no fall happens up
   to the end of the episode; a fall before the push is reported apart.
2. ``velocity``.  Per command of :data:`VELOCITY_COMMANDS`: stand 1 s, then a
   step to the command (no ramp), 3 s settling, 10 s measured, 2 s stand.  The
   base pose (pelvis xy and yaw, ground truth) is sampled every control tick;
   over every 1 s window (sliding by one tick) the displacement is expressed
   in the window's mid heading and divided by its duration, and the heading
   change by the duration gives the yaw rate.  The reference is what a robot
   tracking the command exactly would give in the same windows (the chord of
   an arc: planar command x sinc(w T / 2)), so a perfect tracker scores 0.
   Reported per command: RMS over windows (pooled over trials that did not
   fall) of the planar error norm |v - v_ref| and of the yaw-rate error, the
   worst trial's RMS, the mean windowed velocity, and for straight commands
   (yaw rate 0) the heading drift |yaw_end - yaw_start| over the 10 s.
3. ``carry``.  A 0.35 m, 3 kg box on a pedestal in front of the robot: crouch,
   squeeze it between the hands, stand up (lift), then a 10 m course: back
   0.5 m, turn 90° left in place, 3 m forward, a 90° left arc of 1 m radius
   while walking, 2.5 m forward, turn 90° right in place, the remaining
   2.43 m forward, stand 2 s.  From the end of the lift on, the box is
   dropped when its centre is below 0.3 m or it has not touched the robot for
   0.3 s (checked every 0.05 s); a trial fails on a fall or a drop.
4. ``squat``.  Stand, then 5 x (squat to a 0.55 m pelvis with the torso pitched
   0.3 rad and the hands forward, hold 1 s, rise to the standing height, hold
   1 s).  Falls, and the lowest pelvis height reached per squat.
4b. ``floor-reach``.  Stand, then 5 x (hinge at the hips, over 4 s, to a 0.53 m pelvis
   with the torso pitched 1.6 rad and the hands 0.55 m ahead of and 0.36 m below the
   pelvis: the side faces of a 0.26 m box on the floor; hold 2 s; rise over 4 s; hold
   1 s).  Falls, and how low the higher hand got per reach (estimated from the
   encoders over the true pelvis height).
4c. ``maneuver``.  What GoTo asks of the gait, 20 s of it: stand 1 s, turn in place
   at 0.6 rad/s for 1.5 s, walk 0.18 m/s for 3 s, stand 1 s, back 0.12 m/s for 2 s,
   sideways 0.1 m/s for 1 s, turn -0.6 rad/s for 1.2 s, walk 3 s, a diagonal fine
   step (0.1, -0.08) m/s for 1.5 s, stand 0.6 s, turn 0.6 rad/s for 1 s, walk 2 s,
   stand 2 s; every command a step (the controller ramps it).  Falls.
5. ``rtf``.  Stand 1 s, then walk at 0.4 m/s for 10 s; the wall time of the
   walking control loop (directive, controller, backend step) gives the
   real-time factor.  Bare ``mj_step`` of the same compiled model from the
   same settled standing state, in 1 s segments with frozen controls (as in
   ``sim_bench``), gives the reference throughput.  These trials run after
   all others, one at a time, in this process pinned to one core.

Trials are appended as JSON lines to ``<out-dir>/trials.jsonl`` as they
finish; a restart skips every trial already there with the same settings
(controller, robot, quick).  The summary covers the trials asked for.

    python -m benchmarks.wbc_bench                          # everything, 50 seeds
    python -m benchmarks.wbc_bench --quick                  # CI-sized: 2 seeds, short
    python -m benchmarks.wbc_bench --scenarios push velocity --trials 10 --dr off
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import statistics
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np
from rich.console import Console
from rich.table import Table

from benchmarks import trials
from benchmarks.trials import rate
from hanoi_tamp.errors import HanoiTampError
from hanoi_tamp.world.contact_solver import DEFAULT_CONTACT_SOLVER
from wbc.program import (
    SQUAT_HEIGHT,
    DirectiveProgram,
    Segment,
    box_squeeze_hands,
    carry_pedestal,
    carry_stand,
    carry_turn,
    carry_walk,
    grasp_segments,
    squat_segments,
)

if TYPE_CHECKING:
    import mujoco  # imported where used: hanoi_tamp must set MUJOCO_GL before mujoco loads

SCENARIOS = ("push", "velocity", "carry", "squat", "floor-reach", "maneuver", "rtf")

PUSH_MAGNITUDES = (10.0, 15.0, 20.0, 30.0)  # N·s, standing
WALK_PUSH = 10.0  # N·s, while walking
WALK_PUSH_SPEED = 0.4  # m/s
PUSH_DURATION = 0.1  # s; 10 N·s = 100 N for 0.1 s
DIRECTIONS = ("sagittal", "lateral")

#: Velocity-tracking commands (vx m/s, vy m/s, yaw rate rad/s), base frame.
VELOCITY_COMMANDS: dict[str, tuple[float, float, float]] = {
    "in-place": (0.0, 0.0, 0.0),
    "forward-0.3": (0.3, 0.0, 0.0),
    "forward-0.6": (0.6, 0.0, 0.0),
    "backward-0.3": (-0.3, 0.0, 0.0),
    "left-0.3": (0.0, 0.3, 0.0),
    "right-0.3": (0.0, -0.3, 0.0),
    "turn-left-0.5": (0.0, 0.0, 0.5),
    "turn-left-1.0": (0.0, 0.0, 1.0),
    "turn-right-1.0": (0.0, 0.0, -1.0),
    "diagonal": (0.3, 0.2, 0.0),
    "back-diagonal": (-0.2, -0.2, 0.0),
    "forward-turn-left": (0.4, 0.0, 0.5),
    "forward-turn-right": (0.3, 0.0, -1.0),
    "sideways-turn": (0.0, 0.2, 0.5),
    "all-three": (0.4, -0.2, -0.5),
}
WINDOW = 1.0  # s, velocity measurement window

DROP_HEIGHT = 0.3  # m; a box centre below this is on (or near) the floor
LOST_CONTACT = 0.3  # s without touching the robot: the box is no longer held
BOX_CHECK_DT = 0.05  # s between box checks
SQUAT_REACHED = 0.03  # m above the squat height that still counts as reaching it


@dataclass(frozen=True)
class Timing:
    """Durations of the scenarios (s), full and ``--quick``."""

    stand: float = 60.0
    push_settle: float = 3.0
    push_recover: float = 5.0
    walk_settle: float = 4.0
    track_settle: float = 3.0
    track_measure: float = 10.0
    carry_length: float = 10.0  # m
    squat_reps: int = 5
    rtf_walk: float = 10.0
    bare_segment: float = 1.0
    bare_repeats: int = 5


FULL = Timing()
QUICK = Timing(
    stand=2.0,
    push_settle=1.0,
    push_recover=1.5,
    walk_settle=1.0,
    track_settle=1.0,
    track_measure=2.0,
    carry_length=1.0,
    squat_reps=1,
    rtf_walk=2.0,
    bare_repeats=2,
)


@dataclass(frozen=True)
class Settings:
    """Everything besides the trial itself that changes a trial's result."""

    controller: str = "model-based"
    robot: str = "g1"
    quick: bool = False

    @property
    def timing(self) -> Timing:
        return QUICK if self.quick else FULL


@dataclass(frozen=True)
class Trial(trials.Seeded):
    scenario: str
    case: str
    dr: bool
    seed: int

    @property
    def key(self) -> str:
        return f"{self.scenario}/{self.case}/{self.setting}/{self.seed}"


def cases(scenario: str) -> list[str]:
    if scenario == "push":
        standing = [f"stand-{d}-{m:g}" for d in DIRECTIONS for m in PUSH_MAGNITUDES]
        return ["stand", *standing, *(f"walk-{d}-{WALK_PUSH:g}" for d in DIRECTIONS)]
    if scenario == "velocity":
        return list(VELOCITY_COMMANDS)
    cases = {
        "carry": ["course"],
        "squat": ["squat-rise"],
        "floor-reach": ["hinge-rise"],
        "maneuver": ["goto-like"],
    }
    return cases.get(scenario, ["walk-0.4"])


def make_trials(
    scenarios: Sequence[str],
    trials: int,
    dr_settings: Sequence[bool],
    only: Sequence[str] | None = None,
) -> list[Trial]:
    """Every (scenario, case, setting, seed); with ``only``, just those cases."""
    return [
        Trial(scenario, case, dr, seed)
        for scenario in scenarios
        for case in cases(scenario)
        if not only or case in only
        for dr in dr_settings
        for seed in range(trials)
    ]


# --- metrics (pure functions of ground-truth trajectories) --------------------------
def windowed_velocity(
    times: np.ndarray, xy: np.ndarray, yaw: np.ndarray, window: float = WINDOW
) -> tuple[np.ndarray, np.ndarray]:
    """Velocity over sliding windows: (N, 2) planar in the mid-window heading frame, (N,) yaw rate.

    ``times`` are uniformly sampled (s), ``xy`` the base position (m, world),
    ``yaw`` its heading (rad, any branch).
    """
    times, xy = np.asarray(times, float), np.asarray(xy, float)
    yaw = np.unwrap(np.asarray(yaw, float))
    step = float(np.median(np.diff(times)))
    k = int(round(window / step))
    if k < 1 or len(times) <= k:
        raise ValueError(f"a {window} s window needs more than {len(times)} samples")
    span = times[k:] - times[:-k]
    d = xy[k:] - xy[:-k]
    heading = (yaw[k:] + yaw[:-k]) / 2
    c, s = np.cos(heading), np.sin(heading)
    planar = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
    return planar / span[:, None], (yaw[k:] - yaw[:-k]) / span


def ideal_windowed_velocity(
    command: Sequence[float], window: float = WINDOW
) -> tuple[np.ndarray, float]:
    """What :func:`windowed_velocity` gives for a base that follows ``command`` exactly.

    Over a window T with yaw rate w the base moves along an arc whose chord,
    seen from the mid heading, is the planar command times sinc(w T / 2).
    """
    vx, vy, wz = command
    shrink = float(np.sinc(wz * window / (2 * np.pi)))  # numpy's sinc is sin(pi x)/(pi x)
    return np.array([vx, vy]) * shrink, float(wz)


def tracking_errors(
    times: np.ndarray,
    xy: np.ndarray,
    yaw: np.ndarray,
    command: Sequence[float],
    window: float = WINDOW,
) -> dict:
    """RMS planar and yaw-rate error of the windowed velocity against the command."""
    planar, yaw_rate = windowed_velocity(times, xy, yaw, window)
    planar_ref, yaw_ref = ideal_windowed_velocity(command, window)
    planar_error = np.linalg.norm(planar - planar_ref, axis=1)
    yaw_error = yaw_rate - yaw_ref
    unwrapped = np.unwrap(np.asarray(yaw, float))
    return {
        "windows": int(len(yaw_rate)),
        "sum_sq_planar": float(np.sum(planar_error**2)),
        "sum_sq_yaw": float(np.sum(yaw_error**2)),
        "rms_planar": float(np.sqrt(np.mean(planar_error**2))),
        "rms_yaw": float(np.sqrt(np.mean(yaw_error**2))),
        "mean_velocity": [*planar.mean(axis=0).tolist(), float(yaw_rate.mean())],
        "heading_change": float(unwrapped[-1] - unwrapped[0]),
    }


# --- episodes ----------------------------------------------------------------
_ROBOTS: dict = {}


def robot_spec(name: str):
    """The robot spec, loaded once per process (loading compiles the MJCF)."""
    if name not in _ROBOTS:
        from hanoi_tamp.robots import load_robot

        _ROBOTS[name] = load_robot(name)
    return _ROBOTS[name]


class Episode:
    """One trial's simulation: backend, controller, program and the control loop."""

    def __init__(
        self,
        trial: Trial,
        settings: Settings,
        program: DirectiveProgram,
        spec_hook: Callable[[mujoco.MjSpec], None] | None = None,
    ):
        from hanoi_tamp.backends.mujoco_backend import MujocoBackend
        from hanoi_tamp.world.props import far_towers_instance
        from wbc.factory import make_controller

        self.robot = robot_spec(settings.robot)
        instance = far_towers_instance(trial.seed, trial.dr, self.robot)
        self.backend = MujocoBackend(instance, self.robot, spec_hook=spec_hook)
        self.controller = make_controller(self.robot, self.backend.control_dt, settings.controller)
        self.program = program.validate(self.controller.limits)
        self.proprio = self.backend.reset()
        self.controller.reset(self.proprio)
        self.base = self.backend.index.base_body
        self.fall_time: float | None = None
        self.ticks = 0
        self.control_seconds = 0.0  # wall time in controller.step (with the directive)
        self.physics_seconds = 0.0  # wall time in backend.step

    @property
    def time(self) -> float:
        return self.backend.time

    def tick(self) -> None:
        began = time.perf_counter()
        targets = self.controller.step(self.proprio, self.program.directive_at(self.backend.time))
        stepped = time.perf_counter()
        self.proprio = self.backend.step(targets)
        self.control_seconds += stepped - began
        self.physics_seconds += time.perf_counter() - stepped
        self.ticks += 1
        if self.fall_time is None and any(e.kind == "fall" for e in self.backend.events):
            self.fall_time = self.backend.time

    def run_until(self, t_end: float, each_tick: Callable[[], object] | None = None) -> bool:
        """Step until ``t_end`` (s); stop early on a fall.  True if the robot is still up."""
        while self.fall_time is None and self.backend.time < t_end - 1e-9:
            self.tick()
            if each_tick is not None and each_tick() is False:
                break
        return self.fall_time is None

    def base_pose(self) -> tuple[float, float, float]:
        """Ground-truth pelvis (x, y, yaw), for metrics and for aiming pushes."""
        data = self.backend.data
        rot = data.xmat[self.base].reshape(3, 3)
        x, y = data.xpos[self.base][:2]
        return float(x), float(y), float(math.atan2(rot[1, 0], rot[0, 0]))

    def base_height(self) -> float:
        return float(self.backend.data.xpos[self.base][2])

    def result(self) -> dict:
        return {
            "fell": self.fall_time is not None,
            "fall_time": self.fall_time,
            "simulated": self.backend.time,
            "events": [
                {"kind": e.kind, "time": e.time, "detail": e.detail} for e in self.backend.events
            ],
        }


def nominal_height(settings: Settings) -> float:
    return robot_spec(settings.robot).nominal_base_height


# --- scenario 1: pushes ---------------------------------------------------------
def push_trial(trial: Trial, settings: Settings) -> dict:
    t = settings.timing
    if trial.case == "stand":
        episode = Episode(trial, settings, DirectiveProgram([Segment(t.stand, label="stand")]))
        episode.run_until(t.stand)
        return episode.result()
    kind, direction, magnitude = trial.case.split("-")
    if kind == "stand":
        program = DirectiveProgram([Segment(t.push_settle + t.push_recover)])
        push_at = t.push_settle
    else:
        walk = (WALK_PUSH_SPEED, 0.0, 0.0)
        program = DirectiveProgram(
            [
                Segment(1.0),
                Segment(t.walk_settle + t.push_recover, velocity=walk, stand=False),
                Segment(2.0),
            ]
        )
        push_at = 1.0 + t.walk_settle
    episode = Episode(trial, settings, program)
    record: dict = {"push_time": push_at}
    if episode.run_until(push_at):
        sense = 1.0 if trial.seed % 2 == 0 else -1.0
        local = np.array([1.0, 0.0] if direction == "sagittal" else [0.0, 1.0])
        _, _, yaw = episode.base_pose()
        c, s = math.cos(yaw), math.sin(yaw)
        along = sense * float(magnitude) * np.array([[c, -s], [s, c]]) @ local
        impulse = np.array([along[0], along[1], 0.0])
        episode.backend.push(impulse, duration=PUSH_DURATION)
        record["impulse"] = impulse.tolist()
        episode.run_until(program.duration)
        record["fell_before_push"] = False
    else:
        record["fell_before_push"] = True
    record.update(episode.result())
    record["survived"] = not record["fell"]
    return record


# --- scenario 2: velocity tracking ------------------------------------------------
def velocity_trial(trial: Trial, settings: Settings) -> dict:
    t = settings.timing
    command = VELOCITY_COMMANDS[trial.case]
    start = 1.0
    program = DirectiveProgram(
        [
            Segment(start),
            Segment(t.track_settle + t.track_measure, velocity=command, stand=False, blend=0.0),
            Segment(2.0),
        ]
    )
    episode = Episode(trial, settings, program)
    samples: list[tuple[float, float, float, float]] = []

    def sample() -> None:
        samples.append((episode.time, *episode.base_pose()))

    record: dict = {"command": list(command)}
    measure_from = start + t.track_settle
    if episode.run_until(measure_from):
        sample()
        if episode.run_until(measure_from + t.track_measure, sample):
            times, x, y, yaw = np.array(samples).T
            record.update(tracking_errors(times, np.column_stack([x, y]), yaw, command))
        episode.run_until(program.duration)
    record.update(episode.result())
    return record


# --- scenario 3: carrying a box -------------------------------------------------------
def carry_course(height: float, length: float) -> DirectiveProgram:
    """Grasp and lift the pedestal box, then walk a course of ``length`` m with turns."""
    forward, back, turn = 0.3, 0.2, 0.5  # m/s, m/s, rad/s
    legs = [
        carry_walk(-0.5, -back, height, label="back 0.5 m"),
        carry_turn(math.pi / 2, turn, height, label="turn left 90°"),
    ]
    remaining = length - 0.5
    arc = math.pi / 2 * 1.0  # a 90° arc of 1 m radius
    if remaining > 3.0 + arc + 2.5:
        legs += [
            carry_walk(3.0, forward, height, label="forward 3 m"),
            carry_walk(arc, forward, height, yaw_rate=forward / 1.0, label="arc left 90°"),
            carry_walk(2.5, forward, height, label="forward 2.5 m"),
            carry_turn(-math.pi / 2, turn, height, label="turn right 90°"),
        ]
        remaining -= 3.0 + arc + 2.5
    legs.append(carry_walk(remaining, forward, height, label=f"forward {remaining:.2f} m"))
    return DirectiveProgram(
        [*grasp_segments(height), *legs, carry_stand(2.0, height)],
        name="carry-course",
        pedestal=carry_pedestal(),
    )


class BoxWatch:
    """Ground-truth check of the carried box: dropped when low or not touching the robot."""

    def __init__(self, episode: Episode):
        import mujoco

        from hanoi_tamp.world.props import CARRY_BOX

        model, index = episode.backend.model, episode.backend.index
        self.model, self.data = model, episode.backend.data
        self.body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, CARRY_BOX)
        self.geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, CARRY_BOX)
        self.is_robot = np.zeros(model.ngeom, dtype=bool)
        self.is_robot[index.robot_geoms] = True
        self.start_height = self.height()
        self.untouched_since: float | None = None
        self.drop: tuple[float, str] | None = None

    def height(self) -> float:
        return float(self.data.xpos[self.body][2])

    def touching_robot(self) -> bool:
        pairs = self.data.contact.geom[: self.data.ncon]
        mine = (pairs == self.geom).any(axis=1)
        other = np.where(pairs[:, 0] == self.geom, pairs[:, 1], pairs[:, 0])[mine]
        return bool(self.is_robot[other].any())

    def weaker_press(self, base: int) -> float:
        """N: the smaller of the robot's total normal forces on the box from its left and
        from its right (base frame); what a squeeze's friction rests on."""
        import mujoco

        rot = self.data.xmat[base].reshape(3, 3)
        sides = [0.0, 0.0]
        force = np.zeros(6)
        for i in range(self.data.ncon):
            contact = self.data.contact[i]
            if self.geom not in (contact.geom1, contact.geom2):
                continue
            other = contact.geom2 if contact.geom1 == self.geom else contact.geom1
            if not self.is_robot[other]:
                continue
            mujoco.mj_contactForce(self.model, self.data, i, force)
            lateral = (rot.T @ (self.data.geom_xpos[other] - self.data.xpos[base]))[1]
            sides[int(lateral > 0)] += force[0]
        return min(sides)

    def check(self, now: float) -> None:
        if self.drop is not None:
            return
        if self.height() < DROP_HEIGHT:
            self.drop = (now, f"box centre at {self.height():.2f} m")
        elif self.touching_robot():
            self.untouched_since = None
        else:
            self.untouched_since = now if self.untouched_since is None else self.untouched_since
            if now - self.untouched_since > LOST_CONTACT:
                self.drop = (now, "box not touching the robot")


def carry_trial(trial: Trial, settings: Settings) -> dict:
    from hanoi_tamp.world.props import pedestal_with_box_hook

    program = carry_course(nominal_height(settings), settings.timing.carry_length)
    p = program.pedestal
    hook = pedestal_with_box_hook(
        p.forward, 0.0, p.top_height, p.box_size, p.box_mass, p.friction
    )  # the robot starts at the origin facing +x
    episode = Episode(trial, settings, program, hook)
    watch = BoxWatch(episode)
    lift_end = program.starts[len(grasp_segments(nominal_height(settings)))]
    every = max(1, int(round(BOX_CHECK_DT / episode.backend.control_dt)))
    path = {"last": episode.base_pose()[:2], "length": 0.0}
    record: dict = {}
    if episode.run_until(lift_end):
        record["lift"] = watch.height() - watch.start_height
        carried_at = watch.height() - episode.base_height()
        press = {"weakest": math.inf}

        def check() -> bool:
            if episode.ticks % every:
                return True
            watch.check(episode.time)
            if watch.drop is None:
                press["weakest"] = min(press["weakest"], watch.weaker_press(episode.base))
            xy = episode.base_pose()[:2]
            path["length"] += math.dist(xy, path["last"])
            path["last"] = xy
            return watch.drop is None

        episode.run_until(program.duration, check)
        if watch.drop is None and episode.fall_time is None:
            # how far the box slid down in the hands over the course
            record["slip"] = carried_at - (watch.height() - episode.base_height())
            record["weakest_press"] = press["weakest"]
    record.update(episode.result())
    record["dropped"] = watch.drop is not None
    record["drop"] = None if watch.drop is None else {"time": watch.drop[0], "why": watch.drop[1]}
    record["distance"] = path["length"]
    record["failed"] = record["fell"] or record["dropped"]
    return record


# --- scenario 4: squats -----------------------------------------------------------------
SQUAT_HANDS = box_squeeze_hands(0.26, forward=0.30, height=0.05, squeeze=0.0)


def squat_program(height: float, reps: int) -> DirectiveProgram:
    standing = Segment(1.5, base_height=height, base_pitch=0.0, label="stand")
    return DirectiveProgram(
        [standing, *squat_segments(height, reps, SQUAT_HANDS), standing], name="squats"
    )


def squat_trial(trial: Trial, settings: Settings) -> dict:
    program = squat_program(nominal_height(settings), settings.timing.squat_reps)
    episode = Episode(trial, settings, program)
    segment_heights: dict[int, list[float]] = {}

    def sample() -> None:
        index = program.segment_index(episode.time - 1e-9)
        segment_heights.setdefault(index, []).append(episode.base_height())

    episode.run_until(program.duration, sample)
    squats = [i for i, s in enumerate(program.segments) if s.label == "squat"]
    rises = [i for i, s in enumerate(program.segments) if s.label == "rise"]
    record = {
        "bottom_heights": [min(segment_heights[i]) for i in squats if i in segment_heights],
        "top_heights": [max(segment_heights[i]) for i in rises if i in segment_heights],
        "reps_done": sum(program.starts[i + 1] <= episode.time + 1e-9 for i in rises),
    }
    record.update(episode.result())
    return record


# --- scenario 4b: reaching the floor -----------------------------------------------------
# The deepest hip hinge of skills/body.py: hands at the side faces of a 0.26 m box on the floor.
HINGE_HEIGHT, HINGE_PITCH = 0.53, 1.6
HINGE_HANDS = {"left": (0.55, 0.17, -0.36), "right": (0.55, -0.17, -0.36)}
HINGE_UP_HANDS = {"left": (0.25, 0.17, 0.10), "right": (0.25, -0.17, 0.10)}
FLOOR_BOX_TOP = 0.26  # m; hands below this are on the side faces of the smallest Hanoi box


def floor_reach_program(height: float, reps: int) -> DirectiveProgram:
    standing = Segment(1.5, base_height=height, base_pitch=0.0, label="stand")
    down = Segment(
        6.0,
        base_height=HINGE_HEIGHT,
        base_pitch=HINGE_PITCH,
        hands=HINGE_HANDS,
        blend=4.0,
        label="reach",
    )
    up = Segment(
        5.0, base_height=height, base_pitch=0.0, hands=HINGE_UP_HANDS, blend=4.0, label="rise"
    )
    return DirectiveProgram([standing, *[down, up] * reps, standing], name="floor-reach")


def floor_reach_trial(trial: Trial, settings: Settings) -> dict:
    """5 x (hinge down until the hands are at a floor box's side faces, hold, rise)."""
    program = floor_reach_program(nominal_height(settings), settings.timing.squat_reps)
    episode = Episode(trial, settings, program)
    hand_heights: dict[int, list[float]] = {}

    def sample() -> None:
        index = program.segment_index(episode.time - 1e-9)
        hands = episode.controller.diagnostics.hands
        if hands:
            low = max(float(h[2]) for h in hands.values())  # the higher of the two hands
            hand_heights.setdefault(index, []).append(episode.base_height() + low)

    episode.run_until(program.duration, sample)
    reaches = [i for i, s in enumerate(program.segments) if s.label == "reach"]
    rises = [i for i, s in enumerate(program.segments) if s.label == "rise"]
    record = {
        "hand_bottoms": [min(hand_heights[i]) for i in reaches if i in hand_heights],
        "reps_done": sum(program.starts[i + 1] <= episode.time + 1e-9 for i in rises),
    }
    record.update(episode.result())
    return record


# --- scenario 4c: GoTo-like maneuvers ------------------------------------------------------
# (velocity (vx, vy, wz) or None to stand, seconds): turns, walks, stops, back and side steps
MANEUVERS: tuple[tuple[tuple[float, float, float] | None, float], ...] = (
    (None, 1.0),
    ((0.0, 0.0, 0.6), 1.5),
    ((0.18, 0.0, 0.0), 3.0),
    (None, 1.0),
    ((-0.12, 0.0, 0.0), 2.0),
    ((0.0, 0.1, 0.0), 1.0),
    ((0.0, 0.0, -0.6), 1.2),
    ((0.18, 0.0, 0.0), 3.0),
    ((0.1, -0.08, 0.0), 1.5),
    (None, 0.6),
    ((0.0, 0.0, 0.6), 1.0),
    ((0.18, 0.0, 0.0), 2.0),
    (None, 2.0),
)


def maneuver_program() -> DirectiveProgram:
    segments = [
        Segment(duration)
        if velocity is None
        else Segment(duration, velocity=velocity, stand=False, blend=0.0)
        for velocity, duration in MANEUVERS
    ]
    return DirectiveProgram(segments, name="maneuver")


def maneuver_trial(trial: Trial, settings: Settings) -> dict:
    """The GoTo-like sequence of :data:`MANEUVERS`; falls."""
    program = maneuver_program()
    episode = Episode(trial, settings, program)
    episode.run_until(program.duration)
    return episode.result()


def summarize_maneuver(records: list[dict]) -> dict:
    rows = _valid(records)
    if not rows:
        return {}
    falls = sum(r["fell"] for r in rows)
    return {"trials": len(rows), "falls": falls, "fall_rate": rate(falls, len(rows))}


# --- scenario 5: real-time factor -------------------------------------------------------------
@contextlib.contextmanager
def one_core() -> Iterator[int | None]:
    """Pin this process to one core for the measurement (where the OS allows it)."""
    if not hasattr(os, "sched_setaffinity"):
        yield None
        return
    before = os.sched_getaffinity(0)
    core = min(before)
    os.sched_setaffinity(0, {core})
    try:
        yield core
    finally:
        os.sched_setaffinity(0, before)


def rtf_trial(trial: Trial, settings: Settings) -> dict:
    import mujoco

    t = settings.timing
    walk = (WALK_PUSH_SPEED, 0.0, 0.0)
    program = DirectiveProgram(
        [Segment(1.0), Segment(t.rtf_walk, velocity=walk, stand=False), Segment(1.0)]
    )
    with one_core() as core:
        episode = Episode(trial, settings, program)
        model = episode.backend.model
        standing = mujoco.MjData(model)
        mujoco.mj_copyData(standing, model, episode.backend.data)

        steps = int(round(t.bare_segment / model.opt.timestep))
        bare = []
        for _ in range(t.bare_repeats):
            data = mujoco.MjData(model)
            mujoco.mj_copyData(data, model, standing)
            began = time.perf_counter()
            mujoco.mj_step(model, data, nstep=steps)
            bare.append(steps / (time.perf_counter() - began))

        episode.run_until(1.0)
        sim_began, ticks_began = episode.time, episode.ticks
        control, physics = episode.control_seconds, episode.physics_seconds
        began = time.perf_counter()
        episode.run_until(1.0 + t.rtf_walk)
        wall = time.perf_counter() - began
    simulated = episode.time - sim_began
    ticks = max(1, episode.ticks - ticks_began)
    control = episode.control_seconds - control
    physics = episode.physics_seconds - physics
    bare_rtf = statistics.median(bare) * model.opt.timestep
    rtf = simulated / wall
    record = {
        "core": core,
        "walk_simulated": simulated,
        "walk_wall": wall,
        "real_time_factor": rtf,
        "bare_real_time_factor": bare_rtf,
        "ratio_to_bare": rtf / bare_rtf,
        "controller_ms_per_tick": 1000 * control / ticks,
        "physics_ms_per_tick": 1000 * physics / ticks,
    }
    record.update(episode.result())
    return record


TRIALS: dict[str, Callable[[Trial, Settings], dict]] = {
    "push": push_trial,
    "velocity": velocity_trial,
    "carry": carry_trial,
    "squat": squat_trial,
    "floor-reach": floor_reach_trial,
    "maneuver": maneuver_trial,
    "rtf": rtf_trial,
}


def run_trial(trial: Trial, settings: Settings) -> dict:
    """One trial as a JSON-ready record; an exception becomes an ``error`` record."""
    return trials.run_trial(TRIALS[trial.scenario], trial, settings)


# --- summaries ----------------------------------------------------------------------------
def _valid(records: list[dict]) -> list[dict]:
    return [r for r in records if not r.get("error")]


def summarize_push(records: list[dict]) -> dict:
    out: dict = {}
    stand = _valid([r for r in records if r["case"] == "stand"])
    if stand:
        falls = sum(r["fell"] for r in stand)
        out["stand"] = {"trials": len(stand), "falls": falls, "fall_rate": rate(falls, len(stand))}
    for kind in ("stand", "walk"):
        for direction in DIRECTIONS:
            for magnitude in PUSH_MAGNITUDES if kind == "stand" else (WALK_PUSH,):
                case = f"{kind}-{direction}-{magnitude:g}"
                rows = _valid([r for r in records if r["case"] == case])
                if not rows:
                    continue
                survived = sum(r["survived"] for r in rows)
                out.setdefault(f"{kind}ing" if kind == "walk" else "standing", {}).setdefault(
                    direction, {}
                )[f"{magnitude:g}"] = {
                    "trials": len(rows),
                    "survived": survived,
                    "survival_rate": rate(survived, len(rows)),
                    "fell_before_push": sum(r["fell_before_push"] for r in rows),
                }
    return out


def summarize_velocity(records: list[dict]) -> dict:
    out = {}
    for name, command in VELOCITY_COMMANDS.items():
        rows = _valid([r for r in records if r["case"] == name])
        if not rows:
            continue
        tracked = [r for r in rows if not r["fell"] and "windows" in r]
        entry: dict = {
            "command": list(command),
            "trials": len(rows),
            "falls": sum(r["fell"] for r in rows),
        }
        if tracked:
            windows = sum(r["windows"] for r in tracked)
            entry.update(
                rms_planar=math.sqrt(sum(r["sum_sq_planar"] for r in tracked) / windows),
                rms_yaw=math.sqrt(sum(r["sum_sq_yaw"] for r in tracked) / windows),
                worst_trial_rms_planar=max(r["rms_planar"] for r in tracked),
                worst_trial_rms_yaw=max(r["rms_yaw"] for r in tracked),
                mean_velocity=np.mean([r["mean_velocity"] for r in tracked], axis=0).tolist(),
            )
            if command[2] == 0.0:
                drift = [abs(r["heading_change"]) for r in tracked]
                entry.update(heading_drift_mean=float(np.mean(drift)), heading_drift_max=max(drift))
        out[name] = entry
    return out


def summarize_carry(records: list[dict]) -> dict:
    rows = _valid(records)
    if not rows:
        return {}
    falls, drops = sum(r["fell"] for r in rows), sum(r["dropped"] for r in rows)
    failed = sum(r["failed"] for r in rows)
    reasons: dict[str, int] = {}
    for r in rows:
        if r["drop"]:
            reasons[r["drop"]["why"]] = reasons.get(r["drop"]["why"], 0) + 1
    return {
        "trials": len(rows),
        "falls": falls,
        "drops": drops,
        "failures": failed,
        "failure_rate": rate(failed, len(rows)),
        "drop_reasons": reasons,
        "mean_distance": float(np.mean([r["distance"] for r in rows])),
        "mean_lift": float(np.mean([r.get("lift", 0.0) for r in rows])),
        # over the trials that neither fell nor dropped the box
        "slip_cm": trials.stats([100 * r["slip"] for r in rows if "slip" in r]),
        "weakest_press_n": trials.stats([r["weakest_press"] for r in rows if "weakest_press" in r]),
    }


def _summarize_reps(rows: list[dict], key: str, name: str) -> tuple[dict, list[float]]:
    """Falls and reps of a repeated down-and-up program; ``key`` holds each rep's lowest
    height, summarized as ``<name>_mean`` and ``<name>_worst``."""
    lows = [h for r in rows for h in r[key]]
    falls = sum(r["fell"] for r in rows)
    return {
        "trials": len(rows),
        "falls": falls,
        "fall_rate": rate(falls, len(rows)),
        "reps_done_mean": float(np.mean([r["reps_done"] for r in rows])),
        f"{name}_mean": float(np.mean(lows)) if lows else None,
        f"{name}_worst": max(lows) if lows else None,
    }, lows


def summarize_squat(records: list[dict]) -> dict:
    rows = _valid(records)
    if not rows:
        return {}
    out, bottoms = _summarize_reps(rows, "bottom_heights", "bottom_height")
    out["squats"] = len(bottoms)
    out["squats_reaching_depth"] = sum(h <= SQUAT_HEIGHT + SQUAT_REACHED for h in bottoms)
    return out


def summarize_floor_reach(records: list[dict]) -> dict:
    rows = _valid(records)
    if not rows:
        return {}
    out, bottoms = _summarize_reps(rows, "hand_bottoms", "hand_bottom")
    out["reaches"] = len(bottoms)
    out["reaches_below_box_top"] = sum(h < FLOOR_BOX_TOP for h in bottoms)
    return out


def summarize_rtf(records: list[dict]) -> dict:
    rows = _valid(records)
    if not rows:
        return {}
    rtf = [r["real_time_factor"] for r in rows]
    return {
        "trials": len(rows),
        "falls": sum(r["fell"] for r in rows),
        "real_time_factor_median": statistics.median(rtf),
        "real_time_factor_min": min(rtf),
        "bare_real_time_factor_median": statistics.median(r["bare_real_time_factor"] for r in rows),
        "ratio_to_bare_median": statistics.median(r["ratio_to_bare"] for r in rows),
        "controller_ms_per_tick_median": statistics.median(
            r["controller_ms_per_tick"] for r in rows
        ),
        "physics_ms_per_tick_median": statistics.median(r["physics_ms_per_tick"] for r in rows),
    }


SUMMARIES = {
    "push": summarize_push,
    "velocity": summarize_velocity,
    "carry": summarize_carry,
    "squat": summarize_squat,
    "floor-reach": summarize_floor_reach,
    "maneuver": summarize_maneuver,
    "rtf": summarize_rtf,
}


def summarize(records: list[dict]) -> dict:
    """Per scenario, per setting (nominal / dr): the metrics; plus trial errors."""
    out: dict = {}
    for scenario in SCENARIOS:
        for setting in ("nominal", "dr"):
            rows = [r for r in records if r["scenario"] == scenario and r["setting"] == setting]
            if rows:
                entry = SUMMARIES[scenario](rows)
                entry["errors"] = sum(bool(r.get("error")) for r in rows)
                out.setdefault(scenario, {})[setting] = entry
    return out


def criteria(summary: dict) -> dict:
    """The issue's 'done when' figures, where the summary holds the data for them."""
    out: dict = {}

    def failures(setting: str) -> tuple[int, int]:
        bad = total = 0
        push = summary.get("push", {}).get(setting, {})
        if "stand" in push:
            bad += push["stand"]["falls"]
            total += push["stand"]["trials"]
        for group in ("standing", "walking"):
            for by_magnitude in push.get(group, {}).values():
                for cell in by_magnitude.values():
                    bad += cell["trials"] - cell["survived"]
                    total += cell["trials"]
        for cell in summary.get("velocity", {}).get(setting, {}).values():
            if isinstance(cell, dict):
                bad += cell["falls"]
                total += cell["trials"]
        carry = summary.get("carry", {}).get(setting, {})
        bad += carry.get("failures", 0)
        total += carry.get("trials", 0)
        squat = summary.get("squat", {}).get(setting, {})
        bad += squat.get("falls", 0)
        total += squat.get("trials", 0)
        return bad, total

    for setting, limit in (("nominal", 0.0), ("dr", 0.02)):
        bad, total = failures(setting)
        if total:
            out[f"falls_and_drops_{setting}"] = {
                "value": bad / total,
                "failed": bad,
                "trials": total,
                "limit": limit,
                "pass": bad / total <= limit,
            }
    for setting in ("nominal", "dr"):
        standing = summary.get("push", {}).get(setting, {}).get("standing", {})
        cells = [c for d in standing.values() for m, c in d.items() if float(m) <= 15.0]
        if cells:
            out[f"standing_pushes_to_15_{setting}"] = {
                "value": min(c["survival_rate"] for c in cells),
                "limit": 1.0,
                "pass": all(c["survived"] == c["trials"] for c in cells),
            }
    tracking = {
        k: v for k, v in summary.get("velocity", {}).get("nominal", {}).items() if k != "errors"
    }
    tracked = [v for v in tracking.values() if "rms_planar" in v]
    if tracked:
        worst_planar = max(v["rms_planar"] for v in tracked)
        worst_yaw = max(v["rms_yaw"] for v in tracked)
        out["tracking_rms_nominal"] = {
            "worst_planar": worst_planar,
            "worst_yaw": worst_yaw,
            "limit": 0.05,
            "pass": worst_planar <= 0.05 and worst_yaw <= 0.05 and len(tracked) == len(tracking),
        }
    rtf = summary.get("rtf", {}).get("nominal", {}) or summary.get("rtf", {}).get("dr", {})
    if "real_time_factor_median" in rtf:
        out["real_time_factor"] = {
            "value": rtf["real_time_factor_median"],
            "ratio_to_bare": rtf["ratio_to_bare_median"],
            "limit": 8.0,
            "ratio_limit": 0.15,
            "pass": rtf["real_time_factor_median"] >= 8.0 and rtf["ratio_to_bare_median"] >= 0.15,
        }
    return out


# --- report ----------------------------------------------------------------------------------
def _fmt(value, digits: int = 3) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def tables(summary: dict) -> list[Table]:
    out = []

    def table(title: str, rows: list[tuple[str, str, str]]) -> None:
        t = Table(title=title)
        for name in ("case", "nominal", "DR"):
            t.add_column(name, justify="left" if name == "case" else "right")
        for row in rows:
            t.add_row(*row)
        out.append(t)

    def both(scenario: str) -> tuple[dict, dict]:
        s = summary.get(scenario, {})
        return s.get("nominal", {}), s.get("dr", {})

    if "push" in summary:
        nominal, dr = both("push")
        rows = []
        if "stand" in nominal or "stand" in dr:

            def stand(s: dict) -> str:
                return f"{s['trials'] - s['falls']}/{s['trials']} up" if s else "-"

            rows.append(("stand still", stand(nominal.get("stand")), stand(dr.get("stand"))))
        for group in ("standing", "walking"):
            for direction in DIRECTIONS:
                magnitudes = PUSH_MAGNITUDES if group == "standing" else (WALK_PUSH,)
                for m in magnitudes:

                    def cell(s: dict, group=group, direction=direction, m=m) -> str:
                        c = s.get(group, {}).get(direction, {}).get(f"{m:g}")
                        return f"{c['survived']}/{c['trials']}" if c else "-"

                    rows.append((f"{group} {direction} {m:g} N·s", cell(nominal), cell(dr)))
        table("1. pushes: survived / trials", rows)
    if "velocity" in summary:
        nominal, dr = both("velocity")
        t = Table(title="2. velocity tracking: RMS error over 1 s windows; heading drift over 10 s")
        for name in ("command (vx, vy, wz)", "planar m/s", "yaw rad/s", "drift rad", "falls"):
            t.add_column(name, justify="left" if name.startswith("command") else "right")
        for name, command in VELOCITY_COMMANDS.items():

            def pair(key: str, name=name) -> str:
                return " / ".join(_fmt(s.get(name, {}).get(key)) for s in (nominal, dr))

            t.add_row(
                f"{name} {command}",
                pair("rms_planar"),
                pair("rms_yaw"),
                pair("heading_drift_max") if command[2] == 0.0 else "",
                pair("falls"),
            )
        t.caption = "each cell: nominal / DR"
        out.append(t)
    if "carry" in summary:
        nominal, dr = both("carry")

        def carry(s: dict) -> str:
            if not s or "trials" not in s:
                return "-"
            return f"{s['falls']} falls, {s['drops']} drops / {s['trials']}"

        table("3. carry 3 kg over the course", [("course", carry(nominal), carry(dr))])
    if "squat" in summary:
        nominal, dr = both("squat")

        def squat(s: dict) -> str:
            if not s or "trials" not in s:
                return "-"
            return f"{s['falls']} falls / {s['trials']}, bottom {_fmt(s['bottom_height_mean'])} m"

        table("4. squats", [("squat-rise", squat(nominal), squat(dr))])
    if "floor-reach" in summary:
        nominal, dr = both("floor-reach")

        def reach(s: dict) -> str:
            if not s or "trials" not in s:
                return "-"
            return (
                f"{s['falls']} falls / {s['trials']}, hands down to {_fmt(s['hand_bottom_mean'])} m"
            )

        table("4b. floor reach (hip hinge)", [("hinge-rise", reach(nominal), reach(dr))])
    if "maneuver" in summary:
        nominal, dr = both("maneuver")

        def maneuver(s: dict) -> str:
            return f"{s['falls']} falls / {s['trials']}" if s and "trials" in s else "-"

        table("4c. GoTo-like maneuvers", [("goto-like", maneuver(nominal), maneuver(dr))])
    if "rtf" in summary:
        nominal, dr = both("rtf")

        def rtf(s: dict) -> str:
            if "real_time_factor_median" not in s:
                return "-"
            return (
                f"{s['real_time_factor_median']:.1f}x ({s['ratio_to_bare_median']:.0%} of bare "
                f"{s['bare_real_time_factor_median']:.1f}x)"
            )

        table("5. real-time factor, one core, walking", [("walk 0.4 m/s", rtf(nominal), rtf(dr))])
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    trials.add_trial_arguments(
        parser,
        SCENARIOS,
        trials_help="seeds per case and setting (50; --quick 2)",
        dr_default="both",
        quick_help="CI-sized: 2 seeds, short runs",
    )
    parser.add_argument("--robot", default="g1")
    trials.add_output_arguments(parser, "wbc_bench")
    parser.add_argument("--controller", default="model-based", help=argparse.SUPPRESS)
    parser.add_argument(
        "--cases", nargs="+", metavar="CASE", help="only these cases of the scenarios (all)"
    )
    args = parser.parse_args(argv)
    options = trials.resolve_options(parser, args, "wbc_bench", SCENARIOS, full_trials=50)
    known = {case for scenario in options.scenarios for case in cases(scenario)}
    unknown = sorted(set(args.cases or ()) - known)
    if unknown:
        parser.error(
            f"unknown case(s) {', '.join(unknown)}; the scenarios have: {', '.join(sorted(known))}"
        )
    settings = Settings(controller=args.controller, robot=args.robot, quick=args.quick)

    try:  # fail once, in one line, on a controller or robot that cannot run at all
        from wbc.factory import make_controller

        make_controller(robot_spec(args.robot), kind=args.controller)
    except HanoiTampError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2

    # Before the run: files edited while it runs were not what the workers loaded.
    header = trials.provenance("wbc", "benchmarks.wbc_bench", argv, git=True)
    console = Console(width=max(Console().width, 120))
    run = trials.run_resumable(
        make_trials(options.scenarios, options.trials, options.dr_settings, args.cases),
        settings,
        options.out_dir,
        args.workers,
        run_trial,
        console,
        serial=lambda t: t.scenario == "rtf",  # timed alone, here, after all others
    )
    summary = summarize(run.records)
    result = {
        **header,
        "settings": asdict(settings)
        | {
            "trials": options.trials,
            "dr": args.dr,
            "scenarios": options.scenarios,
            "cases": args.cases,
            "workers": args.workers,
            # the scene's (results written before 2026-12-24 ran noslip)
            "contact_solver": DEFAULT_CONTACT_SOLVER,
        },
        "timing": asdict(settings.timing),
        "velocity_commands": VELOCITY_COMMANDS,
        **run.report(),
        "summary": summary,
        "criteria": criteria(summary),
    }
    notes = [
        f"{name}: {'pass' if check['pass'] else 'FAIL'}  {check}"
        for name, check in result["criteria"].items()
    ]
    trials.write_result(options.out, result, console, tables(summary), run.log, notes)
    return 0


if __name__ == "__main__":
    sys.exit(main())
