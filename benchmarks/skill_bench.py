"""Skill benchmark: Pickup, Place, GoTo and GoTo-with-box through the shared WBC, seeded, with DR.

Every trial is one fresh episode: a :class:`RobotSession` (one controller for
the whole episode) on a seeded instance, the skills stepped at 50 Hz exactly
as the executor steps them.  Skills see only their observations; ground truth
(the simulator's state and the backend's monitor) is read for metrics only,
after every skill tick.  Trial ``i`` uses seed ``base_seed + i`` (``--seed``,
default 0); seed s gives the same scene with and without DR.  The draws the
benchmark adds (box, platform, yaw offset, target tower) come from
``np.random.default_rng([seed, k])`` with k fixed per scenario, so they are the
same in both settings too.

1. ``pickup-place``.  ``sample_instance(seed, n_boxes=1, dr)`` with the box's
   edges, mass and friction redrawn from :data:`BOX_RANGES` (the published
   skill-training ranges restricted to what fits between the G1's hands:
   edges 0.20-0.40 m), and a static platform under the start tower
   (``start_platform``) whose top, the support height, is 0 (the floor) with
   probability :data:`FLOOR_SHARE`, else uniform in (0, 0.95] m.  The robot
   starts at the tower's standoff (:func:`skills.standoff.standoff_pose`)
   turned about the tower's centre by a yaw offset uniform in ±18°, so the
   box is straight ahead but appears turned.  Pickup; then 2 s holding; then,
   if Pickup reported success, Place back on the platform
   (``PlaceParams(box, tower pose, onto=None, support_height=platform)``) and
   1 s standing.
2. ``pickup-floor``.  The same with a Humanoid Hanoi box (edges, mass and
   friction from the instance sampler, :data:`hanoi_tamp.world.instance.SAMPLING`)
   standing on the floor, the robot at the floor standoff: the case every
   Hanoi episode's first move ends in.
3. ``goto``.  ``sample_instance(seed, dr)`` (all boxes on l1), the robot at
   the origin facing +x; GoTo to the standoff of a random tower (its stack's
   widest box, 0.30 m for an empty tower), then 1 s standing.
4. ``goto-with-box``.  The same instance; the robot starts at l1's standoff
   facing the stack square-on (:data:`CARRY_YAW_OFFSET` = 0: turned by up to
   18°, the squatting knee hits the bottom box and the G1 falls before the
   carry starts; the turned case is scenario 1's), picks up the top box
   (b1), holds 1 s, then GoToWithBox to the standoff of l2 or l3 (random),
   then 1 s standing.
5. ``carry-middle``.  Scenario 4 with the top box left out, so ``b2`` stands on
   ``b3``: the pickup of a stack's middle box and its carry, the second move of
   every Hanoi episode (the squat is deepest there, with a box under the knees).
6. ``carry-floor``.  Scenario 2's box and start (a Humanoid Hanoi box on the
   floor), picked up, held 1 s, then carried with GoToWithBox to the standoff
   of another (empty) tower: how every Hanoi episode carries its largest box,
   and where the benchmark's lost boxes came from.
7. ``carry-floor-heavy``.  Scenario 6 with the box's mass drawn from the top of
   the Hanoi range, :data:`HEAVY_MASS` (2.5-3.0 kg): in the Hanoi runs at
   f29062a and a36f410, floor carries of a box over 2.5 kg lost it 22 times in
   33, of a box under 2.2 kg once in 78; scenario 6 draws few heavy boxes.
8. ``first-move``.  Scenario 4's carry of the stack's top box, then, if it
   arrived holding the box, Place on the floor at the target tower
   (``PlaceParams(box, tower pose, onto=None, support_height=0)``; the carry
   ends at the standoff for that, as the executor grounds it) and 1 s
   standing: the first move of every Hanoi episode, whose Place ended 4 of the
   40 Hanoi episodes at f29062a and a36f410.
9. ``floor-move``.  Hanoi's fourth move: a box of the instance sampler's
   ``large`` size bin (0.32-0.35 m edges, mass from the whole Hanoi range) taken
   off the floor, carried to another tower's floor-placing standoff and set down
   on the floor there, as in scenario 8.  At e3ae071, 7 of 14 such Places in the
   Hanoi runs on seeds 1010-1019 ended in a fall.

Success is reported twice: by the skill's own status, and by ground truth
(:func:`pickup_truth`, :func:`place_truth`, :func:`arrival_truth`); a trial
counts as a success in the table only where both agree, and disagreements are
counted.  Metrics, per skill run:

* Foot force distribution: the normal contact force under each foot
  (``backend.foot_forces()``, N) sampled every skill tick (20 ms) over the
  skill; mean and std pooled over both feet, the mean of the total, and the
  mean share on the left foot.
* CoM displacement error, two definitions: ``com_error`` is the controller's
  own planar measured-vs-planned CoM error (its diagnostics), mean and max
  over the skill; ``com_offset`` is ground truth: the planar distance from the
  robot's centre of mass (the held box's mass added while only the robot
  touches it) to the midpoint of the two foot frames, mean and max over the
  skill ticks in double support.
* Place: the box's true resting position error (cm, planar, to the tower's
  centre), its signed component along the robot's heading (cm, < 0: short of
  the target) and yaw error (degrees, mod 90°, to the tower's yaw).
* GoTo: true arrival error (cm, planar, and degrees) of the pelvis against
  the target, time to the skill's end, and collisions: any contact between a
  robot geom (or the held box) and a box geom not held, checked after every
  skill tick (``data.contact``).

Trials are appended as JSON lines to ``<out-dir>/trials.jsonl``; a restart
skips every trial already there with the same settings.  A trial that raises
is recorded as an ``error`` and the run goes on.

    python -m benchmarks.skill_bench                       # 1000 trials per scenario and setting
    python -m benchmarks.skill_bench --quick               # CI-sized: 2 trials each
    python -m benchmarks.skill_bench --trials 10 --workers 1 --dr both
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
from rich.console import Console
from rich.table import Table

from benchmarks import trials
from benchmarks.trials import rate
from hanoi_tamp.world.contact_solver import CONTACT_SOLVERS, DEFAULT_CONTACT_SOLVER

SCENARIOS = (
    "pickup-place",
    "pickup-floor",
    "goto",
    "goto-with-box",
    "carry-middle",
    "carry-floor",
    "carry-floor-heavy",
    "first-move",
    "floor-move",
)
PICK_SCENARIOS = ("pickup-place", "pickup-floor")  # a Pickup then a Place back
MOVE_SCENARIOS = ("first-move", "floor-move")  # a carry, then a Place on the floor
BENCH_VERSION = 1  # bump when a change makes old trial records incomparable

#: Published skill-training ranges, edges restricted to what fits between the hands.
BOX_RANGES = {
    "edge_m": (0.20, 0.40),
    "mass_kg": (0.3, 3.5),
    "friction": (0.1, 1.0),
}
SUPPORT_RANGE = (0.0, 0.95)  # m, support height (platform top; 0 = the floor)
FLOOR_SHARE = 0.1  # share of pickup-place trials with the box on the floor (no platform)
YAW_OFFSET = math.radians(18.0)  # rad; the robot starts turned by up to this about the tower
CARRY_YAW_OFFSET = 0.0  # rad; goto-with-box starts square-on (turned, the knee hits the stack)
HEAVY_MASS = (2.5, 3.0)  # kg, carry-floor-heavy's box mass
LOW_SUPPORT = 0.2  # m; supports below this are "low boxes"
EMPTY_TOWER_BOX = 0.30  # m; standoff box size for an empty tower
HOLD_AFTER_PICKUP = 2.0  # s
HOLD_AFTER = 1.0  # s of standing after a skill before ground truth is read
SKILL_CAP = 150.0  # s of simulated time per skill, beyond the skills' own timeouts
LIFTED = 0.03  # m above its start height the box must be, held, after Pickup
UPRIGHT = math.radians(10.0)  # rad of box tilt that still counts as upright
PLACE_POSITION_TOLERANCE = 0.06  # m (Place's own tolerance)
PLACE_HEIGHT_TOLERANCE = 0.05  # m
_STREAM = {
    "pickup-place": 101,
    "goto": 202,
    "goto-with-box": 303,
    "pickup-floor": 404,
    "carry-middle": 505,
    "carry-floor": 606,
    "carry-floor-heavy": 707,
    "first-move": 808,
    "floor-move": 909,
}


@dataclass(frozen=True)
class Settings:
    """Everything besides the trial itself that changes a trial's result."""

    robot: str = "g1"
    bench_version: int = BENCH_VERSION
    contact_solver: str = DEFAULT_CONTACT_SOLVER  # see trials.RAN_BEFORE_THE_FIELD


