"""GoTo and GoTo-with-box: walk to an SE(2) target from the robot's own pose estimate.

The route keeps a clearance from every perceived stack (:mod:`skills.routing`).
The walk is a sequence of moves the controller does well: turn in place to face
the next waypoint, walk forward with heading correction, turn in place to the
final yaw, then fine steps (slow, any direction) until the pose is inside the
tolerance, stand, settle, and check again.  Near a stack the robot first steps
straight back from it, so it never turns with a box or an arm over a stack.

The target may be tied to a perceived box (``anchor``, the top of the stack
the robot walks to): while that box is in view, the target follows it, so what
is fixed is the pose relative to the stack, not to the believed world, and the
pose estimate's drift drops out (a box in view carries only its tag noise).

GoTo-with-box is the same with an arm directive that keeps the box squeezed at
chest height, lower speeds, and a failure as soon as the hands lose the box.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from skills.base import Observation, Obstacle, Skill, wrap_angle, wrap_quarter
from skills.body import G1_BODY, BodyGeometry
from skills.grip import (
    GripConfig,
    LossDetector,
    carry_forward,
    carry_height,
    hand_separation,
    held_lift,
    held_palm_pitch,
    hold_hands,
    measured_hand_z,
    palms_for,
)
from skills.reach import HandServo
from skills.routing import escape, plan_route, route_blocking, route_clearance
from wbc.directive import Directive

Pose = tuple[float, float, float]


@dataclass(frozen=True)
class GoToConfig:
    """Speeds (m/s, rad/s), tolerances (m, rad) and timings (s) of GoTo; defaults for the G1."""

    max_speed: float = (
        0.18  # m/s on open floor (measured, 2 m walks after a turn: 0.35 fell 3/3, 0.15 1/3)
    )
    max_turn_rate: float = 0.6  # in-place turn
    fine_speed: float = 0.10  # fine positioning steps, any direction
    back_speed: float = 0.12  # stepping back from a stack
    heading_gain: float = 1.0  # yaw rate per rad of heading error while walking
    walk_turn_rate: float = 0.0  # yaw rate while walking: none (measured: ±0.05-0.1 rad/s
    # corrections from the noisy pose estimate made the G1 fall within 4 s; heading errors
    # beyond turn_first are turned out in place instead)
    accel: float = 0.4  # m/s^2: speed commands ramp, the gait does not like jumps
    yaw_accel: float = 1.5  # rad/s^2
    turn_first: float = 0.35  # rad; larger heading errors are turned out in place before walking
    # rad; a turn in place, once begun, goes on until the heading error is this small (it
    # stopped at turn_first, the walk drifted up to 0.35 rad off its line: traced, Hanoi DR
    # seed 1017, it reached a stack 16 cm to the side and its sideways fine steps pushed
    # the bottom box with a knee until the stack fell)
    turn_done: float = 0.06
    # m; a target at a stack (inside its inflated disc) is walked to last along its own
    # heading from this far out, so what fine steps make up is short of the stack, not
    # beside it (0: no lead-in)
    lead_in: float = 0.35
    lead_in_from: float = 0.8  # m; targets nearer than this (a Pickup's approach) take none
    waypoint_radius: float = 0.15  # m; an intermediate waypoint counts as passed
    fine_radius: float = 0.25  # m; closer than this to the target: turn to yaw, fine steps
    tolerance_pos: float = 0.05  # m; arrival tolerance (3 cm did not converge: steps are coarser)
    tolerance_yaw: float = math.radians(4.0)
    settle_time: float = 0.8  # s of standing settled before the arrival is checked
    start_hold: float = 1.5  # s of standing settled (the controller says) before the first step
    start_hold_max: float = 6.0  # s; the first step comes by then, settled or not
    max_fine_tries: int = 6
    forward_undershoot: float = 0.7  # share of a forward fine correction commanded
    fine_min_time: float = 1.0  # s; a fine correction lasts at least this (two steps)
    clearance: float = 0.15  # m between the robot's footprint and any stack
    timeout_per_m: float = 12.0  # s of timeout per metre of route, plus timeout_base
    timeout_base: float = 25.0
    anchor_gain: float = 0.2  # share of an anchor detection's correction taken per update
    anchor_max_age: float = 0.15  # s; older detections of the anchor are not followed
    # m; a detection of the anchor that would move the target further than this is not
    # followed: the box has moved, not the pose estimate (a few cm).  Traced (recovery
    # bench, knock, seed 1016): the walk to l2 was tied to b1 on top of it, b1 had been
    # knocked 0.8 m off onto the floor, the target went with it and the G1 walked onto it
    anchor_max_jump: float = 0.25
    # m a perceived stack or box must have moved (or grown) since the route was planned for
    # the walk to check whether it is now in the way, and route round it if so (a box
    # knocked off a tower lay on the floor across the next walk, which went on straight
    # and the G1 fell over it: recovery bench, knock, seeds 1016 and 1017)
    reroute_shift: float = 0.15


@dataclass(frozen=True)
class GoToParams:
    target: Pose  # (x, y, yaw) in the world, m and rad
    anchor: str | None = None  # a perceived box the target is fixed to (see the module doc)


@dataclass(frozen=True)
class GoToWithBoxParams:
    target: Pose
    box: str  # the held box (for the record; its size comes from the grip)
    box_width: float = 0.30  # m, the box's extent between the hands
    box_depth: float = 0.30  # m, its extent along the robot's heading
    anchor: str | None = None


CARRY_CONFIG = GoToConfig(
    max_speed=0.18,
    max_turn_rate=0.45,
    fine_speed=0.08,
    back_speed=0.10,
    tolerance_pos=0.06,
    walk_turn_rate=0.1,
)


# The short walks Pickup makes to square up to a box it sees: fine steps to 3 cm.
APPROACH_CONFIG = GoToConfig(tolerance_pos=0.03)

# Place's short walks with the box to bring the hands into range of the target: carry
# speeds, fine steps to 3 cm.  With the carry's 6 cm tolerance an approach meant to close
# 7 cm stopped after 1.3 cm, and Place gave up "still out of the hands' range" (skill
# bench floor-move, nominal seed 7; 8 of the failed skills over Hanoi seeds 1020-1050).
CARRY_APPROACH_CONFIG = replace(CARRY_CONFIG, tolerance_pos=0.03)


# m kept between the pelvis and any other stack's disc while stepping out of a stack (the
# feet reach 0.13 m ahead of the pelvis, 0.06 m behind and about 0.15 m to the side)
BACK_OFF_KEEP = 0.20
BACK_OFF_TIME = 8.0  # s; a back-off ends by then, out or not
ESCAPE_MARGIN = 0.10  # m beyond a stack's inflated disc the back-off ends (then the
# route planner counts the disc as in the way, not as being left)
# m beyond the footprint a back-off that cannot go backwards all the way out ends: far
# enough to turn in place, and the route planner leaves the rest of the disc (traced,
# Hanoi seed 1014 at 3863fbe: another tower 0.52 m behind, the way out of the full disc
# was 8 s of sideways steps, and the G1 fell stepping sideways)
TURN_MARGIN = 0.05
# m beyond a stack's disc within which the pelvis crowds it (a standoff is 0.09-0.16 m
# beyond the disc: toes 8 cm short of the box), and how far beyond it a back-off ends
CROWD_MARGIN = 0.06
CROWD_CLEAR = 0.12
LEAD_IN_RADIUS = 0.08  # m; the lead-in counts as passed this close (the last leg is straight)
LEAD_IN_LINE = 0.1  # a robot within this slope of the target's line needs no lead-in
LIFT_TIME = 2.0  # s over which a carry raises the box to its height over a tall stack


@dataclass
class _Leg:
    """What the walk is doing now."""

    phase: str  # "hold", "back off", "waypoint", "final turn", "fine", "settle"
    since: float = 0.0
    tries: int = 0
    waypoints: list[tuple[float, float]] = field(default_factory=list)
    command: tuple[float, float, float] | None = None  # a fine correction's fixed velocity
    until: float = 0.0  # when that correction ends
    turning: bool = False  # turning in place to face the next waypoint


class GoTo(Skill):
    """Walk to ``params.target``; ends standing within the tolerance, or fails with a reason."""

    name = "goto"

    def __init__(self, config: GoToConfig | None = None, body: BodyGeometry = G1_BODY):
        super().__init__()
        self.config = config or GoToConfig()
        self.body = body
        self.target: Pose = (0.0, 0.0, 0.0)
        self.leg = _Leg("waypoint")
        self.timeout = math.inf
        self.footprint = body.footprint_radius
        self.final_error: tuple[float, float] = (math.inf, math.inf)
        self.command = np.zeros(3)  # the ramped velocity command
        self._last_command_time = 0.0
        self.anchor: str | None = None
        self._anchor_offset: np.ndarray | None = None  # target in the anchor box's frame
        self._anchor_seen = -math.inf  # time of the last anchor detection followed
        self._anchor_yaw = 0.0  # the anchor's yaw last followed, unwrapped mod 90 degrees
        self._escape = (math.pi, 0.0)  # back off: (angle to the heading, distance)
        self._escape_from = (0.0, 0.0)
        self._lead_point: tuple[float, float] | None = None  # the current route's lead-in
        # the obstacles the current route was planned round: name -> (x, y, radius)
        self._routed_round: dict[str, tuple[float, float, float]] = {}
        self.reroutes = 0  # routes planned again for an obstacle seen in the way

    # --- what GoTo-with-box changes ---------------------------------------
    def arms(self, obs: Observation) -> dict:
        """Directive fields for the arms (none: the controller's nominal posture)."""
        return {}

    def check_hold(self, obs: Observation) -> str | None:
        """A failure reason if the walk must stop (GoTo-with-box: the box was lost)."""
        return None

    # --- the skill ------------------------------------------------------------
    def _start(self, obs: Observation, params: GoToParams) -> None:
        self.target = tuple(float(v) for v in params.target)
        self.anchor = params.anchor
        self._anchor_offset = None  # tied at the anchor's first sighting (now, if in memory)
        self._anchor_seen = -math.inf
        if self.anchor in obs.boxes:
            box = obs.boxes[self.anchor]
            self._tie_anchor(box)
            self._anchor_seen = obs.time - box.age
        self.command = np.zeros(3)
        self._last_command_time = obs.time
        x, y, _ = obs.base_pose
        # A target within fine-step range needs no way out of a stack first (traced, Hanoi
        # seed 1012: Pickup's 2 cm approach at a stack 0.56 m from another tower's box
        # counted as leaving that tower; the back-off and the route round took the knee
        # into the stack, its top box fell off and the G1 fell stepping on it).
        # Not when the target faces away, though: a turn in place beside the stack just
        # picked from is what the back-off is for (traced, Hanoi seed 1016 at 51d8640: the
        # next tower's standoff 0.22 m away, facing back, the G1 turned 140 deg with the
        # box at the stack's standoff and fell).
        near = (
            math.dist((x, y), self.target[:2]) < self.config.fine_radius
            and abs(wrap_angle(self.target[2] - obs.base_pose[2])) < self.config.turn_first
        )
        leaving = [] if near else self.stacks_left(obs.base_pose, obs.obstacles)
        crowding = [] if leaving else self._stacks_crowding(obs)
        self.first_phase = "back off" if leaving or crowding else "waypoint"
        # The way out of the stacks the robot stands in, clear of any stack behind it
        # (traced, Hanoi seed 1010: stepping straight back from one tower, the heels met
        # the box on the floor of the next one, 0.9 m away, and the G1 fell over it).
        if leaving:
            self._escape = self.way_out(obs.base_pose, leaving, obs.obstacles)
        elif crowding:
            self._escape = escape(
                obs.base_pose, crowding, obs.obstacles, CROWD_CLEAR, BACK_OFF_KEEP
            )
        else:
            self._escape = (math.pi, 0.0)
        self._escape_from = (x, y)
        self.leg = _Leg("hold", since=obs.time)
        self._plan_walk(obs)

    def _plan_walk(self, obs: Observation) -> None:
        """Route from where the robot is; the timeout counts from now, by the route's length
        (traced, Hanoi DR seed 1014: the route planned again after a back-off was 5.5 m, the
        timeout still the 1 m route's from the standoff, and the walk timed out halfway)."""
        here = tuple(obs.base_pose[:2])
        waypoints = self.route(obs.base_pose, obs.obstacles)
        self.leg.waypoints = waypoints
        length = sum(math.dist(a, b) for a, b in zip([here, *waypoints], waypoints, strict=False))
        self.timeout = (
            self.elapsed(obs) + self.config.timeout_base + self.config.timeout_per_m * length
        )
        self.route_clearance = route_clearance(here, waypoints, obs.obstacles)
        self._routed_round = {o.name: (o.x, o.y, o.radius) for o in obs.obstacles}

    def _new_in_the_way(self, obs: Observation) -> Obstacle | None:
        """An obstacle the route was not planned round (new, moved or grown since) that
        now stands in the way of what is left of it."""
        shift = self.config.reroute_shift

        def unplanned(o: Obstacle) -> bool:
            known = self._routed_round.get(o.name)
            return (
                known is None
                or math.dist((o.x, o.y), known[:2]) > shift
                or o.radius > known[2] + shift
            )

        new = [o for o in obs.obstacles if unplanned(o)]
        if not new:
            return None
        return route_blocking(tuple(obs.base_pose[:2]), self.leg.waypoints, new, self.inflation)

    @property
    def phase_label(self) -> str:
        return self.leg.phase

    @property
    def inflation(self) -> float:
        """How far from a stack's disc the pelvis keeps: the robot's footprint and clearance."""
        return self.footprint + self.config.clearance

    def stacks_left(self, pose: Pose, obstacles: Sequence[Obstacle]) -> list[Obstacle]:
        """The stacks whose inflated discs hold the robot at ``pose`` and that the target
        is beyond (it backs out of them first)."""
        x, y, _ = pose
        margin = self.inflation
        return [
            o
            for o in obstacles
            if math.dist((x, y), (o.x, o.y)) < o.radius + margin
            and math.dist(self.target[:2], (o.x, o.y)) > math.dist((x, y), (o.x, o.y))
        ]

    def way_out(
        self, pose: Pose, leaving: Sequence[Obstacle], obstacles: Sequence[Obstacle]
    ) -> tuple[float, float]:
        """The back-off out of the ``leaving`` stacks: (angle to the heading, distance)."""
        return escape(
            pose,
            leaving,
            obstacles,
            self.inflation + ESCAPE_MARGIN,
            BACK_OFF_KEEP,
            turn_inflation=self.footprint + TURN_MARGIN,
        )

    def route(self, pose: Pose, obstacles: Sequence[Obstacle]) -> list[tuple[float, float]]:
        """Waypoints from ``pose`` to the target, through its lead-in if it has one."""
        here = tuple(pose[:2])
        self._lead_point = self._lead_in(pose, obstacles)
        if self._lead_point is None:
            return plan_route(here, self.target[:2], obstacles, self.inflation)
        route = plan_route(here, self._lead_point, obstacles, self.inflation)
        return [*route, self.target[:2]]

    def _lead_in(self, pose: Pose, obstacles: Sequence[Obstacle]) -> tuple[float, float] | None:
        """The point ``lead_in`` behind a target at a stack, unless the robot is near the
        target, already behind it on its line, or the point is crowded by another stack."""
        lead = self.config.lead_in
        x, y, _ = pose
        tx, ty, tyaw = self.target
        c, s = math.cos(tyaw), math.sin(tyaw)
        along, across = c * (x - tx) + s * (y - ty), -s * (x - tx) + c * (y - ty)
        at_stack = any(
            math.dist((tx, ty), (o.x, o.y)) < o.radius + self.inflation for o in obstacles
        )
        if lead <= 0.0 or not at_stack or math.hypot(along, across) < self.config.lead_in_from:
            return None
        if along < -lead and abs(across) < LEAD_IN_LINE * -along:
            return None
        point = (tx - lead * c, ty - lead * s)
        if any(math.dist(point, (o.x, o.y)) < o.radius + self.footprint for o in obstacles):
            return None
        return point

    def _stacks_crowding(self, obs: Observation) -> list:
        """The stacks closer to the pelvis than any standoff: a box against the shins.

        Traced (Hanoi seed 1001): a box dropped in a carry lay against the left knee; the
        next GoTo's target was that box's standoff, so no stack counted as left, and the
        G1 turned in place with the box at its knee and fell."""
        x, y, _ = obs.base_pose
        return [o for o in obs.obstacles if math.dist((x, y), (o.x, o.y)) < o.radius + CROWD_MARGIN]

    def _tie_anchor(self, box) -> None:
        """Fix the target in the frame of the anchor ``box`` as it is perceived now."""
        self._anchor_yaw = box.yaw
        self._anchor_offset = _relative(self.target, (box.pos[0], box.pos[1], box.yaw))

    def _follow_anchor(self, obs: Observation) -> None:
        """Move the target with a fresh detection of the anchor box (low-pass filtered)."""
        box = obs.boxes.get(self.anchor) if self.anchor else None
        if box is None or not box.visible:
            return
        seen = obs.time - box.age
        if box.age > self.config.anchor_max_age or seen <= self._anchor_seen:
            return
        self._anchor_seen = seen
        if self._anchor_offset is None:  # first seen on the way: tie the target to it now
            self._tie_anchor(box)
            return
        # A box looks the same turned by a quarter: its yaw is followed from the last one,
        # mod 90 degrees (traced, Hanoi seed 1001 at f29062a: a box knocked over and rolled
        # read 45, 164, -146, -51 degrees in 3 s, and the target swung round the stack
        # with each reading, the robot turning after it and kicking the box again)
        yaw = self._anchor_yaw + wrap_quarter(box.yaw - self._anchor_yaw)
        wanted = _compose((box.pos[0], box.pos[1], yaw), self._anchor_offset)
        gain = self.config.anchor_gain
        old = np.asarray(self.target)
        delta = np.array(wanted) - old
        delta[2] = wrap_angle(delta[2])
        if math.hypot(delta[0], delta[1]) > self.config.anchor_max_jump:
            return
        self._anchor_yaw = yaw
        new = old + gain * delta
        self.target = (float(new[0]), float(new[1]), wrap_angle(float(new[2])))
        if self.leg.waypoints:
            self.leg.waypoints[-1] = self.target[:2]

    def _step(self, obs: Observation) -> Directive:
        cfg = self.config
        self._follow_anchor(obs)
        reason = self.check_hold(obs)
        if reason:
            self.fail(reason)
            return self.hold_directive(obs)
        if self.elapsed(obs) > self.timeout:
            ex, ey = self.error(obs)
            self.fail(f"timeout after {self.elapsed(obs):.0f} s, {ex * 100:.0f} cm from the target")
            return self.hold_directive(obs)
        x, y, yaw = obs.base_pose
        leg = self.leg
        if leg.phase == "hold":
            # Stand a moment first: a walk begun while the feet are still coming together
            # after the last skill's stop starts too fast (measured: the G1 fell 4 s into a
            # walk begun 0.8 s after a stop, not 2.8 s after).
            settled = self.settledness.held(obs) >= cfg.start_hold
            if settled or obs.time - leg.since >= cfg.start_hold_max:
                self._enter(self.first_phase, obs)
            return self._stand(obs)
        if leg.phase == "back off":
            angle, distance = self._escape
            moved = math.dist((x, y), self._escape_from)
            if moved >= distance or obs.time - leg.since > BACK_OFF_TIME:
                # Out of the stack's disc, the route is planned again: from inside it, the
                # disc did not count as in the way (traced, Hanoi: the straight route from
                # there passed over the edge of the box just placed, and the G1 fell on it).
                self._enter("waypoint", obs)
                self._plan_walk(obs)
            speed = cfg.back_speed
            return self._walk(obs, (speed * math.cos(angle), speed * math.sin(angle), 0.0))
        if leg.phase == "waypoint":
            if self._new_in_the_way(obs) is not None:
                self.reroutes += 1
                self._plan_walk(obs)
            gx, gy = leg.waypoints[0]
            distance = math.hypot(gx - x, gy - y)
            last = len(leg.waypoints) == 1
            passed = LEAD_IN_RADIUS if (gx, gy) == self._lead_point else cfg.waypoint_radius
            if last and distance < cfg.fine_radius:
                self._enter("final turn", obs)
            elif not last and distance < passed:
                leg.waypoints.pop(0)
            heading_error = wrap_angle(math.atan2(gy - y, gx - x) - yaw)
            if abs(heading_error) > cfg.turn_first:
                leg.turning = True
            elif abs(heading_error) < cfg.turn_done:
                leg.turning = False
            if leg.turning:
                return self._walk(obs, (0.0, 0.0, _clip(2.0 * heading_error, cfg.max_turn_rate)))
            speed = min(cfg.max_speed, 0.6 * distance + 0.05) * math.cos(heading_error)
            return self._walk(
                obs, (speed, 0.0, _clip(cfg.heading_gain * heading_error, cfg.walk_turn_rate))
            )
        if leg.phase == "final turn":
            yaw_error = wrap_angle(self.target[2] - yaw)
            if abs(yaw_error) < 2 * cfg.tolerance_yaw:
                self._enter("fine", obs)
            return self._walk(obs, (0.0, 0.0, _clip(2.0 * yaw_error, cfg.max_turn_rate)))
        if leg.phase == "fine":
            # One open-loop correction: walk the remaining offset at a constant slow
            # velocity, then stand and measure again (feedback while stepping at a few
            # cm/s makes the command flip between steps, which the gait handles badly).
            if leg.command is None:
                local = obs.to_base((*self.target[:2], 0.0))
                distance = math.hypot(local[0], local[1])
                yaw_error = wrap_angle(self.target[2] - yaw)
                if distance < 0.6 * cfg.tolerance_pos and abs(yaw_error) < cfg.tolerance_yaw:
                    self._enter("settle", obs)
                    return self._stand(obs)
                duration = max(cfg.fine_min_time, distance / cfg.fine_speed, abs(yaw_error) / 0.2)
                # Forward corrections aim short: stopping adds a little travel, and the
                # target is usually in front of a stack.
                forward = local[0] * (cfg.forward_undershoot if local[0] > 0 else 1.0)
                leg.command = (forward / duration, local[1] / duration, yaw_error / duration)
                leg.until = obs.time + duration
            if obs.time >= leg.until:
                self._enter("settle", obs)
                return self._stand(obs)
            return self._walk(obs, leg.command)
        # settle: stand still until the controller says the robot has settled, then check
        # (a fine correction begun while the last one's stop was still being caught
        # starts from a moving DCM)
        settled = self.settledness.held(obs) >= cfg.settle_time
        if not settled and obs.time - leg.since < cfg.settle_time + cfg.start_hold_max:
            return self._stand(obs)
        ex, ey = self.error(obs)
        self.final_error = (ex, ey)
        if ex <= cfg.tolerance_pos and ey <= cfg.tolerance_yaw:
            self.succeed(obs)
            return self._stand(obs)
        leg.tries += 1
        if leg.tries > cfg.max_fine_tries:
            self.fail(
                f"stopped {ex * 100:.1f} cm / {math.degrees(ey):.1f}° from the target "
                f"after {cfg.max_fine_tries} corrections (tolerance "
                f"{cfg.tolerance_pos * 100:.0f} cm / {math.degrees(cfg.tolerance_yaw):.0f}°)"
            )
            return self._stand(obs)
        self.leg = _Leg("fine", since=obs.time, tries=leg.tries, waypoints=leg.waypoints)
        return self._stand(obs)

    def error(self, obs: Observation) -> tuple[float, float]:
        """Believed position (m) and yaw (rad) error to the target."""
        x, y, yaw = obs.base_pose
        return (
            math.hypot(self.target[0] - x, self.target[1] - y),
            abs(wrap_angle(self.target[2] - yaw)),
        )

    def _enter(self, phase: str, obs: Observation) -> None:
        self.leg = _Leg(phase, since=obs.time, tries=self.leg.tries, waypoints=self.leg.waypoints)

    def _walk(self, obs: Observation, velocity: tuple[float, float, float]) -> Directive:
        dt = obs.time - self._last_command_time
        self._last_command_time = obs.time
        step = np.array([self.config.accel, self.config.accel, self.config.yaw_accel]) * dt
        wanted = np.asarray(velocity, float)
        # The controller turns well in place and walks well straight, not both at speed:
        # while the planar command is still ramping, the yaw rate stays small.
        if np.hypot(*self.command[:2]) > 0.05 or np.hypot(*wanted[:2]) > 0.05:
            limit = self.config.walk_turn_rate
            wanted[2] = np.clip(wanted[2], -limit, limit)
        self.command = self.command + np.clip(wanted - self.command, -step, step)
        return Directive(
            velocity=tuple(float(v) for v in self.command), stand=False, **self.arms(obs)
        )

    def _stand(self, obs: Observation) -> Directive:
        self.command = np.zeros(3)
        self._last_command_time = obs.time
        return Directive(stand=True, **self.arms(obs))

    def hold_directive(self, obs: Observation) -> Directive:
        return self._stand(obs)


class GoToWithBox(GoTo):
    """GoTo with the box squeezed at chest height; fails as soon as the hands lose it."""

    name = "goto_with_box"

    def __init__(
        self,
        config: GoToConfig | None = None,
        grip: GripConfig | None = None,
        body: BodyGeometry = G1_BODY,
    ):
        super().__init__(config or CARRY_CONFIG, body)
        self.grip = grip or GripConfig()
        self.box_width = 0.30
        self.box_depth = 0.30
        self.loss = LossDetector(self.grip)
        self.palm_pitch = self.grip.palm_pitch
        self.lift = 0.0  # m the box is carried above the carry height (over a tall stack)
        self._lift_from = 0.0  # m it was held above it at the start
        self.servo = HandServo()  # the hands' height, while the box is lifted

    def _start(self, obs: Observation, params: GoToWithBoxParams) -> None:
        self.box_width, self.box_depth = params.box_width, params.box_depth
        self.loss = LossDetector(self.grip)
        self.palm_pitch = held_palm_pitch(obs, self.grip)
        self._lift_from = held_lift(obs, self.grip, self.palm_pitch)
        self.servo = HandServo()
        self.lift = max(self._lift_from, self._lift_over_target(obs, params))
        # The box sweeps a disc reaching its far face ahead of the pelvis.
        hand_x = carry_forward(self.grip, self.palm_pitch)
        self.footprint = max(self.body.footprint_radius, hand_x + self.box_depth / 2)
        super()._start(obs, GoToParams(params.target, params.anchor))

    def _lift_over_target(self, obs: Observation, params: GoToWithBoxParams) -> float:
        """How far above the carry height the box must be held to arrive above the stack
        it is walked up to (0: it clears it at the carry height).

        The held box's bottom at the carry height is taken from where it hangs in the
        hands now; the stack is every other perceived box under where the held box will
        be at the target."""
        box = obs.boxes.get(params.box)
        if box is None or set(obs.diagnostics.hands) != {"left", "right"}:
            return 0.0
        x, y, yaw = params.target
        ahead = carry_forward(self.grip, self.palm_pitch)
        spot = (x + ahead * math.cos(yaw), y + ahead * math.sin(yaw))
        reach = max(params.box_width, params.box_depth)  # centres closer than this overlap
        tops = [
            float(other.pos[2] + other.size[2] / 2)
            for name, other in obs.boxes.items()
            if name != params.box and math.dist(other.pos[:2], spot) < reach
        ]
        if not tops:
            return 0.0
        below_hands = obs.base_height + measured_hand_z(obs) - float(box.pos[2] - box.size[2] / 2)
        bottom = self.body.nominal_height + carry_height(self.grip, self.palm_pitch) - below_hands
        lift = max(tops) + self.grip.tall_stack_margin - bottom
        return lift if lift >= self.grip.min_lift else 0.0

    def arms(self, obs: Observation) -> dict:
        # Raised (or let down) to the carry's height over the first LIFT_TIME seconds.
        share = min(1.0, self.elapsed(obs) / LIFT_TIME)
        lift = self._lift_from + share * (self.lift - self._lift_from)
        hands = hold_hands(self.box_width, self.grip, self.palm_pitch, lift)
        if self.lift > 0.0:
            # 4-box Hanoi seed 2's b1 came up 0.18 m of the 0.25 asked and met the stack's
            # top box on arrival (the G1 fell backwards); hands short of their height are
            # servoed up, as in Pickup and Place.
            hands = self.servo.command(obs, hands)
        return {"hands": hands, "palms": palms_for(hands, self.grip, self.palm_pitch)}

    def check_hold(self, obs: Observation) -> str | None:
        if self.loss.lost(obs, self.box_width):
            gap = hand_separation(obs)
            return (
                f"lost the box: hands closed to {gap * 100:.0f} cm apart "
                f"(box {self.box_width * 100:.0f} cm)"
            )
        return None


def _relative(pose: Pose, frame: Pose) -> np.ndarray:
    """``pose`` expressed in ``frame`` (both planar, in the same world)."""
    c, s = math.cos(frame[2]), math.sin(frame[2])
    dx, dy = pose[0] - frame[0], pose[1] - frame[1]
    return np.array([c * dx + s * dy, -s * dx + c * dy, wrap_angle(pose[2] - frame[2])])


def _compose(frame: Pose, local: np.ndarray) -> Pose:
    """The world pose of ``local`` given in ``frame``."""
    c, s = math.cos(frame[2]), math.sin(frame[2])
    return (
        frame[0] + c * local[0] - s * local[1],
        frame[1] + s * local[0] + c * local[1],
        wrap_angle(frame[2] + local[2]),
    )


def _clip(value: float, limit: float) -> float:
    return float(np.clip(value, -limit, limit))