@dataclass(frozen=True)
class Trial(trials.Seeded):
    scenario: str
    dr: bool
    seed: int

    @property
    def key(self) -> str:
        return f"{self.scenario}/{self.setting}/{self.seed}"


def make_trials(
    scenarios: Sequence[str], trials: int, dr_settings: Sequence[bool], base_seed: int = 0
) -> list[Trial]:
    """Trial i of every scenario and setting uses seed ``base_seed + i``."""
    return [
        Trial(scenario, dr, base_seed + i)
        for scenario in scenarios
        for dr in dr_settings
        for i in range(trials)
    ]


def trial_rng(trial: Trial) -> np.random.Generator:
    """The benchmark's own draws for a trial (the same with and without DR)."""
    return np.random.default_rng([trial.seed, _STREAM[trial.scenario]])


@dataclass(frozen=True)
class PickupDraw:
    size: tuple[float, float, float]
    mass: float
    friction: float
    support: float  # m, platform height (0: the floor)
    yaw_offset: float  # rad


def draw_floor_pickup(
    rng: np.random.Generator,
    mass_range: tuple[float, float] | None = None,
    size_range: tuple[float, float] | None = None,
) -> PickupDraw:
    """A Humanoid Hanoi box (the instance sampler's size, mass and friction) on the floor;
    its mass from ``mass_range`` and its edges from ``size_range`` if given."""
    from hanoi_tamp.world.instance import SAMPLING

    size = tuple(float(v) for v in rng.uniform(*(size_range or SAMPLING.size_range), size=3))
    mass = float(rng.uniform(*(mass_range or SAMPLING.mass)))
    friction = float(rng.uniform(*SAMPLING.friction))
    yaw_offset = float(rng.uniform(-YAW_OFFSET, YAW_OFFSET))
    return PickupDraw(size, mass, friction, 0.0, yaw_offset)


def draw_pickup(rng: np.random.Generator) -> PickupDraw:
    size = tuple(float(v) for v in rng.uniform(*BOX_RANGES["edge_m"], size=3))
    mass = float(rng.uniform(*BOX_RANGES["mass_kg"]))
    friction = float(rng.uniform(*BOX_RANGES["friction"]))
    on_floor = rng.random() < FLOOR_SHARE
    support = 0.0 if on_floor else float(SUPPORT_RANGE[1] - rng.uniform(0, SUPPORT_RANGE[1]))
    yaw_offset = float(rng.uniform(-YAW_OFFSET, YAW_OFFSET))
    return PickupDraw(size, mass, friction, support, yaw_offset)


# --- episodes -------------------------------------------------------------------------
_NAMES: dict[str, tuple[list[str], list[str]]] = {}


def _dr_names(robot: str) -> tuple[list[str], list[str]]:
    if robot not in _NAMES:
        from hanoi_tamp.robots import load_robot
        from hanoi_tamp.world.scene import robot_body_and_joint_names

        _NAMES[robot] = robot_body_and_joint_names(load_robot(robot))
    return _NAMES[robot]


def base_instance(trial: Trial, settings: Settings, n_boxes: int = 3):
    from hanoi_tamp.world.instance import sample_instance

    bodies, joints = _dr_names(settings.robot) if trial.dr else ((), ())
    return sample_instance(
        trial.seed,
        n_boxes=n_boxes,
        robot=settings.robot,
        dr=trial.dr,
        body_names=bodies,
        joint_names=joints,
    )


def turned_standoff(
    tower, box_size, yaw_offset: float, floor: bool = False
) -> tuple[float, float, float]:
    """The tower's standoff from the origin's side, turned by ``yaw_offset`` about the tower."""
    from skills.standoff import standoff_pose

    x, y, yaw = standoff_pose((tower.x, tower.y), tower.yaw, box_size, (0.0, 0.0), floor=floor)
    distance = math.hypot(tower.x - x, tower.y - y)
    yaw += yaw_offset
    return (tower.x - distance * math.cos(yaw), tower.y - distance * math.sin(yaw), yaw)


def _yaw_of(mat: np.ndarray) -> float:
    rot = mat.reshape(3, 3)
    return float(math.atan2(rot[1, 0], rot[0, 0]))


def _mod90(angle: float) -> float:
    quarter = math.pi / 2
    return abs((angle + quarter / 2) % quarter - quarter / 2)


class Episode:
    """A session plus the ground-truth bookkeeping the metrics need."""

    def __init__(self, instance, contact_solver: str = DEFAULT_CONTACT_SOLVER):
        import mujoco

        from hanoi_tamp.backends.mujoco_backend import MujocoBackend
        from hanoi_tamp.backends.session import RobotSession

        self.instance = instance
        self.backend = MujocoBackend(instance, contact_solver=contact_solver)
        self.session = RobotSession(self.backend)
        self.data = self.backend.data
        self.model = self.backend.model
        index = self.backend.index
        self.index = index
        self.is_robot = np.zeros(self.model.ngeom, dtype=bool)
        self.is_robot[index.robot_geoms] = True
        self.box_of_geom = {g: name for name, g in index.box_geoms.items()}
        self.feet = [
            mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, frame.body)
            for frame in self.backend.robot.feet.values()
        ]
        self.hands = [
            (mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, frame.body), frame.offset)
            for frame in self.backend.robot.hands.values()
        ]
        self.obs = self.session.start()

    # --- ground truth -------------------------------------------------------------
    def grip_height(self, held: str) -> float:
        """Height (m) of the held box's centre above the mean of the hand points: it falls
        as the box slips down in the grip."""
        hands = [
            self.data.xpos[body] + self.data.xmat[body].reshape(3, 3) @ np.asarray(offset)
            for body, offset in self.hands
        ]
        return float(self.box_pos(held)[2] - np.mean([h[2] for h in hands]))

    def base_pose(self) -> tuple[float, float, float]:
        base = self.index.base_body
        x, y = self.data.xpos[base][:2]
        return float(x), float(y), _yaw_of(self.data.xmat[base])

    def box_pos(self, box: str) -> np.ndarray:
        return self.data.xpos[self.index.box_bodies[box]].copy()

    def box_yaw(self, box: str) -> float:
        return _yaw_of(self.data.xmat[self.index.box_bodies[box]])

    def support(self, box: str):
        return self.backend.monitor.supports(self.data)[box]

    def tilt(self, box: str) -> float:
        return self.backend.monitor.box_tilt(self.data, box)

    def fallen(self) -> bool:
        return self.session.fallen()

    def events(self, since: float = -math.inf) -> list[dict]:
        return [
            {"kind": e.kind, "time": round(e.time, 3), "detail": e.detail}
            for e in self.backend.events
            if e.time >= since
        ]

    def collisions(self, held: str | None) -> set[str]:
        """Boxes (not ``held``) touched now by a robot geom or by the held box."""
        touched = set()
        held_geom = self.index.box_geoms.get(held) if held else None
        for g1, g2 in self.data.contact.geom[: self.data.ncon]:
            for mine, other in ((int(g1), int(g2)), (int(g2), int(g1))):
                box = self.box_of_geom.get(other)
                if box is None or box == held:
                    continue
                if self.is_robot[mine] or (held_geom is not None and mine == held_geom):
                    touched.add(box)
        return touched

    def com_offset(self, held: str | None) -> float | None:
        """Planar distance (m), true CoM (with ``held``, a box in the hands) to the feet's
        midpoint (None off double support)."""
        if self.obs.diagnostics.support != "double":
            return None
        base = self.index.base_body
        mass = float(self.model.body_subtreemass[base])
        com = self.data.subtree_com[base].copy() * mass
        if held is not None:
            body = self.index.box_bodies[held]
            box_mass = float(self.model.body_subtreemass[body])
            com += self.data.subtree_com[body] * box_mass
            mass += box_mass
        com /= mass
        mid = np.mean([self.data.xpos[f][:2] for f in self.feet], axis=0)
        return float(np.hypot(*(com[:2] - mid)))

    # --- driving --------------------------------------------------------------------
    def run_skill(self, skill, params, held: str | None = None) -> dict:
        """Start ``skill`` and step it until it ends, the robot falls or :data:`SKILL_CAP`."""
        obs = self.obs
        skill.start(obs, params)
        began, wall = obs.time, time.perf_counter()
        forces: list[tuple[float, float]] = []
        com_errors: list[float] = []
        offsets: list[float] = []
        grips: list[tuple[float, float]] = []  # (time, grip height) while the box is held
        touched: set[str] = set()
        contact_ticks = 0
        while not skill.status.done and not self.fallen() and obs.time - began < SKILL_CAP:
            obs = self.obs = self.session.tick(skill.step(obs))
            feet = self.backend.foot_forces()
            forces.append((feet.get("left", 0.0), feet.get("right", 0.0)))
            com_errors.append(float(obs.diagnostics.com_error))
            in_hands = held if held is not None and self.support(held).kind == "held" else None
            offset = self.com_offset(in_hands)
            if offset is not None:
                offsets.append(offset)
            if in_hands is not None:
                grips.append((obs.time, self.grip_height(in_hands)))
            now = self.collisions(held)
            if now:
                contact_ticks += 1
                touched |= now
        outcome = skill.status
        if outcome.done:
            status, reason = outcome.status.value, outcome.reason
        elif self.fallen():
            status, reason = "fell", "robot fell while the skill ran"
        else:
            status, reason = "capped", f"still running after {SKILL_CAP:.0f} s"
        return {
            "status": status,
            "reason": reason,
            "duration": obs.time - began,
            "wall": time.perf_counter() - wall,
            "foot_force": foot_force_stats(forces),
            "com_error": _mean_max(com_errors),
            "com_offset": _mean_max(offsets),
            "grip_sink": grip_sink(grips),
            "collided_with": sorted(touched),
            "contact_ticks": contact_ticks,
        }

    def hold(self, skill, seconds: float) -> None:
        """Keep stepping ``skill``'s hold directive for ``seconds``."""
        end = self.obs.time + seconds
        while self.obs.time < end - 1e-9 and not self.fallen():
            self.obs = self.session.tick(skill.step(self.obs))


GRIP_SETTLE = 3.0  # s of a hold left out of the sink rate: the squeeze seats the box first


def grip_sink(samples: Sequence[tuple[float, float]]) -> float | None:
    """How fast (m/s) a held box slides down in the grip: minus the slope of its height
    above the hands, fitted from :data:`GRIP_SETTLE` after the first sample on (None when
    that leaves under 2 s)."""
    if not samples:
        return None
    t, z = np.asarray(samples, float).T
    keep = t >= t[0] + GRIP_SETTLE
    if keep.sum() < 2 or t[keep][-1] - t[keep][0] < 2.0:
        return None
    return float(-np.polyfit(t[keep], z[keep], 1)[0])


def foot_force_stats(forces: Sequence[tuple[float, float]]) -> dict | None:
    """Mean/std (N) of the per-foot normal force pooled over both feet, total, left share."""
    if not forces:
        return None
    arr = np.asarray(forces, float)
    total = arr.sum(axis=1)
    share = arr[:, 0][total > 1.0] / total[total > 1.0]
    return {
        "mean": float(arr.mean()),
        "std": float(arr.std()),
        "total_mean": float(total.mean()),
        "total_std": float(total.std()),
        "left_share": float(share.mean()) if len(share) else None,
    }


def _mean_max(values: Sequence[float]) -> dict | None:
    if not values:
        return None
    return {"mean": float(np.mean(values)), "max": float(np.max(values))}


# --- ground-truth checks ---------------------------------------------------------------
def _verdict(checks: dict[str, bool]) -> dict:
    """``success`` when every check passed, and the names of those that ``failed``."""
    return {"success": all(checks.values()), "failed": [k for k, ok in checks.items() if not ok]}


def pickup_truth(ep: Episode, box: str, start_z: float) -> dict:
    pos = ep.box_pos(box)
    support = ep.support(box)
    checks = {
        "no_fall": not ep.fallen(),
        "lifted": bool(pos[2] > start_z + LIFTED),
        "held_only": support.kind == "held",
    }
    return _verdict(checks) | {
        "box_rise": float(pos[2] - start_z),
        "support": support.kind,
        "on_platform": support.on_platform,
        "tilt_deg": math.degrees(ep.tilt(box)),
        **grip_geometry(ep, box),
    }


def grip_geometry(ep: Episode, box: str) -> dict:
    """Where the held box's centre is from the hands' (cm, yaw-only base frame): ahead of
    them and below them.  A box gripped behind its centre turns in the hands until its
    centre hangs under them."""
    hands = ep.obs.diagnostics.hands
    if set(hands) != {"left", "right"}:
        return {}
    x, y, yaw = ep.base_pose()
    base_z = float(ep.data.xpos[ep.index.base_body][2])
    pos = ep.box_pos(box)
    dx, dy = pos[0] - x, pos[1] - y
    ahead = math.cos(yaw) * dx + math.sin(yaw) * dy
    mean = np.mean([np.asarray(h, float) for h in hands.values()], axis=0)
    return {
        "box_ahead_of_hands_cm": float(100 * (ahead - mean[0])),
        "box_below_hands_cm": float(100 * (base_z + mean[2] - pos[2])),
    }


def place_truth(ep: Episode, box: str, target: tuple[float, float, float], support: float):
    pos = ep.box_pos(box)
    sup = ep.support(box)
    size_z = next(b.size[2] for b in ep.instance.boxes if b.name == box)
    dx, dy = pos[0] - target[0], pos[1] - target[1]
    position = float(math.hypot(dx, dy))
    # The error along the robot's heading (> 0: beyond the target) and to its left.
    heading = ep.base_pose()[2]
    along = dx * math.cos(heading) + dy * math.sin(heading)
    across = -dx * math.sin(heading) + dy * math.cos(heading)
    height = float(abs(pos[2] - (support + size_z / 2)))
    tilt = ep.tilt(box)
    resting = sup.kind == "floor" and not sup.touched_by_robot and sup.on_platform == (support > 0)
    checks = {
        "no_fall": not ep.fallen(),
        "resting": resting,
        "upright": tilt < UPRIGHT,
        "position": position <= PLACE_POSITION_TOLERANCE,
        "height": height <= PLACE_HEIGHT_TOLERANCE,
    }
    return _verdict(checks) | {
        "position_error_cm": 100 * position,
        "along_error_cm": float(100 * along),
        "across_error_cm": float(100 * across),
        "height_error_cm": 100 * height,
        "yaw_error_deg": math.degrees(_mod90(ep.box_yaw(box) - target[2])),
        "tilt_deg": math.degrees(tilt),
        "support": sup.kind,
        "on_platform": sup.on_platform,
        "resting_upright": bool(resting and tilt < UPRIGHT),
    }


def arrival_truth(ep: Episode, target, pos_tol: float, yaw_tol: float) -> dict:
    x, y, yaw = ep.base_pose()
    position = math.hypot(x - target[0], y - target[1])
    yaw_error = abs((yaw - target[2] + math.pi) % (2 * math.pi) - math.pi)
    checks = {
        "no_fall": not ep.fallen(),
        "position": position <= pos_tol,
        "yaw": yaw_error <= yaw_tol,
    }
    return _verdict(checks) | {
        "position_error_cm": 100 * position,
        "yaw_error_deg": math.degrees(yaw_error),
        "tolerance_cm": 100 * pos_tol,
        "tolerance_deg": math.degrees(yaw_tol),
    }


# --- trials ------------------------------------------------------------------------------
def run_pickup(ep: Episode, box: str, hold: float):
    """Pick ``box`` up, hold it ``hold`` s, then check ground truth: (the skill, its run)."""
    from skills.pickup import Pickup, PickupParams

    start_z = float(ep.box_pos(box)[2])
    pickup = Pickup()
    run = ep.run_skill(pickup, PickupParams(box))
    ep.hold(pickup, hold)
    run["truth"] = pickup_truth(ep, box, start_z)
    run["events"] = ep.events()
    return pickup, run


def run_arrival(ep: Episode, skill, params, target, held: str | None = None) -> dict:
    """Run a GoTo-like ``skill``, stand :data:`HOLD_AFTER` s, check arrival at ``target``."""
    run = ep.run_skill(skill, params, held=held)
    ep.hold(skill, HOLD_AFTER)
    cfg = skill.config
    run["truth"] = arrival_truth(ep, target, cfg.tolerance_pos, cfg.tolerance_yaw)
    return run


def single_box_instance(trial: Trial, settings: Settings, draw: PickupDraw):
    """One box drawn as ``draw`` on the start tower (on its platform), the robot at the
    tower's standoff turned by the draw's yaw offset."""
    from hanoi_tamp.world.instance import HanoiInstance

    sampled = base_instance(trial, settings, n_boxes=1)
    box = sampled.boxes[0].model_copy(
        update={"size": draw.size, "mass": draw.mass, "friction": draw.friction}
    )
    tower = sampled.tower(sampled.start_tower)
    start = turned_standoff(tower, draw.size, draw.yaw_offset, floor=draw.support == 0.0)
    return HanoiInstance.model_validate(
        sampled.model_dump()
        | {"boxes": [box.model_dump()], "start_platform": draw.support, "robot_start": start}
    )


def pickup_place_trial(trial: Trial, settings: Settings) -> dict:
    floor_only = trial.scenario == "pickup-floor"
    draw = (draw_floor_pickup if floor_only else draw_pickup)(trial_rng(trial))
    instance = single_box_instance(trial, settings, draw)
    tower = instance.tower(instance.start_tower)
    ep = Episode(instance, settings.contact_solver)
    name = instance.boxes[0].name
    record: dict = {
        "draw": asdict(draw),
        "support": draw.support,
        "low": draw.support < LOW_SUPPORT,
        "box_centre_height": float(ep.box_pos(name)[2]),
    }
    _, run = run_pickup(ep, name, HOLD_AFTER_PICKUP)
    record["pickup"] = run
    if run["status"] != "success" or ep.fallen():
        record["place"] = None
        return record
    ep.session.held_box = name
    record["place"] = run_place(ep, name, tower, draw.support)
    return record


def run_place(ep: Episode, box: str, tower, support: float) -> dict:
    """Place the held ``box`` at ``tower`` on a support ``support`` high; the run, scored."""
    from skills.place import Place, PlaceParams

    target = (tower.x, tower.y, tower.yaw)
    place = Place()
    since = ep.obs.time
    params = PlaceParams(box, target, onto=None, support_height=support)
    run = ep.run_skill(place, params, held=box)
    ep.session.held_box = None
    ep.hold(place, HOLD_AFTER)
    run["truth"] = place_truth(ep, box, target, support)
    if place.placed_error is not None:
        run["believed_error"] = {
            "position_cm": 100 * place.placed_error[0],
            "yaw_deg": math.degrees(place.placed_error[1]),
        }
    run["events"] = ep.events(since)
    return run


def _widest(instance, tower: str) -> float:
    if tower != instance.start_tower or not instance.boxes:
        return EMPTY_TOWER_BOX
    return max(max(b.size[:2]) for b in instance.boxes)


def goto_trial(trial: Trial, settings: Settings) -> dict:
    from skills.goto import GoTo, GoToParams
    from skills.standoff import standoff_pose

    rng = trial_rng(trial)
    instance = base_instance(trial, settings)
    name = str(rng.choice([t.name for t in instance.towers]))
    tower = instance.tower(name)
    target = standoff_pose((tower.x, tower.y), tower.yaw, _widest(instance, name), (0.0, 0.0))
    ep = Episode(instance, settings.contact_solver)
    # Walking to the stack, the target is tied to its top box (as the executor's grounding does).
    anchor = instance.boxes[0].name if name == instance.start_tower and instance.boxes else None
    run = run_arrival(ep, GoTo(), GoToParams(target, anchor), target)
    run["collision"] = bool(run["collided_with"])
    run["events"] = ep.events()
    return {
        "tower": name,
        "target": list(target),
        "distance": math.hypot(target[0], target[1]),
        "goto": run,
    }


def carry_instance(trial: Trial, settings: Settings):
    """The carry's instance (robot at the start stack), target tower and yaw offset.

    For ``carry-middle`` the top box is left out, so the stack's middle box is on top."""
    rng = trial_rng(trial)
    sampled = base_instance(trial, settings)
    if trial.scenario == "carry-middle":
        sampled = sampled.model_copy(update={"boxes": sampled.boxes[1:]})
    offset = float(rng.uniform(-CARRY_YAW_OFFSET, CARRY_YAW_OFFSET))
    name = str(rng.choice([t.name for t in sampled.towers if t.name != sampled.start_tower]))
    start_tower = sampled.tower(sampled.start_tower)
    start = turned_standoff(start_tower, _widest(sampled, start_tower.name), offset)
    return sampled.model_copy(update={"robot_start": start}), name, offset


def goto_with_box_trial(trial: Trial, settings: Settings) -> dict:
    """Pick the stack's top box and carry it to another tower."""
    return _stack_carry(trial, settings)[0]


def _stack_carry(trial: Trial, settings: Settings, to_place: bool = False):
    """Scenario 4's carry: its record, the episode, the box and the target tower."""
    instance, name, offset = carry_instance(trial, settings)
    ep = Episode(instance, settings.contact_solver)
    box = instance.boxes[0].name  # the top of the start stack (b1, or b2 for middle)
    record: dict = {
        "yaw_offset": offset,
        "tower": name,
        "box_centre_height": float(ep.box_pos(box)[2]),
    }
    tower = instance.tower(name)
    return pickup_and_carry(ep, box, tower, record, to_place), ep, box, tower


def first_move_trial(trial: Trial, settings: Settings) -> dict:
    """Carry the stack's top box to another tower and set it down on the floor there."""
    return _place_after_carry(*_stack_carry(trial, settings, to_place=True))


def floor_move_trial(trial: Trial, settings: Settings) -> dict:
    """Carry a large box from the floor at one tower to the floor at another."""
    return _place_after_carry(*_floor_carry(trial, settings, to_place=True))


def _place_after_carry(record: dict, ep: Episode, box: str, tower) -> dict:
    """Set ``box`` down on the floor at ``tower`` if the carry arrived holding it."""
    carry = record["goto"]
    held = bool(carry) and carry["status"] == "success" and carry["truth"]["box_held"]
    record["place"] = run_place(ep, box, tower, 0.0) if held and not ep.fallen() else None
    return record


def floor_carry_instance(trial: Trial, settings: Settings):
    """A Hanoi box on the floor at the start tower, the robot at its standoff; the tower
    it is carried to; the draw."""
    from hanoi_tamp.world.instance import SAMPLING

    rng = trial_rng(trial)
    heavy = trial.scenario == "carry-floor-heavy"
    large = SAMPLING.size_bins["large"] if trial.scenario == "floor-move" else None
    draw = draw_floor_pickup(rng, HEAVY_MASS if heavy else None, large)
    instance = single_box_instance(trial, settings, draw)
    name = str(rng.choice([t.name for t in instance.towers if t.name != instance.start_tower]))
    return instance, name, draw


def carry_floor_trial(trial: Trial, settings: Settings) -> dict:
    """Pick a Hanoi box up off the floor and carry it to another (empty) tower."""
    return _floor_carry(trial, settings)[0]


def _floor_carry(trial: Trial, settings: Settings, to_place: bool = False):
    """Scenario 6's carry: its record, the episode, the box and the target tower."""
    instance, name, draw = floor_carry_instance(trial, settings)
    ep = Episode(instance, settings.contact_solver)
    box = instance.boxes[0].name
    tower = instance.tower(name)
    record: dict = {"draw": asdict(draw), "tower": name, "box_centre_height": draw.size[2] / 2}
    return pickup_and_carry(ep, box, tower, record, to_place), ep, box, tower


def pickup_and_carry(ep: Episode, box: str, tower, record: dict, to_place: bool = False) -> dict:
    """Pick ``box`` up, hold it, carry it to ``tower``'s standoff (``to_place``: the one for
    setting it down on the floor there, as the executor grounds it); the runs into
    ``record``."""
    from skills.goto import GoToWithBox, GoToWithBoxParams
    from skills.standoff import standoff_pose

    pickup, run = run_pickup(ep, box, HOLD_AFTER)
    record["pickup"] = run
    if run["status"] != "success" or ep.fallen():
        record["goto"] = None
        return record
    ep.session.held_box = box
    here = ep.obs.base_pose[:2]
    grasp = pickup.grasp
    size = next(b.size for b in ep.instance.boxes if b.name == box) if to_place else EMPTY_TOWER_BOX
    xy = (tower.x, tower.y)
    target = standoff_pose(xy, tower.yaw, size, here, floor=to_place, placing=to_place)
    since = ep.obs.time
    params = GoToWithBoxParams(target, box, grasp.width, grasp.depth)
    run = run_arrival(ep, GoToWithBox(), params, target, held=box)
    still_held = ep.support(box).kind == "held"
    run["truth"]["box_held"] = still_held
    # A box that turned in the grip on the way lands on an edge when set down and tips.
    run["truth"]["tilt_deg"] = math.degrees(ep.tilt(box))
    if not still_held:
        run["truth"]["success"] = False
        run["truth"]["failed"].append("box_held")
    run["events"] = ep.events(since)
    run["dropped"] = not still_held or any(e["kind"] == "drop" for e in run["events"])
    run["collision"] = bool(run["collided_with"])
    record["target"] = list(target)
    record["goto"] = run
    return record


TRIALS = {
    "pickup-place": pickup_place_trial,
    "pickup-floor": pickup_place_trial,
    "goto": goto_trial,
    "goto-with-box": goto_with_box_trial,
    "carry-middle": goto_with_box_trial,
    "carry-floor": carry_floor_trial,
    "carry-floor-heavy": carry_floor_trial,
    "first-move": first_move_trial,
    "floor-move": floor_move_trial,
}


def run_trial(trial: Trial, settings: Settings) -> dict:
    """One trial as a JSON-ready record; an exception becomes an ``error`` record."""
    return trials.run_trial(TRIALS[trial.scenario], trial, settings)


# --- summaries ----------------------------------------------------------------------------
def _reason(run: dict) -> str:
    """A short failure reason: the skill's (numbers stripped) or the ground-truth check."""
    if run["status"] != "success":
        text = run["reason"] or run["status"]
        head = text.split(":")[0] if text.startswith(("target unreachable", "approach")) else text
        return re.sub(r"-?\d+(\.\d+)?", "#", head)
    return "ground truth: " + ", ".join(run["truth"]["failed"])


def summarize_skill(runs: list[dict], extra=None) -> dict:
    """Success by both definitions, disagreements, reasons, forces, CoM, durations."""
    n = len(runs)
    skill_ok = [r["status"] == "success" for r in runs]
    truth_ok = [bool(r["truth"]["success"]) for r in runs]
    both = sum(a and b for a, b in zip(skill_ok, truth_ok, strict=True))
    reasons = Counter(
        _reason(r) for r, a, b in zip(runs, skill_ok, truth_ok, strict=True) if not (a and b)
    )
    out = {
        "runs": n,
        "success": rate(both, n),
        "success_skill": rate(sum(skill_ok), n),
        "success_truth": rate(sum(truth_ok), n),
        "skill_yes_truth_no": sum(a and not b for a, b in zip(skill_ok, truth_ok, strict=True)),
        "skill_no_truth_yes": sum(b and not a for a, b in zip(skill_ok, truth_ok, strict=True)),
        "falls": sum(any(e["kind"] == "fall" for e in r["events"]) for r in runs),
        "failure_reasons": dict(reasons.most_common()),
        "duration_s": trials.stats([r["duration"] for r in runs]),
        "duration_success_s": trials.stats(
            [r["duration"] for r, a, b in zip(runs, skill_ok, truth_ok, strict=True) if a and b]
        ),
        "foot_force_mean_n": trials.stats([(r["foot_force"] or {}).get("mean") for r in runs]),
        "foot_force_std_n": trials.stats([(r["foot_force"] or {}).get("std") for r in runs]),
        "foot_left_share": trials.stats([(r["foot_force"] or {}).get("left_share") for r in runs]),
        "com_error_mean_cm": trials.stats(
            [100 * r["com_error"]["mean"] for r in runs if r["com_error"]]
        ),
        "com_offset_mean_cm": trials.stats(
            [100 * r["com_offset"]["mean"] for r in runs if r["com_offset"]]
        ),
        "com_offset_max_cm": trials.stats(
            [100 * r["com_offset"]["max"] for r in runs if r["com_offset"]]
        ),
        # older records lack it
        "grip_sink_cm_s": trials.stats(
            [100 * r["grip_sink"] for r in runs if r.get("grip_sink") is not None]
        ),
    }
    if extra:
        out.update(extra(runs))
    return out


def _place_extra(runs: list[dict]) -> dict:
    rest = [r["truth"] for r in runs if r["truth"].get("resting_upright")]
    return {
        "resting_upright": len(rest),
        "position_error_cm": trials.stats([t["position_error_cm"] for t in rest]),
        # signed, along the robot's heading (< 0: short of the target); older records lack it
        "along_error_cm": trials.stats([t.get("along_error_cm") for t in rest]),
        "yaw_error_deg": trials.stats([t["yaw_error_deg"] for t in rest]),
        "height_error_cm": trials.stats([t["height_error_cm"] for t in rest]),
    }


def _goto_extra(runs: list[dict]) -> dict:
    done = [r for r in runs if "no_fall" not in r["truth"]["failed"]]
    within = sum(not r["truth"]["failed"] for r in runs)
    return {
        "within_tolerance": rate(within, len(runs)),
        "tolerance_cm": runs[0]["truth"]["tolerance_cm"] if runs else None,
        "tolerance_deg": runs[0]["truth"]["tolerance_deg"] if runs else None,
        "position_error_cm": trials.stats([r["truth"]["position_error_cm"] for r in done]),
        "yaw_error_deg": trials.stats([r["truth"]["yaw_error_deg"] for r in done]),
        "collision_trials": sum(bool(r["collision"]) for r in runs),
        "dropped": sum(bool(r.get("dropped")) for r in runs),
    }


def summarize_setting(scenario: str, records: list[dict]) -> dict:
    valid = [r for r in records if not r.get("error")]
    out: dict = {"trials": len(records), "errors": len(records) - len(valid)}
    if scenario in PICK_SCENARIOS:
        for group, chosen in (("all", valid), ("low", [r for r in valid if r["low"]])):
            picks = [r["pickup"] for r in chosen]
            places = [r["place"] for r in chosen if r.get("place")]
            pick = summarize_skill(picks)
            place = summarize_skill(places, _place_extra)
            end_to_end = sum(
                r["pickup"]["truth"]["success"]
                and r["pickup"]["status"] == "success"
                and bool(r.get("place"))
                and r["place"]["status"] == "success"
                and r["place"]["truth"]["success"]
                for r in chosen
            )
            place["success_of_trials"] = rate(end_to_end, len(chosen))
            out[group] = {"trials": len(chosen), "pickup": pick, "place": place}
        reach = [r for r in valid if r["pickup"]["reason"].startswith("target unreachable")]
        out["unreachable"] = len(reach)
    elif scenario == "goto":
        out["goto"] = summarize_skill([r["goto"] for r in valid], _goto_extra)
    else:
        out["pickup"] = summarize_skill([r["pickup"] for r in valid])
        out["goto_with_box"] = summarize_skill(
            [r["goto"] for r in valid if r.get("goto")], _goto_extra
        )
        if scenario in MOVE_SCENARIOS:
            places = [r["place"] for r in valid if r.get("place")]
            out["place"] = summarize_skill(places, _place_extra)
    return out


def summarize(records: list[dict]) -> dict:
    summary: dict = {}
    for scenario in SCENARIOS:
        mine = [r for r in records if r["scenario"] == scenario]
        if not mine:
            continue
        summary[scenario] = {
            setting: summarize_setting(scenario, [r for r in mine if r["setting"] == setting])
            for setting in ("nominal", "dr")
            if any(r["setting"] == setting for r in mine)
        }
    return summary


def _pct(value) -> str:
    return "-" if value is None else f"{100 * value:.1f}%"


def _mean(stats, digits: int = 1) -> str:
    return "-" if not stats else f"{stats['mean']:.{digits}f}"


def _place_errors(place: dict) -> str:
    if not place["runs"]:
        return ""
    return f"{_mean(place['position_error_cm'])} cm, {_mean(place['yaw_error_deg'])}°"


def tables(summary: dict) -> list[Table]:
    rows = []

    def row(name: str, setting: str, s: dict, extra: str = "") -> None:
        top = "; ".join(f"{k} ×{v}" for k, v in list(s["failure_reasons"].items())[:3])
        rows.append(
            (
                name,
                setting,
                str(s["runs"]),
                _pct(s["success"]),
                f"{_pct(s['success_skill'])} / {_pct(s['success_truth'])}",
                _mean(s["duration_s"]),
                extra,
                top,
            )
        )

    for scenario, settings in summary.items():
        for setting, s in settings.items():
            if scenario in PICK_SCENARIOS:
                groups = ("all", "low") if scenario == "pickup-place" else ("all",)
                for group in groups:
                    g = s[group]
                    label = group if scenario == "pickup-place" else "Hanoi box on the floor"
                    row(f"pickup ({label})", setting, g["pickup"])
                    row(f"place ({label})", setting, g["place"], _place_errors(g["place"]))
            elif scenario == "goto":
                g = s["goto"]
                extra = (
                    f"{_mean(g['position_error_cm'])} cm, {_mean(g['yaw_error_deg'])}°, "
                    f"coll {g['collision_trials']}"
                )
                row("goto", setting, g, extra)
            else:
                top = {
                    "carry-middle": "b2 on b3",
                    "carry-floor": "on the floor",
                    "carry-floor-heavy": "on the floor, 2.5-3 kg",
                    "floor-move": "large box on the floor",
                }.get(scenario, "b1 on stack")
                row(f"pickup ({top})", setting, s["pickup"])
                g = s["goto_with_box"]
                extra = (
                    f"{_mean(g['position_error_cm'])} cm, {_mean(g['yaw_error_deg'])}°, "
                    f"coll {g['collision_trials']}, drop {g['dropped']}"
                )
                row("goto-with-box", setting, g, extra)
                if "place" in s:
                    row("place (on the floor)", setting, s["place"], _place_errors(s["place"]))
    table = Table(title="skill benchmark (success: skill and ground truth agree)")
    for column in (
        "skill",
        "setting",
        "runs",
        "success",
        "skill / truth",
        "time s",
        "errors",
        "top failures",
    ):
        table.add_column(column)
    for r in rows:
        table.add_row(*r)
    return [table]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    trials.add_trial_arguments(
        parser,
        SCENARIOS,
        trials_help="trials per scenario and setting (1000; --quick 2)",
        dr_default="on",
        quick_help="CI-sized: 2 trials each",
    )
    parser.add_argument("--seed", type=int, default=0, help="base seed: trial i uses seed + i")
    parser.add_argument("--robot", default="g1", help=argparse.SUPPRESS)
    parser.add_argument(
        "--contact-solver",
        default=DEFAULT_CONTACT_SOLVER,
        choices=tuple(CONTACT_SOLVERS),
        help="the physics' hold on boxes (see docs/world.md)",
    )
    trials.add_output_arguments(parser, "skill_bench")
    args = parser.parse_args(argv)
    options = trials.resolve_options(parser, args, "skill_bench", SCENARIOS, full_trials=1000)
    if args.seed < 0:
        parser.error("--seed must be a non-negative integer")
    settings = Settings(robot=args.robot, contact_solver=args.contact_solver)
    n_trials = options.trials

    # Before the run: files edited while it runs were not what the workers loaded.
    header = trials.provenance("skills", "benchmarks.skill_bench", argv, git=True)
    console = Console(width=max(Console().width, 140))
    run = trials.run_resumable(
        make_trials(options.scenarios, n_trials, options.dr_settings, args.seed),
        settings,
        options.out_dir,
        args.workers,
        run_trial,
        console,
    )
    summary = summarize(run.records)
    result = {
        **header,
        "settings": asdict(settings)
        | {
            "trials": n_trials,
            "dr": args.dr,
            "scenarios": options.scenarios,
            "workers": args.workers,
            "seeds": f"{args.seed}..{args.seed + n_trials - 1} (trial i: seed {args.seed} + i)",
        },
        "ranges": {
            "box_edge_m": BOX_RANGES["edge_m"],
            "box_edge_note": "published skill-training ranges, edges restricted to what fits "
            "between the G1's hands (0.20-0.40 m)",
            "box_mass_kg": BOX_RANGES["mass_kg"],
            "box_friction": BOX_RANGES["friction"],
            "support_height_m": SUPPORT_RANGE,
            "floor_share": FLOOR_SHARE,
            "yaw_offset_deg": math.degrees(YAW_OFFSET),
            "low_support_m": LOW_SUPPORT,
        },
        "definitions": {
            "success": "the skill reported success and the ground-truth check passed",
            "pickup_truth": f"after {HOLD_AFTER_PICKUP:g} s holding: no fall, box centre "
            f"> {100 * LIFTED:g} cm above its start, touching only the robot",
            "place_truth": f"after {HOLD_AFTER:g} s standing: no fall, box resting on its "
            f"support (platform or floor) untouched, tilt < {math.degrees(UPRIGHT):g}°, "
            f"planar error <= {100 * PLACE_POSITION_TOLERANCE:g} cm, height error <= "
            f"{100 * PLACE_HEIGHT_TOLERANCE:g} cm",
            "goto_truth": "after 1 s standing: no fall, true pelvis pose within the skill's "
            "stated tolerance of the target (GoTo 5 cm / 4°, carrying 6 cm / 4°); "
            "goto-with-box also needs the box still held",
            "position_error": "Place: planar distance of the resting box's centre from the "
            "tower; GoTo: of the pelvis from the target (true poses), over runs that did "
            "not fall (Place: over boxes resting upright)",
            "yaw_error": "Place: box yaw to the tower's, mod 90°; GoTo: pelvis yaw to target",
            "foot_force": "normal force under each foot (backend.foot_forces()) every 20 ms "
            "over the skill; mean/std pooled over both feet",
            "com_error": "controller's planar measured-vs-planned CoM error (diagnostics), "
            "mean over the skill",
            "com_offset": "ground truth: planar distance from the robot's CoM (plus the "
            "held box) to the midpoint of the foot frames, over double-support ticks",
            "grip_sink": "ground truth: how fast a held box slides down in the grip, minus "
            "the slope of its centre's height above the mean hand point, fitted from 3 s "
            "into the hold on (skills given a held box: GoTo-with-box, Place)",
            "collision": "any contact between a robot geom (or the held box) and another "
            "box's geom after a skill tick",
        },
        **run.report(),
        "summary": summary,
    }
    trials.write_result(options.out, result, console, tables(summary), run.log)
    return 0


if __name__ == "__main__":
    sys.exit(main())
