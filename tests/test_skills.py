"""Skill library: geometry, reach, grip and the skills' decision logic (no physics)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from skills.base import (
    BoxObservation,
    Observation,
    Obstacle,
    SkillStatus,
    wrap_angle,
    wrap_quarter,
)
from skills.body import G1_BODY
from skills.goto import CROWD_MARGIN, GoTo, GoToConfig, GoToParams, GoToWithBox, GoToWithBoxParams
from skills.grip import GripConfig, LossDetector
from skills.pickup import Pickup, PickupConfig, PickupParams
from skills.place import Place, PlaceConfig, PlaceParams
from skills.reach import BoxGrasp, HandServo, ReachError, box_grasp, hand_targets, posture_for
from skills.routing import (
    HARD_GAP,
    escape,
    free_travel,
    plan_route,
    route_clearance,
    segment_distance,
)
from skills.stance import StancePoint
from skills.standoff import (
    FLOOR_ARRIVAL_MARGIN,
    approach_yaw,
    stack_depth,
    stack_extent,
    standoff_distance,
    standoff_pose,
)
from wbc.controller import Diagnostics
from wbc.directive import Directive
from wbc.signals import Proprioception


def _obs(
    t=0.0, pose=(0.0, 0.0, 0.0), boxes=None, obstacles=None, hands=None, feet=None
) -> Observation:
    proprio = Proprioception(
        t, np.zeros(29), np.zeros(29), np.array([1.0, 0, 0, 0]), *[np.zeros(3)] * 2
    )
    diag = Diagnostics(hands=hands or {}, feet=feet or {})
    return Observation(t, proprio, diag, pose, 0.75, boxes or {}, {}, obstacles or [])


class KinematicRobot:
    """A stand-in that moves exactly as commanded (for the skills' decision logic)."""

    def __init__(self, pose=(0.0, 0.0, 0.0), obstacles=()):
        self.pose = np.array(pose, float)
        self.t = 0.0
        self.obstacles = list(obstacles)
        self.closest = math.inf

    def observe(self) -> Observation:
        return _obs(self.t, tuple(self.pose), obstacles=self.obstacles)

    def tick(self, directive) -> Observation:
        if not directive.stand and directive.velocity is not None:
            vx, vy, wz = directive.velocity
            c, s = math.cos(self.pose[2]), math.sin(self.pose[2])
            self.pose += 0.02 * np.array([c * vx - s * vy, s * vx + c * vy, wz])
        self.t += 0.02
        for o in self.obstacles:
            self.closest = min(self.closest, math.dist(self.pose[:2], (o.x, o.y)) - o.radius)
        return self.observe()


def run(skill, robot, params, limit=4000):
    obs = robot.observe()
    skill.start(obs, params)
    for _ in range(limit):
        obs = robot.tick(skill.step(obs))
        if skill.status.done:
            break
    return skill.status


# --- geometry -----------------------------------------------------------------------
def test_route_detours_around_a_stack_in_the_way():
    stack = Obstacle("l2", 1.0, 0.0, 0.2)
    route = plan_route((0.0, 0.0), (2.0, 0.0), [stack], inflation=0.45)
    assert len(route) >= 2 and route[-1] == (2.0, 0.0)
    assert route_clearance((0.0, 0.0), route, [stack]) >= 0.45


def test_route_from_just_outside_a_stack_keeps_its_clearance():
    # Traced in Hanoi: 0.72 m from a stack (inflated radius 0.61 m), with the target beyond
    # it, detours on the inflated rim gave chords through the disc and the G1 walked into it.
    stack = Obstacle("l2", 0.72, 0.0, 0.21)
    route = plan_route((0.0, 0.0), (2.5, 0.9), [stack], inflation=0.40)
    assert route[-1] == (2.5, 0.9)
    assert route_clearance((0.0, 0.0), route, [stack]) >= 0.40 - 1e-9


def test_route_to_a_standoff_inside_another_stacks_disc_goes_around_that_stack():
    # Traced in Hanoi: towers 0.96 m apart; the standoff at l2 lies 0.58 m from l1, inside
    # its inflated disc, and the robot was on l1's far side.
    l1, l2 = Obstacle("l1", 1.617, -0.609, 0.25), Obstacle("l2", 1.047, -1.374, 0.25)
    start, goal = (1.988, 0.390), (1.361, -1.127)
    route = plan_route(start, goal, [l1, l2], inflation=0.70)
    assert route[-1] == goal and len(route) >= 2
    points = [start, *route]
    nearest = min(segment_distance(p, q, (l1.x, l1.y))[0] for p, q in zip(points, points[1:]))
    assert nearest >= math.dist(goal, (l1.x, l1.y)) - 0.03


def test_route_between_crowded_towers_keeps_off_every_stack():
    # Traced (Hanoi DR seed 1012): carrying from l1's standoff to l2's, with l3 between
    # them and all three inflated discs overlapping, the old detours ran through l1 and
    # past l3 at 0.33 m, where a knee hit its box.
    l1, l2, l3 = (
        Obstacle("l1", 1.84, -0.05, 0.25),
        Obstacle("l2", 0.918, 1.556, 0.25),
        Obstacle("l3", 1.604, 0.839, 0.25),
    )
    start, goal = (1.869, 0.384), (1.276, 1.339)
    route = plan_route(start, goal, [l1, l2, l3], inflation=0.77)
    assert route[-1] == goal
    assert route_clearance(start, route, [l3]) >= HARD_GAP
    for end, stack in ((start, l1), (goal, l2)):
        edge = math.dist(end, (stack.x, stack.y)) - stack.radius
        assert route_clearance(start, route, [stack]) >= edge - 0.03


def test_route_is_straight_when_nothing_is_in_the_way():
    assert plan_route((0, 0), (2, 0), [Obstacle("l2", 1.0, 1.5, 0.2)], 0.45) == [(2, 0)]


def test_free_travel_stops_short_of_a_stack_ahead_and_ignores_those_left_behind():
    ahead = Obstacle("l1", 0.6, 0.0, 0.24)
    behind = Obstacle("l2", -0.5, 0.0, 0.24)
    assert free_travel((0.0, 0.0), 0.0, [ahead, behind], 0.16, 1.0) == pytest.approx(0.20)
    assert free_travel((0.0, 0.0), math.pi / 2, [ahead, behind], 0.16, 1.0) == 1.0
    assert free_travel((0.0, 0.0), 0.0, [Obstacle("l1", 0.3, 0, 0.24)], 0.16, 1.0) == 0.0


def test_escape_steps_back_unless_a_stack_is_behind_then_only_as_far_as_a_turn_needs():
    front = Obstacle("l2", 0.36, 0.0, 0.24)
    pose = (0.0, 0.0, 0.0)
    angle, distance = escape(pose, [front], [front], 0.45, 0.20)
    assert angle == pytest.approx(math.pi) and distance == pytest.approx(0.33)
    behind = Obstacle("l1", -0.55, 0.0, 0.24)
    angle, distance = escape(pose, [front], [front, behind], 0.45, 0.20)
    assert abs(angle) == pytest.approx(math.pi / 2)
    assert math.hypot(0.36, distance) == pytest.approx(0.69)
    # Told how far a turn in place needs, it goes only that far: back at an angle if that
    # is clear of the stack behind, else sideways.
    angle, distance = escape(pose, [front], [front, behind], 0.45, 0.20, turn_inflation=0.25)
    assert abs(angle) == pytest.approx(0.75 * math.pi)
    x, y = distance * math.cos(angle), distance * math.sin(angle)
    assert math.hypot(x - 0.36, y) == pytest.approx(0.49)
    assert free_travel((0.0, 0.0), angle, [behind], 0.20, 1.0) >= distance
    angle, distance = escape(pose, [front], [front, behind], 0.45, 0.20, turn_inflation=0.35)
    assert abs(angle) == pytest.approx(math.pi / 2)
    assert math.hypot(0.36, distance) == pytest.approx(0.59)


def test_standoff_faces_the_stack_from_the_robots_side():
    x, y, yaw = standoff_pose((2.0, 0.0), 0.0, 0.35, robot_xy=(0.0, 0.0))
    assert yaw == pytest.approx(0.0)
    assert x == pytest.approx(2.0 - standoff_distance(0.35)) and y == pytest.approx(0.0)
    # From the side, the robot faces the stack's side face, not its yaw.
    assert approach_yaw((0.0, 0.0), 0.0, robot_xy=(0.0, -1.0)) == pytest.approx(math.pi / 2)


def test_the_walk_to_a_floor_box_ends_short_of_where_pickup_stands():
    x, _, _ = standoff_pose((2.0, 0.0), 0.0, 0.35, robot_xy=(0.0, 0.0), floor=True)
    pickup = standoff_distance(0.35, floor=True)
    assert 2.0 - x == pytest.approx(pickup + FLOOR_ARRIVAL_MARGIN)
    # Setting a box down, the walk ends where Place stands.
    x, _, _ = standoff_pose((2.0, 0.0), 0.0, 0.35, robot_xy=(0.0, 0.0), floor=True, placing=True)
    assert 2.0 - x == pytest.approx(standoff_distance(0.35, floor=True, placing=True))


def test_wider_stacks_stand_further_off():
    assert standoff_distance(0.35) > standoff_distance(0.26)


# --- reach ----------------------------------------------------------------------------
def test_posture_lowers_for_low_boxes_and_hinges_for_the_floor():
    high, low = posture_for(0.78), posture_for(0.45)
    assert low.base_height < high.base_height
    assert low.base_pitch > high.base_pitch
    assert not low.hinged
    floor = posture_for(0.17)
    assert floor.hinged and floor.base_pitch > low.base_pitch
    assert floor.base_height + floor.hand_z == pytest.approx(0.17)
    assert floor.reach_from_standing() < floor.reach  # the pelvis moves back


def test_posture_grips_a_floor_box_above_its_centre_or_refuses_it():
    lowest = G1_BODY.hinge_height + G1_BODY.hinge_hand_low
    # A 0.26 m box on the floor: its centre is below the hands, its upper faces are not;
    # it is gripped 6 cm above its centre (so it hangs from the hands), above the lowest.
    posture = posture_for(0.13, box_height=0.26)
    assert posture.base_height + posture.hand_z == pytest.approx(0.19)
    assert posture.base_height + posture.hand_z > lowest
    # A box at chest height is gripped at its centre.
    high = posture_for(0.80, box_height=0.26)
    assert high.base_height + high.hand_z == pytest.approx(0.80)
    with pytest.raises(ReachError, match="below the hands' reach"):
        posture_for(0.13)  # no box height: nothing to grip higher
    with pytest.raises(ReachError, match="below the hands' reach"):
        posture_for(0.06, box_height=0.12)


def test_grasp_takes_the_faces_square_to_the_heading():
    box = BoxObservation(
        "b1", np.array([0.4, 0.0, 0.8]), math.pi / 2 + 0.1, np.array([0.3, 0.2, 0.25])
    )
    grasp = box_grasp(_obs(boxes={"b1": box}), "b1")
    assert grasp.width == pytest.approx(0.3)  # turned 90°: its x edge lies across the hands
    assert grasp.yaw == pytest.approx(0.1)
    hands = hand_targets(grasp, posture_for(0.8), GripConfig(), inset=0.0)
    gap = np.subtract(hands["left"], hands["right"])
    assert np.linalg.norm(gap[:2]) == pytest.approx(0.3)


def test_goto_reports_its_phase_for_traces():
    robot = KinematicRobot()
    goto = GoTo()
    goto.start(robot.observe(), GoToParams((1.0, 0.0, 0.0)))
    assert goto.phase_label == "hold"  # it stands a moment before the first step
    obs = robot.observe()
    for _ in range(200):
        obs = robot.tick(goto.step(obs))
    assert goto.phase_label in ("waypoint", "final turn", "fine", "settle")


def test_loss_is_debounced():
    detector = LossDetector(GripConfig())
    closed = {"left": np.array([0.4, 0.05, 0.1]), "right": np.array([0.4, -0.05, 0.1])}
    assert not detector.lost(_obs(0.0, hands=closed), width=0.3)
    assert detector.lost(_obs(0.3, hands=closed), width=0.3)
    held = {"left": np.array([0.4, 0.17, 0.1]), "right": np.array([0.4, -0.17, 0.1])}
    assert not detector.lost(_obs(0.4, hands=held), width=0.3)


# --- skill logic (kinematic stand-in) ---------------------------------------------
def test_goto_arrives_within_tolerance_and_keeps_clear_of_stacks():
    stack = Obstacle("l2", 1.2, 0.05, 0.22)
    robot = KinematicRobot(obstacles=[stack])
    goto = GoTo()
    outcome = run(goto, robot, GoToParams((2.4, 0.0, math.pi / 2)))
    assert outcome.status is SkillStatus.SUCCESS, outcome.reason
    assert math.dist(robot.pose[:2], (2.4, 0.0)) <= goto.config.tolerance_pos
    assert robot.closest >= goto.config.clearance


class KnockedBoxRobot(KinematicRobot):
    """A box comes to lie across the walk after it has begun (knocked off a tower)."""

    def __init__(self, box: Obstacle, at: float):
        super().__init__()
        self.box, self.at = box, at

    def tick(self, directive) -> Observation:
        if self.t >= self.at and self.box not in self.obstacles:
            self.obstacles.append(self.box)
            self.closest = math.inf  # measured from when the box is there
        return super().tick(directive)


def test_goto_routes_round_a_box_that_comes_to_lie_in_its_way():
    robot = KnockedBoxRobot(Obstacle("b1", 1.6, 0.05, 0.22), at=4.0)
    goto = GoTo()
    outcome = run(goto, robot, GoToParams((3.0, 0.0, 0.0)))
    assert outcome.status is SkillStatus.SUCCESS, outcome.reason
    assert goto.reroutes >= 1
    assert robot.closest >= goto.config.clearance


def test_goto_steps_out_from_between_two_stacks_without_backing_into_the_one_behind():
    front, behind = Obstacle("l2", 0.36, 0.0, 0.24), Obstacle("l1", -0.55, 0.0, 0.24)
    robot = KinematicRobot(obstacles=[front, behind])
    goto = GoTo()
    obs = robot.observe()
    goto.start(obs, GoToParams((0.9, -1.8, -1.0)))
    gap = math.inf
    for _ in range(600):
        obs = robot.tick(goto.step(obs))
        if goto.leg.phase in ("hold", "back off"):
            gap = min(gap, math.dist(robot.pose[:2], (behind.x, behind.y)) - behind.radius)
    assert gap >= 0.55 - 0.24 - 0.01  # never nearer the stack behind than it started


def test_goto_times_the_route_planned_after_a_back_off_from_then_on():
    front, behind = Obstacle("l2", 0.36, 0.0, 0.24), Obstacle("l1", -0.55, 0.0, 0.24)
    robot = KinematicRobot(obstacles=[front, behind])
    goto = GoTo()
    obs = robot.observe()
    goto.start(obs, GoToParams((0.9, -1.8, -1.0)))
    while goto.leg.phase != "waypoint":
        obs = robot.tick(goto.step(obs))
    here = tuple(robot.pose[:2])
    route = [here, *goto.leg.waypoints]
    length = sum(math.dist(a, b) for a, b in zip(route, route[1:], strict=False))
    cfg = goto.config
    assert goto.elapsed(obs) > 5.0  # the back-off took a while ...
    # ... and the timeout gives the new route its full allowance from the end of it
    assert goto.timeout == pytest.approx(
        goto.elapsed(obs) + cfg.timeout_base + cfg.timeout_per_m * length, abs=0.05
    )


def test_goto_steps_back_from_a_box_against_its_shins_before_turning():
    # a dropped box 0.22 m ahead; the target is that box's standoff, seen from the side
    box = Obstacle("b3", 0.22, 0.0, 0.23)
    target = (0.22, -0.375, math.pi / 2)
    robot = KinematicRobot(obstacles=[box])
    goto = GoTo()
    obs = robot.observe()
    goto.start(obs, GoToParams(target))
    assert goto.first_phase == "back off"
    first_turn_gap = None
    for _ in range(3000):
        directive = goto.step(obs)
        turning = not directive.stand and abs(directive.velocity[2]) > 1e-6
        if turning and first_turn_gap is None:
            first_turn_gap = math.dist(robot.pose[:2], (box.x, box.y)) - box.radius
        obs = robot.tick(directive)
        if goto.status.done:
            break
    assert goto.status.status is SkillStatus.SUCCESS, goto.status.reason
    assert first_turn_gap is not None and first_turn_gap >= CROWD_MARGIN


def test_goto_from_a_standoff_does_not_step_back_first():
    # a 0.35 m box straight ahead, the robot at its standoff; the target is the standoff
    # turned 10 degrees about the box
    box = Obstacle("b3", 0.375, 0.0, 0.247)
    turn = math.radians(10.0)
    target = (0.375 - 0.37 * math.cos(turn), -0.37 * math.sin(turn), turn)
    goto = GoTo()
    goto.start(KinematicRobot(obstacles=[box]).observe(), GoToParams(target))
    assert goto.first_phase == "waypoint"


def test_goto_a_few_cm_inside_another_stacks_margin_does_not_back_off():
    # At a stack's standoff, 0.56 m from another tower's box (inside its inflated disc):
    # a 2 cm correction away from that tower is fine steps, not a way out and round.
    here, other = Obstacle("l1", 0.0, -0.40, 0.244), Obstacle("l3", -0.22, 0.52, 0.2)
    robot = KinematicRobot(pose=(0.0, 0.0, -math.pi / 2), obstacles=[here, other])
    goto = GoTo()
    goto.start(robot.observe(), GoToParams((0.0, -0.02, -math.pi / 2)))
    assert goto.first_phase == "waypoint"
    far = GoTo()
    far.start(robot.observe(), GoToParams((1.5, -0.5, 0.0)))  # leaving: still backs off
    assert far.first_phase == "back off"
    # Near, but facing away (the next tower behind): out of the stack before turning.
    about = GoTo()
    about.start(robot.observe(), GoToParams((0.0, 0.2, math.pi / 2)))
    assert about.first_phase == "back off"


def test_goto_walks_the_last_leg_to_a_stack_along_the_targets_heading():
    stack = Obstacle("l2", 2.0, 1.2, 0.22)
    target = standoff_pose((stack.x, stack.y), 0.0, 0.30, (0.0, 0.0))
    robot = KinematicRobot(obstacles=[stack])
    goto = GoTo()
    obs = robot.observe()
    goto.start(obs, GoToParams(target))
    beside = None
    for _ in range(4000):
        obs = robot.tick(goto.step(obs))
        if goto.leg.phase != "waypoint" and beside is None and goto.leg.phase != "hold":
            # what fine steps have left to make up: short of the stack, not beside it
            c, s = math.cos(target[2]), math.sin(target[2])
            dx, dy = robot.pose[0] - target[0], robot.pose[1] - target[1]
            beside = abs(-s * dx + c * dy)
        if goto.status.done:
            break
    assert goto.status.status is SkillStatus.SUCCESS, goto.status.reason
    assert beside is not None and beside < 0.04


def test_goto_turns_in_place_until_it_faces_the_waypoint():
    robot = KinematicRobot()
    goto = GoTo()
    obs = robot.observe()
    goto.start(obs, GoToParams((0.0, 3.0, math.pi / 2)))
    for _ in range(2000):
        directive = goto.step(obs)
        if goto.leg.phase == "waypoint" and not directive.stand and directive.velocity[0] > 0:
            break  # the first forward step
        obs = robot.tick(directive)
    heading_error = abs(wrap_angle(math.pi / 2 - robot.pose[2]))
    assert heading_error <= goto.config.turn_done + 0.02


def test_goto_times_out_with_a_reason():
    robot = KinematicRobot()
    outcome = run(
        GoTo(GoToConfig(timeout_base=1.0, timeout_per_m=0.0)), robot, GoToParams((3, 0, 0))
    )
    assert outcome.status is SkillStatus.FAILURE and "timeout" in outcome.reason


def test_pickup_waits_for_an_unseen_box_then_fails():
    outcome = run(Pickup(), KinematicRobot(), PickupParams("b1"), limit=400)
    assert outcome.status is SkillStatus.FAILURE and "not perceived" in outcome.reason


def test_pickup_refuses_a_box_out_of_reach():
    box = BoxObservation("b1", np.array([0.36, 0.0, 0.07]), 0.0, np.array([0.28, 0.28, 0.14]))
    pickup = Pickup()
    obs = _obs(boxes={"b1": box})
    pickup.start(obs, PickupParams("b1"))
    pickup.step(obs)
    assert pickup.status.status is SkillStatus.FAILURE and "unreachable" in pickup.status.reason


def test_pickup_steps_round_a_turned_box_then_takes_it_square_on():
    box = BoxObservation("b1", np.array([0.4, 0.0, 0.78]), 0.5, np.full(3, 0.28))
    robot = KinematicRobot()
    pickup = Pickup()
    obs = _obs(boxes={"b1": box})
    pickup.start(obs, PickupParams("b1"))
    pickup.step(obs)
    assert pickup.phase == "approach"
    for _ in range(3000):
        obs = robot.tick(pickup.step(obs))
        obs.boxes["b1"] = box  # the box stays where it is, perceived
        if pickup.phase == "lower" or pickup.status.done:
            break
    assert pickup.phase == "lower", pickup.status.reason
    assert abs(robot.pose[2] - 0.5) < math.radians(5)


def _pickup_until_lowering(boxes: dict, target: str = "b1") -> tuple[Pickup, KinematicRobot]:
    """Pickup on the kinematic stand-in, the boxes perceived where they are, until it lowers."""
    robot, pickup = KinematicRobot(), Pickup()
    obs = _obs(boxes=dict(boxes))
    pickup.start(obs, PickupParams(target))
    for _ in range(3000):
        obs = robot.tick(pickup.step(obs))
        obs.boxes.update(boxes)
        if pickup.phase == "lower" or pickup.status.done:
            break
    assert pickup.phase == "lower", pickup.status.reason
    return pickup, robot


def test_pickup_steps_in_to_a_box_beyond_its_standoff():
    # GoTo stops a few cm short; gripped from there the box is at arm's length.
    box = BoxObservation("b1", np.array([0.45, 0.0, 0.78]), 0.0, np.full(3, 0.28))
    pickup, robot = _pickup_until_lowering({"b1": box})
    assert pickup.approach is not None
    assert abs(0.45 - robot.pose[0] - standoff_distance(0.28)) < 0.03


def test_pickup_stands_off_the_widest_box_of_the_stack():
    top = BoxObservation("b1", np.array([0.5, 0.0, 0.66]), 0.0, np.full(3, 0.24))
    bottom = BoxObservation("b3", np.array([0.5, 0.0, 0.18]), 0.0, np.full(3, 0.36))
    _, robot = _pickup_until_lowering({"b1": top, "b3": bottom})
    assert 0.5 - robot.pose[0] > standoff_distance(0.36) - 0.03
    assert standoff_distance(0.36) > standoff_distance(0.24) + 0.05


def test_pickup_pitches_further_for_a_mid_stack_box_than_place_would():
    # The middle of a stack: the box's centre below the squatting pelvis, where the hands
    # reach it only pitched well forward (measured: 0.4 rad left them 6 cm short).
    middle = BoxObservation("b1", np.array([0.36, 0.0, 0.48]), 0.0, np.full(3, 0.30))
    bottom = BoxObservation("b3", np.array([0.36, 0.0, 0.17]), 0.0, np.full(3, 0.34))
    pickup, _ = _pickup_until_lowering({"b1": middle, "b3": bottom})
    assert pickup.posture.base_pitch == pytest.approx(PickupConfig().low_reach_pitch, abs=0.02)
    assert pickup.posture.base_pitch > G1_BODY.max_reach_pitch + 0.3


def test_stack_depth_projects_turned_boxes_and_skips_the_handled_one():
    turned = BoxObservation("b3", np.array([1.0, 0.0, 0.18]), math.pi / 4, np.full(3, 0.3))
    top = BoxObservation("b1", np.array([1.0, 0.02, 0.5]), 0.0, np.full(3, 0.5))
    away = BoxObservation("b2", np.array([2.0, 0.0, 0.18]), 0.0, np.full(3, 0.6))
    obs = _obs(boxes={"b1": top, "b2": away, "b3": turned})
    assert stack_depth(obs, (1.0, 0.0), exclude="b1") == pytest.approx(0.3 * math.sqrt(2))
    assert stack_depth(obs, (3.0, 0.0)) == 0.0


def test_hand_targets_stay_within_what_the_controller_takes():
    from skills.reach import HAND_TARGET_REACH, HandServo, within_reach
    from wbc.directive import DirectiveLimits

    assert DirectiveLimits().hand_reach > HAND_TARGET_REACH
    low = within_reach(np.array([0.58, 0.15, -0.62]))  # a hinge's hands, servo offset added
    assert np.linalg.norm(low) == pytest.approx(HAND_TARGET_REACH)
    assert low[:2] == (0.58, 0.15) and low[2] > -0.62  # raised, not drawn in
    assert within_reach(np.array([0.4, 0.1, -0.3])) == (0.4, 0.1, -0.3)
    assert np.linalg.norm(within_reach(np.array([0.9, 0.0, 0.2]))) == pytest.approx(0.84)
    servo = HandServo()
    hands = {"left": np.array([0.58, 0.15, -0.62]), "right": np.array([0.58, -0.15, -0.62])}
    sent = servo.command(_obs(hands=hands), {s: tuple(v) for s, v in hands.items()})
    assert all(np.linalg.norm(t) <= HAND_TARGET_REACH + 1e-9 for t in sent.values())


def test_stack_extent_grows_with_a_box_sticking_out_towards_the_robot():
    centred = (1.0, 0.0, 0.0, 0.3, 0.3)
    assert stack_extent([centred], (1.0, 0.0), 0.0) == pytest.approx(0.3)
    short = (0.9, 0.0, 0.0, 0.3, 0.3)  # 10 cm nearer: its face is 10 cm nearer too
    assert stack_extent([centred, short], (1.0, 0.0), 0.0) == pytest.approx(0.5)
    beyond = (1.1, 0.0, 0.0, 0.3, 0.3)  # further away: the centred box decides
    assert stack_extent([centred, beyond], (1.0, 0.0), 0.0) == pytest.approx(0.3)
    assert stack_extent([], (1.0, 0.0), 0.0) == 0.0


def test_place_on_the_floor_hinges_and_too_flat_a_box_is_unreachable():
    place = Place()
    held = BoxObservation("b1", np.array([0.4, 0.0, 0.85]), 0.0, np.full(3, 0.28))
    obs = _obs(boxes={"b1": held})
    place.start(obs, PlaceParams("b1", (0.4, 0.0, 0.0)))
    place.step(obs)
    assert place.status.status is SkillStatus.RUNNING, place.status.reason
    assert place.posture.hinged
    flat = Place()
    held = BoxObservation("b1", np.array([0.4, 0.0, 0.85]), 0.0, np.array([0.28, 0.28, 0.12]))
    obs = _obs(boxes={"b1": held})
    flat.start(obs, PlaceParams("b1", (0.4, 0.0, 0.0)))
    flat.step(obs)
    assert flat.status.status is SkillStatus.FAILURE and "unreachable" in flat.status.reason


def test_palms_face_each_other_along_the_line_between_the_hands():
    from skills.grip import palms_for

    yaw = 0.3
    s, c = math.sin(yaw), math.cos(yaw)
    hands = {"left": (0.4 - 0.1 * s, 0.1 * c, 0.0), "right": (0.4 + 0.1 * s, -0.1 * c, 0.0)}
    assert palms_for(hands, GripConfig(palm_pitch=0.7)) == pytest.approx((0.7, yaw))
    assert palms_for(hands, GripConfig(palm_pitch=None)) is None
    assert palms_for({"left": hands["left"]}, GripConfig(palm_pitch=0.7)) is None
    assert palms_for(hands, GripConfig(palm_pitch=0.7), pitch=0.5) == pytest.approx((0.5, yaw))


def test_a_held_box_keeps_the_palm_pitch_it_was_taken_with():
    from skills.grip import held_palm_pitch

    grip = GripConfig(palm_pitch=1.2, palm_pitch_squat=0.6)
    obs = _obs(hands={"left": np.zeros(3), "right": np.zeros(3)})
    obs.diagnostics.palm_pitch = {"left": 0.72, "right": 0.65}  # pushed a little by the box
    assert held_palm_pitch(obs, grip) == 0.6
    obs.diagnostics.palm_pitch = {"left": 1.05, "right": 1.1}
    assert held_palm_pitch(obs, grip) == 1.2
    assert held_palm_pitch(_obs(), grip) == 1.2  # nothing measured: the hinge grip's


def test_a_box_taken_with_the_hip_hinge_is_carried_further_ahead_and_lower():
    from skills.grip import hold_hands

    grip = GripConfig(
        palm_pitch=1.2,
        palm_pitch_squat=0.6,
        carry_forward_hinge=0.47,
        carry_height=0.20,
        carry_height_hinge=0.10,
    )
    assert hold_hands(0.3, grip, 1.2)["left"] == pytest.approx((0.47, 0.08, 0.10))
    assert hold_hands(0.3, grip, 0.6)["left"] == pytest.approx((grip.carry_forward, 0.08, 0.20))
    no_pitch = hold_hands(0.3, GripConfig(palm_pitch=None))["left"]
    assert no_pitch == pytest.approx((0.40, 0.08, GripConfig().carry_height))
    obs = _obs(hands={"left": np.zeros(3), "right": np.zeros(3)})
    for measured, forward, height in ((1.15, 0.47, 0.10), (0.62, grip.carry_forward, 0.20)):
        obs.diagnostics.palm_pitch = {"left": measured, "right": measured}
        carry = GoToWithBox(grip=grip)
        carry.start(obs, GoToWithBoxParams((2.0, 0.0, 0.0), "b1", 0.3, 0.3))
        hand = carry.arms(obs)["hands"]["right"]
        assert (hand[0], hand[2]) == pytest.approx((forward, height))


def test_pickup_takes_a_stacked_box_with_the_squat_pitch_and_a_floor_box_with_the_hinge_pitch():
    grip = GripConfig(palm_pitch=1.2, palm_pitch_squat=0.6)
    for z, pitch in ((0.66, 0.6), (0.14, 1.2)):
        box = BoxObservation("b1", np.array([0.45, 0.0, z]), 0.0, np.full(3, 0.26))
        pickup = Pickup(grip=grip)
        obs = _obs(boxes={"b1": box})
        pickup.start(obs, PickupParams("b1"))
        for _ in range(3):
            directive = pickup.step(obs)
        assert pickup.palm_pitch == pitch
        if directive.palms is not None:
            assert directive.palms[0] == pytest.approx(pitch)


def test_pickup_squats_no_lower_than_its_limit_for_a_stacks_middle_box():
    # b2 (0.30 m) on b3 (0.33 m): its centre 0.48 m up, the case of every Hanoi move 2
    box = BoxObservation("b2", np.array([0.38, 0.0, 0.48]), 0.0, np.full(3, 0.30))
    heights = {}
    for limit in (0.0, 0.62):
        pickup = Pickup(PickupConfig(squat_height=limit))
        obs = _obs(boxes={"b2": box})
        pickup.start(obs, PickupParams("b2"))
        for _ in range(3):
            pickup.step(obs)
        assert pickup.phase == "lower"
        heights[limit] = pickup.posture.base_height
        assert not pickup.posture.hinged
    assert heights[0.0] == pytest.approx(G1_BODY.min_height)
    assert heights[0.62] == pytest.approx(0.62)


def test_pickup_raises_a_floor_box_less_than_a_stacked_one():
    pickup = Pickup(PickupConfig(raise_height=0.12, raise_height_floor=0.03))
    pickup.posture = posture_for(0.14, G1_BODY, 0.26)  # a floor box: hip hinge
    assert pickup.posture.hinged and pickup._raise_height == pytest.approx(0.03)
    pickup.posture = posture_for(0.48, G1_BODY, 0.30)  # on a stack: squat
    assert not pickup.posture.hinged and pickup._raise_height == pytest.approx(0.12)


def test_place_lowers_the_hands_by_where_the_box_hangs_in_them():
    # Seen 10 cm below the hands (it slid down on the way up), a 0.28 m box is set down on
    # the floor with the hands 0.14 + 0.10 m up, not where it was gripped.
    held = BoxObservation("b1", np.array([0.4, 0.0, 0.85]), 0.0, np.full(3, 0.28))
    hands = {"left": np.array([0.4, 0.14, 0.20]), "right": np.array([0.4, -0.14, 0.20])}
    obs = _obs(boxes={"b1": held}, hands=hands)  # pelvis 0.75 m up: hands at 0.95 m
    place = Place()
    place.start(obs, PlaceParams("b1", (0.4, 0.0, 0.0)))
    place.step(obs)
    assert place.status.status is SkillStatus.RUNNING, place.status.reason
    expected = 0.14 + place.config.release_gap + 0.10
    assert place.posture.base_height + place.posture.hand_z == pytest.approx(expected)


def _leaning(degrees: float) -> BoxObservation:
    a = math.radians(degrees)
    up = (math.sin(a), 0.0, math.cos(a))
    return BoxObservation("b1", np.array([0.4, 0.0, 0.85]), 0.0, np.full(3, 0.28), up=up)


def test_a_held_box_leans_along_the_heading_it_is_seen_from():
    box = _leaning(10.0)
    assert box.lean_forward(0.0) == pytest.approx(math.radians(10.0))
    assert box.lean_forward(math.pi) == pytest.approx(math.radians(-10.0))
    assert box.lean_forward(math.pi / 2) == pytest.approx(0.0)


@pytest.mark.parametrize("lean", [12.0, -12.0])
def test_place_levels_a_leaning_box_with_the_palms_before_lowering_it(lean):
    hands = {"left": np.array([0.4, 0.14, 0.20]), "right": np.array([0.4, -0.14, 0.20])}
    place = Place()
    obs = _obs(boxes={"b1": _leaning(lean)}, hands=hands)
    place.start(obs, PlaceParams("b1", (0.4, 0.0, 0.0)))
    place.step(obs)
    assert place.phase == "level"
    held = place.palm_pitch
    for k in range(10):
        directive = place.step(_obs(0.02 * (k + 1), boxes={"b1": _leaning(lean)}, hands=hands))
    assert place.phase == "level"
    # Leaning forwards, the palms pitch up (the box turns with them); backwards, down.
    turned = place.palm_pitch - held
    assert math.copysign(1.0, turned) == -math.copysign(1.0, lean)
    assert directive.palms[0] == pytest.approx(place.palm_pitch)
    # Seen level, it lowers.
    place.step(_obs(0.5, boxes={"b1": _leaning(1.0)}, hands=hands))
    assert place.phase == "lower"


def test_place_onto_a_stack_sets_a_leaning_box_down_as_it_hangs():
    hands = {"left": np.array([0.4, 0.14, 0.20]), "right": np.array([0.4, -0.14, 0.20])}
    held = _leaning(12.0)
    below = BoxObservation("b2", np.array([0.42, 0.0, 0.45]), 0.0, np.full(3, 0.30))
    place = Place()
    obs = _obs(boxes={"b1": held, "b2": below}, hands=hands)
    place.start(obs, PlaceParams("b1", (0.42, 0.0, 0.0), onto="b2"))
    place.step(obs)
    assert not place.posture.hinged
    assert place.phase == "lower"
    assert place.palm_pitch == place.held_pitch


def test_place_levels_a_box_no_further_than_its_range():
    hands = {"left": np.array([0.4, 0.14, 0.20]), "right": np.array([0.4, -0.14, 0.20])}
    place = Place()
    obs = _obs(boxes={"b1": _leaning(40.0)}, hands=hands)
    place.start(obs, PlaceParams("b1", (0.4, 0.0, 0.0)))
    for k in range(80):  # 1.6 s, short of the level time: still levelling
        place.step(_obs(0.02 * k, boxes={"b1": _leaning(40.0)}, hands=hands))
    assert place.phase == "level"
    assert place.palm_pitch == pytest.approx(place.held_pitch - place.config.level_range)
    place.step(_obs(place.config.level_time + 0.1, boxes={"b1": _leaning(40.0)}, hands=hands))
    assert place.phase == "lower"  # given up levelling


def test_place_levels_the_palms_no_further_than_a_directive_may_ask():
    from wbc.directive import DirectiveLimits

    hands = {"left": np.array([0.4, 0.14, 0.20]), "right": np.array([0.4, -0.14, 0.20])}
    place = Place()
    place.start(_obs(boxes={"b1": _leaning(-40.0)}, hands=hands), PlaceParams("b1", (0.36, 0, 0)))
    high = DirectiveLimits().palm_pitch[1]
    assert place.held_pitch + place.config.level_range > high  # the level range reaches past
    for k in range(80):
        directive = place.step(_obs(0.02 * k, boxes={"b1": _leaning(-40.0)}, hands=hands))
        directive.validate(DirectiveLimits())
    assert place.phase == "level" and place.palm_pitch == pytest.approx(high)


def test_place_drops_a_box_gripped_below_its_centre_the_last_few_cm():
    # Gripped 2 cm below its centre, a 0.24 m box on the floor would need the hands at
    # 0.105 m, below their lowest (0.17 m): it is let go from there, 6.5 cm up.
    held = BoxObservation("b1", np.array([0.4, 0.0, 0.97]), 0.0, np.full(3, 0.24))
    hands = {"left": np.array([0.4, 0.14, 0.20]), "right": np.array([0.4, -0.14, 0.20])}
    obs = _obs(boxes={"b1": held}, hands=hands)  # hands at 0.95 m
    place = Place()
    place.start(obs, PlaceParams("b1", (0.4, 0.0, 0.0)))
    place.step(obs)
    assert place.status.status is SkillStatus.RUNNING, place.status.reason
    lowest = G1_BODY.hinge_height + G1_BODY.hinge_hand_low
    assert place.posture.base_height + place.posture.hand_z == pytest.approx(lowest)


def test_place_sends_the_hands_as_far_beyond_the_target_as_they_lead_the_box():
    # Seen 4 cm behind the hand points (it slid back in the grip), the box is set down with
    # the hands 4 cm beyond the target, so that it lands on it, not short of it; a lead
    # beyond max_hands_ahead counts as that much; a box 2 cm ahead of the hands has them
    # 2 cm short of the target.
    target = (0.36, 0.0, 0.0)
    cases = ((0.36, 0.04), (0.25, PlaceConfig().max_hands_ahead), (0.42, -0.02))
    for box_x, lead in cases:
        held = BoxObservation("b1", np.array([box_x, 0.0, 0.85]), 0.0, np.full(3, 0.28))
        hands = {"left": np.array([0.4, 0.14, 0.20]), "right": np.array([0.4, -0.14, 0.20])}
        place = Place()
        obs = _obs(boxes={"b1": held}, hands=hands)
        place.start(obs, PlaceParams("b1", target))
        directive = place.step(obs)
        assert place.phase == "lower", place.status.reason
        assert place.hands_ahead == pytest.approx(lead)
        x = np.mean([hand[0] for hand in directive.hands.values()])
        assert x == pytest.approx(min(target[0] + lead, place.posture.reach))


def test_place_hands_follow_the_box_as_it_slides_in_them_while_lowering():
    # Planned with the box 1 cm ahead of the hands; seen 3 cm ahead while lowering, the
    # hands' offset moves towards -3 cm (low-passed), never past the tracking range, and
    # never out beyond the plan.
    hands = {"left": np.array([0.4, 0.14, 0.20]), "right": np.array([0.4, -0.14, 0.20])}

    def box(x):
        return BoxObservation("b1", np.array([x, 0.0, 0.85]), 0.0, np.full(3, 0.28))

    place = Place()
    place.start(_obs(boxes={"b1": box(0.41)}, hands=hands), PlaceParams("b1", (0.36, 0, 0)))
    place.step(_obs(boxes={"b1": box(0.41)}, hands=hands))
    assert place.phase == "lower" and place.hands_ahead == pytest.approx(-0.01)
    offsets = []
    for k in range(1, 60):
        place.step(_obs(0.02 * k, boxes={"b1": box(0.43)}, hands=hands))
        offsets.append(place.hands_ahead)
    assert offsets[0] < -0.01 and offsets[0] > -0.02  # low-passed, not a jump
    assert offsets[-1] == pytest.approx(-0.03, abs=1e-3)
    place = Place()
    place.start(_obs(boxes={"b1": box(0.41)}, hands=hands), PlaceParams("b1", (0.36, 0, 0)))
    for k in range(60):  # seen 8 cm ahead: no further than the range from the plan
        place.step(_obs(0.02 * k, boxes={"b1": box(0.41 if k == 0 else 0.48)}, hands=hands))
    assert place.hands_ahead == pytest.approx(-0.01 - PlaceConfig().track_range, abs=1e-3)
    place = Place()
    place.start(_obs(boxes={"b1": box(0.41)}, hands=hands), PlaceParams("b1", (0.36, 0, 0)))
    for k in range(60):  # seen lagging the hands: they are not sent further out
        place.step(_obs(0.02 * k, boxes={"b1": box(0.41 if k == 0 else 0.38)}, hands=hands))
    assert place.hands_ahead == pytest.approx(-0.01)


def test_place_onto_a_stack_neither_draws_the_hands_in_nor_follows_the_box():
    # Set down on a raised support (no hip hinge): a lead of up to max_box_ahead is set
    # down from where the hands are, and a box sliding in them is not followed.
    hands = {"left": np.array([0.4, 0.14, 0.20]), "right": np.array([0.4, -0.14, 0.20])}

    def box(x):
        return BoxObservation("b1", np.array([x, 0.0, 0.85]), 0.0, np.full(3, 0.28))

    place = Place()
    params = PlaceParams("b1", (0.36, 0, 0), support_height=0.45)
    place.start(_obs(boxes={"b1": box(0.43)}, hands=hands), params)
    place.step(_obs(boxes={"b1": box(0.43)}, hands=hands))
    assert place.phase == "lower" and not place.posture.hinged
    assert place.hands_ahead == 0.0
    for k in range(1, 60):
        place.step(_obs(0.02 * k, boxes={"b1": box(0.45)}, hands=hands))
    assert place.hands_ahead == 0.0


def _stack_place(target_y: float) -> Place:
    """A Place onto a raised support, lowering, with the target ``target_y`` to the side."""
    hands = {"left": np.array([0.4, 0.14, 0.20]), "right": np.array([0.4, -0.14, 0.20])}
    held = BoxObservation("b1", np.array([0.40, 0.0, 0.85]), 0.0, np.full(3, 0.28))
    place = Place()
    params = PlaceParams("b1", (0.40, target_y, 0.0), support_height=0.45)
    place.start(_obs(boxes={"b1": held}, hands=hands), params)
    place.step(_obs(boxes={"b1": held}, hands=hands))
    assert place.phase == "lower"
    return place


def _pair(directive) -> tuple[float, float]:
    """The hand targets' midpoint sideways and the gap between them."""
    left, right = directive.hands["left"], directive.hands["right"]
    return (left[1] + right[1]) / 2, left[1] - right[1]


def test_place_moves_the_held_pair_sideways_together_until_it_is_on_target():
    # The pair has drifted 10 cm past a target 5 cm to the right: both targets move left
    # together, more the longer it stays off, within centre_limit; the squeeze is kept.
    config = PlaceConfig()
    place = _stack_place(-0.05)
    drifted = {"left": np.array([0.4, -0.01, 0.2]), "right": np.array([0.4, -0.29, 0.2])}
    mids = []
    for k in range(1, 40):
        mid, gap = _pair(place.step(_obs(0.02 * k, hands=drifted)))
        mids.append(mid)
        assert gap == pytest.approx(0.28 - 2 * place.grip.squeeze)
    assert -0.05 < mids[0] < mids[-1] <= -0.05 + config.centre_limit + 1e-9
    # on target, the pair is left where it is
    place = _stack_place(-0.05)
    held = {"left": np.array([0.4, 0.09, 0.2]), "right": np.array([0.4, -0.19, 0.2])}
    for k in range(1, 40):
        mid, _ = _pair(place.step(_obs(0.02 * k, hands=held)))
        assert mid == pytest.approx(-0.05, abs=0.002)  # (within_reach scales it a little)


def test_place_on_the_floor_leaves_the_held_pair_where_the_hinge_holds_it():
    # In the floor hinge the pair does not move sideways; an offset there only pushed the
    # box along the floor and the robot over (Hanoi nominal seed 1046 at 68fff72).
    held = BoxObservation("b1", np.array([0.4, 0.0, 0.85]), 0.0, np.full(3, 0.28))
    hands = {"left": np.array([0.4, 0.14, 0.20]), "right": np.array([0.4, -0.14, 0.20])}
    place = Place()
    place.start(_obs(boxes={"b1": held}, hands=hands), PlaceParams("b1", (0.4, -0.05, 0.0)))
    place.step(_obs(boxes={"b1": held}, hands=hands))
    assert place.phase == "lower" and place.posture.hinged
    for k in range(1, 40):
        mid, _ = _pair(place.step(_obs(0.02 * k, boxes={"b1": held}, hands=hands)))
        assert mid == pytest.approx(-0.05, abs=0.002)


def test_a_stance_point_stays_on_the_floor_as_the_pelvis_moves_and_turns():
    feet = {"left": np.array([0.0, 0.1, -0.75]), "right": np.array([0.0, -0.1, -0.75])}
    held = StancePoint.capture(_obs(feet=feet), np.array([0.4, 0.05, 0.2]), 0.1)
    # The pelvis 5 cm forwards and turned 0.1 rad left over the same feet
    turn, ahead = 0.1, 0.05
    c, s = math.cos(-turn), math.sin(-turn)
    moved = {
        side: np.array([c * (f[0] - ahead) - s * f[1], s * (f[0] - ahead) + c * f[1], f[2]])
        for side, f in feet.items()
    }
    point, yaw = held.in_base(_obs(feet=moved))
    x, y = 0.4 - ahead, 0.05
    assert point == pytest.approx([c * x - s * y, s * x + c * y, 0.2])
    assert yaw == pytest.approx(0.1 - turn)
    assert StancePoint.capture(_obs(), np.zeros(3), 0.0) is None  # no feet reported
    # A foot that stepped no longer marks the floor it marked
    stepped = {**feet, "left": feet["left"] + np.array([0.12, 0.0, 0.0])}
    assert held.in_base(_obs(feet=stepped)) is None


def test_place_holds_its_target_to_the_feet_while_lowering():
    # Traced (Hanoi DR seed 2039): 1.5 s into lowering the large box to the floor, a tower
    # tag moved the believed pose 6 cm; through it the target came 6 cm nearer, the hands
    # drew the box back, the pelvis swayed forwards to balance it (drawing the target in
    # further) and the box came down on a knee.  Held to the feet, a jump of the belief
    # leaves the hands where they were; a sway of the pelvis moves them back by as much.
    hands = {"left": np.array([0.4, 0.14, 0.20]), "right": np.array([0.4, -0.14, 0.20])}
    feet = {"left": np.array([0.0, 0.1, -0.75]), "right": np.array([0.0, -0.1, -0.75])}

    def seen(t, jump=0.0, sway=0.0):
        # the held box is seen where the hands hold it, relative to the believed pose
        box = BoxObservation("b1", np.array([0.4 + jump + sway, 0, 0.85]), 0.0, np.full(3, 0.28))
        over = {side: f - np.array([sway, 0.0, 0.0]) for side, f in feet.items()}
        return _obs(t, (jump + sway, 0.0, 0.0), {"b1": box}, hands=hands, feet=over)

    def hands_x(directive):
        return float(np.mean([hand[0] for hand in directive.hands.values()]))

    place = Place()
    place.start(seen(0.0), PlaceParams("b1", (0.4, 0.0, 0.0)))
    place.step(seen(0.0))
    assert place.phase == "lower"
    before = hands_x(place.step(seen(0.2)))
    assert hands_x(place.step(seen(0.22, jump=-0.06))) == pytest.approx(before, abs=1e-9)
    assert hands_x(place.step(seen(0.24, sway=0.05))) == pytest.approx(before - 0.05, abs=1e-9)


def test_place_on_the_floor_steps_back_before_a_large_box_would_meet_the_knees():
    # Traced (Hanoi DR seed 2057 at 15339b1): the large box's target 0.36 m ahead, within
    # the hands' slack but its near face 5.5 cm beyond the toes; it came down on the knees.
    size = np.array([0.345, 0.345, 0.34])
    hands = {"left": np.array([0.4, 0.17, 0.20]), "right": np.array([0.4, -0.17, 0.20])}
    held = BoxObservation("b3", np.array([0.4, 0.0, 0.80]), 0.0, size)

    def planned(target_x):
        place = Place()
        obs = _obs(boxes={"b3": held}, hands=hands)
        place.start(obs, PlaceParams("b3", (target_x, 0.0, 0.0)))
        place.step(obs)
        return place

    near = planned(0.36)
    assert near.phase == "approach"
    assert near.posture.hinged
    distance = standoff_distance(0.345, floor=True, placing=True)
    # the standoff leaves the largest box its full clearance from the toes
    assert distance - 0.345 / 2 - G1_BODY.toe_reach == pytest.approx(0.12)
    assert planned(distance).phase == "lower"


def test_place_opens_the_hands_about_the_box_where_they_hold_it():
    place = _stack_place(-0.05)
    held = {"left": np.array([0.4, 0.02, 0.2]), "right": np.array([0.4, -0.26, 0.2])}
    place._start_release(_obs(5.0, hands=held), np.array([0.40, -0.05, 0.2]), 0.0)
    directive = place._phase_release(_obs(5.9, hands=held))
    mid, gap = _pair(directive)
    assert mid == pytest.approx(-0.12)
    assert gap > 0.28  # outside both faces
    # and stands up, and steps back, with the open hands outside that box's faces
    open_mid, open_gap = _pair(Directive(hands=place._open_hands_forward()))
    assert open_mid == pytest.approx(-0.12) and open_gap > 0.28


def test_place_withdraw_from_drawn_in_hands_ends_where_it_would_from_the_standoff():
    place = Place()
    place.hands_distance = 0.40
    place.posture = posture_for(0.14, G1_BODY, 0.26)  # the floor's hip hinge
    withdraw = PlaceConfig().withdraw
    for x, end in ((0.36, 0.40 - withdraw), (0.44, 0.44 - withdraw)):
        place.release_at = (np.array([x, 0.0, 0.0]), 0.0, place.posture.hand_z)
        place.phase, place.since = "withdraw", 0.0
        directive = place._phase_withdraw(_obs(t=1.9))
        assert np.mean([hand[0] for hand in directive.hands.values()]) == pytest.approx(end)


def test_place_steps_in_when_the_hands_must_go_beyond_a_target_at_their_reach():
    # The box 6 cm behind the hand points (max_hands_ahead): the hands go 6 cm beyond the
    # target, which at 0.43 m is past the hinge's reach; the robot steps in by the lead.
    hands = {"left": np.array([0.4, 0.14, 0.20]), "right": np.array([0.4, -0.14, 0.20])}
    held = BoxObservation("b1", np.array([0.34, 0.0, 0.85]), 0.0, np.full(3, 0.28))
    place = Place()
    obs = _obs(boxes={"b1": held}, hands=hands)
    place.start(obs, PlaceParams("b1", (0.43, 0.0, 0.0)))
    place.step(obs)
    assert place.phase == "approach"
    lead = PlaceConfig().max_hands_ahead
    standoff = standoff_distance(0.28, floor=True, placing=True)
    assert place.approach.target[0] == pytest.approx(0.43 - standoff + lead)


def test_place_stands_back_for_a_box_held_far_ahead_of_the_hands():
    # Gripped near its back face, the box's centre is 15 cm ahead of the hand points: more
    # than forward_slack.  Where the robot stands, the hands would come 15 cm short of
    # the standoff, so it steps back by those 15 cm; from there the hands go 15 cm short
    # of the target, at the standoff, and the box lands on it.
    hands = {"left": np.array([0.4, 0.14, 0.20]), "right": np.array([0.4, -0.14, 0.20])}
    held = BoxObservation("b1", np.array([0.55, 0.0, 0.85]), 0.0, np.full(3, 0.28))
    place = Place()
    place.start(_obs(boxes={"b1": held}, hands=hands), PlaceParams("b1", (0.40, 0.0, 0.0)))
    place.step(_obs(boxes={"b1": held}, hands=hands))
    assert place.phase == "approach"
    standoff = standoff_distance(0.28, floor=True, placing=True)
    assert place.approach.target[0] == pytest.approx(0.40 - standoff - 0.15)
    far = standoff + 0.15  # the target, seen from where the robot stood back to
    place = Place()
    place.start(_obs(boxes={"b1": held}, hands=hands), PlaceParams("b1", (far, 0.0, 0.0)))
    directive = place.step(_obs(boxes={"b1": held}, hands=hands))
    assert place.phase == "lower", place.status.reason
    x = np.mean([hand[0] for hand in directive.hands.values()])
    assert x == pytest.approx(far - 0.15)


def test_place_steps_back_with_the_empty_hands_held_forwards():
    place = Place()
    obs = _obs()
    place.start(obs, PlaceParams("b1", (0.4, 0.0, 0.0)))
    place._back_from, place._back_length = (0.0, 0.0), 0.3
    place._enter("step back", obs)
    directive = place.step(obs)
    assert directive.velocity[0] < 0 and not directive.stand
    assert directive.hands == place._open_hands_forward()
    assert all(hand[0] >= place.grip.carry_forward for hand in directive.hands.values())


def test_place_on_the_floor_hinges_fully_with_the_pelvis_raised_for_higher_hands():
    from skills.place import full_hinge

    shallow = posture_for(0.30)  # hands 0.30 m up: mostly a squat, knees forwards
    assert shallow.hinged and shallow.base_pitch < G1_BODY.hinge_pitch
    full = full_hinge(shallow, G1_BODY, G1_BODY.nominal_height)
    assert full.base_pitch == pytest.approx(G1_BODY.hinge_pitch)
    assert full.shift == pytest.approx(G1_BODY.hinge_shift)  # the pelvis back, knees back
    assert full.base_height + full.hand_z == pytest.approx(0.30)  # the hands stay put
    assert full.base_height > G1_BODY.hinge_height  # straighter legs instead
    capped = full_hinge(posture_for(0.36), G1_BODY, 0.70)  # the hands 0.36 m up
    assert capped.base_height == pytest.approx(0.70)
    assert capped.base_pitch == pytest.approx(G1_BODY.hinge_pitch)
    assert capped.hand_z == pytest.approx(0.36 - 0.70)  # higher than the deep hinge's
    flatter = full_hinge(posture_for(0.30), G1_BODY, 0.70, max_pitch=1.4)
    assert flatter.base_pitch == pytest.approx(1.4)
    assert flatter.base_height + flatter.hand_z == pytest.approx(0.30)
    place = Place()
    held = BoxObservation("b1", np.array([0.4, 0.0, 0.85]), 0.0, np.full(3, 0.28))
    place.start(_obs(boxes={"b1": held}), PlaceParams("b1", (0.4, 0.0, 0.0)))
    place.step(_obs(boxes={"b1": held}))
    assert place.posture.hinged
    assert place.posture.base_pitch == pytest.approx(place.config.hinge_pitch_max)


class DriftingRobot(KinematicRobot):
    """A kinematic robot whose pose estimate is off by a constant shift once it moves; the box
    it sees is shifted the same way (relative poses stay exact, as with a tag in view)."""

    def __init__(self, box: BoxObservation, shift=(0.08, -0.05), **kwargs):
        super().__init__(**kwargs)
        self.box, self.shift = box, np.array([*shift, 0.0])

    def observe(self) -> Observation:
        offset = self.shift if self.t > 0.0 else np.zeros(3)
        seen = BoxObservation(
            self.box.name, self.box.pos + offset, self.box.yaw, self.box.size, True, 0.0
        )
        return _obs(self.t, tuple(self.pose + offset), boxes={"b1": seen})


@pytest.mark.parametrize("anchored", [False, True])
def test_goto_tied_to_a_seen_box_cancels_the_pose_estimates_drift(anchored):
    box = BoxObservation("b1", np.array([1.6, 0.0, 0.66]), 0.0, np.full(3, 0.24))
    target = (1.2, 0.0, 0.0)
    robot = DriftingRobot(box)
    status = run(GoTo(), robot, GoToParams(target, anchor="b1" if anchored else None))
    assert status.status is SkillStatus.SUCCESS
    true_error = math.dist(robot.pose[:2], target[:2])
    if anchored:
        assert true_error < 0.03  # the target followed the box, drift and all
    else:
        assert true_error > 0.07  # the believed pose arrived; the true one is off by the shift


class TumblingBoxRobot(KinematicRobot):
    """A kinematic robot that sees its anchor box's yaw read a quarter turn off every other
    detection (a cube rolled onto another face looks the same)."""

    def __init__(self, box: BoxObservation, **kwargs):
        super().__init__(**kwargs)
        self.box, self.reads = box, 0

    def observe(self) -> Observation:
        self.reads += 1
        yaw = self.box.yaw + (math.pi / 2 if self.reads % 2 else 0.0)
        seen = BoxObservation(self.box.name, self.box.pos, yaw, self.box.size, True, 0.0)
        return _obs(self.t, tuple(self.pose), boxes={"b1": seen})


def test_goto_follows_its_anchor_box_mod_a_quarter_turn():
    box = BoxObservation("b1", np.array([1.6, 0.0, 0.17]), 0.0, np.full(3, 0.33))
    target = (1.2, 0.0, 0.0)
    robot = TumblingBoxRobot(box)
    goto = GoTo()
    status = run(goto, robot, GoToParams(target, anchor="b1"))
    assert status.status is SkillStatus.SUCCESS
    assert math.dist(robot.pose[:2], target[:2]) < 0.05  # not swung round the box
    assert abs(wrap_angle(robot.pose[2])) < 0.1


class KnockedAnchorRobot(KinematicRobot):
    """A kinematic robot whose anchor box is seen 0.9 m off to the side from ``at`` s on
    (knocked off its stack onto the floor)."""

    def __init__(self, box: BoxObservation, at: float):
        super().__init__()
        self.box, self.at = box, at

    def observe(self) -> Observation:
        pos = self.box.pos + (np.array([0.0, 0.9, -0.3]) if self.t >= self.at else 0.0)
        seen = BoxObservation(self.box.name, pos, self.box.yaw, self.box.size, True, 0.0)
        return _obs(self.t, tuple(self.pose), boxes={"b1": seen})


def test_goto_does_not_follow_its_anchor_box_when_the_box_itself_moved():
    box = BoxObservation("b1", np.array([2.0, 0.0, 0.47]), 0.0, np.full(3, 0.3))
    target = (1.6, 0.0, 0.0)
    robot = KnockedAnchorRobot(box, at=3.0)
    status = run(GoTo(), robot, GoToParams(target, anchor="b1"))
    assert status.status is SkillStatus.SUCCESS
    assert math.dist(robot.pose[:2], target[:2]) < 0.05  # where the stack is, not the box


def test_wrap_quarter_is_the_offset_from_the_nearest_quarter_turn():
    assert wrap_quarter(math.radians(100.0)) == pytest.approx(math.radians(10.0))
    assert wrap_quarter(math.radians(-50.0)) == pytest.approx(math.radians(40.0))


def _loaded(t: float, total: float) -> Observation:
    obs = _obs(t)
    obs.proprio.foot_force = {"left": total / 2, "right": total / 2}
    return obs


def test_place_tells_the_box_rests_from_the_feet_staying_unloaded():
    place = Place()
    place.phase, place.since = "lower", 0.0
    for k in range(25):  # the first 0.5 s of lowering: the load with the box held
        assert not place._support_took_load(_loaded(0.02 * k, 360.0 + (k % 3)))
    assert not place._support_took_load(_loaded(1.0, 350.0))  # sway, not a support
    # A one-tick dip (a foot's impact) is not the box resting; the load must stay low.
    assert not place._support_took_load(_loaded(1.1, 295.0))
    assert not place._support_took_load(_loaded(1.12, 355.0))
    assert not place._support_took_load(_loaded(1.2, 330.0))  # the floor took the box ...
    assert not place._support_took_load(_loaded(1.26, 330.0))
    assert place._support_took_load(_loaded(1.3, 331.0))  # ... and keeps it, 0.1 s on
    # Without foot force sensors there is no such signal.
    assert not Place()._support_took_load(_obs(1.2))


def _held_over(t: float, total: float, bottom: float, up=(0.0, 0.0, 1.0)) -> Observation:
    """Feet carrying ``total`` N; the held b1 (0.3 m cube) seen fresh, its bottom at ``bottom``."""
    obs = _loaded(t, total)
    box = BoxObservation("b1", np.array([0.4, 0.0, bottom + 0.15]), 0.0, np.full(3, 0.3))
    obs.boxes["b1"] = dataclasses.replace(box, age=0.0, up=up)
    return obs


def _placing_onto_b2(load: float = 360.0) -> Place:
    """A Place of b1 onto b2 (top at 0.30 m) past its load window, the feet at ``load`` N."""
    place = Place()
    place.params = PlaceParams("b1", (0.4, 0.0, 0.0), onto="b2")
    place.support = 0.30
    place.phase, place.since = "lower", 0.0
    for k in range(25):
        place._support_took_load(_loaded(0.02 * k, load))
    place.phase = "descend"
    return place


def test_onto_a_box_seen_high_above_it_lag_and_a_small_unload_are_not_resting():
    place = _placing_onto_b2()
    # 10 cm up: a 25 N lighter stance (the body coming down) and lagging hands are not a
    # support (traced: b1 let go 10 cm above b2)
    for k in range(10):
        assert not place._rests(_held_over(1.0 + 0.02 * k, 335.0, 0.40), lagging=True)
    # a firm unload is, at any height
    for k in range(10):
        resting = place._rests(_held_over(1.2 + 0.02 * k, 240.0, 0.40), lagging=False)
    assert resting
    # seen down on b2 (a 5 mm gap), the same small cues count
    place = _placing_onto_b2()
    for k in range(5):
        place._rests(_held_over(1.0 + 0.02 * k, 360.0, 0.305), lagging=False)
    assert place._rests(_held_over(1.1, 360.0, 0.305), lagging=True)


def test_onto_a_box_seen_high_lagging_hands_that_stopped_coming_down_let_go():
    def lagging_at(place, t, hand_z):
        obs = _held_over(t, 360.0, 0.36)  # 6 cm above b2
        obs.diagnostics.hands.update({"left": (0.4, 0.15, hand_z), "right": (0.4, -0.15, hand_z)})
        return place._rests(obs, lagging=True)

    # coming down at 2 cm/s: the lag is the hands' tracking, not a support
    place = _placing_onto_b2()
    assert not any(lagging_at(place, 1.0 + 0.02 * k, -0.02 - 0.0004 * k) for k in range(40))
    # not yet come down at the descent's start: no stall (traced: let go 8.6 cm up)
    place = _placing_onto_b2()
    assert not any(lagging_at(place, 1.0 + 0.02 * k, -0.02) for k in range(20))
    # held up (on the hips, traced) after coming down 6 cm: 0.3 s on, the lag counts
    place = _placing_onto_b2()
    assert not any(lagging_at(place, 1.0 + 0.02 * k, -0.02 - 0.004 * k) for k in range(15))
    held = [lagging_at(place, 1.3 + 0.02 * k, -0.08) for k in range(20)]
    assert not any(held[:15]) and all(held[16:])


def test_a_tilted_box_is_judged_by_its_lowest_corner():
    place = _placing_onto_b2()
    tilt = math.radians(15.0)
    up = (math.sin(tilt), 0.0, math.cos(tilt))
    # its centre-line bottom 4 cm up; tilted 15 deg, a corner is on b2
    for k in range(5):
        place._rests(_held_over(1.0 + 0.02 * k, 360.0, 0.34, up), lagging=False)
    assert place._rests(_held_over(1.1, 360.0, 0.34, up), lagging=True)
    level = _placing_onto_b2()
    for k in range(6):
        assert not level._rests(_held_over(1.0 + 0.02 * k, 360.0, 0.34), lagging=True)


def _descend_onto_b2(bottom_above: float, until: float) -> tuple[Place, list[float]]:
    """Run Place's descent onto b2 with b1 seen ``bottom_above`` m over b2 throughout and
    the hands where they were sent; the hands' height sent each tick, till ``until`` s."""
    place = _placing_onto_b2()
    place.posture = posture_for(0.45)
    place.phase, place.since = "descend", 0.0
    hands, heights = {}, []
    t = 0.0
    while place.phase == "descend" and t < until:
        obs = _held_over(t, 360.0, place.support + bottom_above)
        obs.diagnostics.hands.update(
            hands or {"left": (0.4, 0.15, 0.0), "right": (0.4, -0.15, 0.0)}
        )
        directive = place._phase_descend(obs)
        hands = dict(directive.hands)
        heights.append(float(np.mean([z for _, _, z in hands.values()])))
        t += 0.02
    return place, heights


def test_a_box_still_seen_above_the_stack_is_lowered_further_before_it_is_let_go():
    place, heights = _descend_onto_b2(0.05, until=10.0)
    assert place.phase == "release"
    ticks = len(heights)
    assert 5.5 < ticks * 0.02 < 6.2  # the descent's 4 s and up to 2 s more
    planned_end = heights[int(3.3 / 0.02)]
    assert heights[-1] < planned_end - 0.03  # the hands went on down, 4 cm at most
    assert heights[-1] > planned_end - 0.045
    # seen down on b2, the descent ends on time, the hands no lower than planned
    place, heights = _descend_onto_b2(0.005, until=10.0)
    assert place.phase == "release"
    assert 3.9 < len(heights) * 0.02 < 4.2
    assert min(heights) > heights[int(3.3 / 0.02)] - 0.005


def test_on_the_floor_lag_counts_as_resting_whatever_is_seen():
    place = _placing_onto_b2()
    place.params = PlaceParams("b1", (0.4, 0.0, 0.0))
    place.support = 0.0
    assert place._rests(_held_over(1.0, 360.0, 0.10), lagging=True)


def test_a_success_counts_once_the_controller_says_settled():
    from dataclasses import replace

    from skills.base import FINISH_SETTLED, FINISH_WAIT, Skill
    from wbc.directive import Directive

    class Done(Skill):
        def _start(self, obs, params):
            pass

        def _step(self, obs):
            self.succeed(obs)
            return Directive(stand=True)

    def obs_at(t, settled):
        obs = _obs(t)
        return replace(obs, diagnostics=replace(obs.diagnostics, settled=settled))

    skill = Done()
    skill.start(obs_at(0.0, False), None)
    t = 0.0
    for _ in range(100):  # 2 s unsettled: the work is done, the success waits
        skill.step(obs_at(t, False))
        t += 0.02
    assert skill.succeeded and skill.status.status is SkillStatus.RUNNING
    while skill.status.status is SkillStatus.RUNNING:
        skill.step(obs_at(t, True))
        t += 0.02
    assert 2.0 + FINISH_SETTLED <= t <= 2.0 + FINISH_SETTLED + 0.05
    # never settled: the success counts after FINISH_WAIT
    skill.start(obs_at(0.0, False), None)
    t = 0.0
    while skill.status.status is SkillStatus.RUNNING:
        skill.step(obs_at(t, False))
        t += 0.02
    assert FINISH_WAIT <= t <= FINISH_WAIT + 0.05


def test_place_lets_go_holding_the_body_where_it_is():
    from dataclasses import replace

    from skills.reach import Posture

    hands = {"left": np.array([0.4, 0.15, -0.2]), "right": np.array([0.4, -0.15, -0.2])}
    obs = _obs(3.0, hands=hands)
    # the ramp into a straight-legged hinge has not arrived: measured 0.7 rad, 0.75 m
    obs = replace(obs, diagnostics=replace(obs.diagnostics, torso_pitch=0.7, base_height=0.75))
    place = Place()
    place.posture = Posture(base_height=0.757, base_pitch=1.6, hand_z=-0.3)
    place._start_release(obs, np.array([0.45, 0.0, -0.2]), 0.0)
    assert place.phase == "release"
    assert place.posture.base_pitch == pytest.approx(0.7)  # no further bent over
    assert place.posture.base_height == pytest.approx(0.757)  # no lower than asked
    # arrived (or beyond): the target posture stands
    place.posture = Posture(base_height=0.60, base_pitch=0.5, hand_z=-0.3)
    place._start_release(obs, np.array([0.45, 0.0, -0.2]), 0.0)
    assert place.posture.base_pitch == pytest.approx(0.5)
    assert place.posture.base_height == pytest.approx(0.75)  # not pushed lower than now


def test_hand_servo_integrates_a_jumping_target_no_faster_than_its_band():
    servo = HandServo(gain=1.5, limit=0.08, band=0.03)
    measured = {"left": np.array([0.5, 0.15, -0.30])}
    for k in range(6):  # 0.1 s of a target 0.5 m above the hand
        servo.command(_obs(t=0.02 * k, hands=measured), {"left": (0.5, 0.15, 0.20)})
    assert 0.0 < servo.offset["left"][2] <= 1.5 * 0.03 * 0.1 + 1e-9


def test_pickup_lift_brings_a_floor_box_up_with_the_body_not_ahead_of_it():
    pickup = Pickup()
    pickup.posture = posture_for(0.20, G1_BODY, 0.30)
    assert pickup.posture.hinged
    pickup.grasp = BoxGrasp(np.array([0.5, 0.0, 0.20]), 0.0, 0.30, 0.30, 0.30)
    start = _obs(t=10.0)
    pickup._enter("lift", start)
    grip_z = pickup.posture.hand_z + pickup._raise_height
    heights = []
    for t in (10.1, 10.0 + 0.45 * pickup.config.lift_time):
        hands = pickup._phase_lift(_obs(t=t)).hands
        heights.append(hands["left"][2] - pickup.servo.offset["left"][2])
    assert heights[0] < grip_z + 0.02  # 0.1 s in: still about where the hands took it
    assert heights[1] == pytest.approx(pickup.grip.carry_height_hinge)  # up with the body


def test_pickup_lift_draws_a_squat_taken_box_in_as_the_body_rises():
    # A mid-stack box gripped 0.49 m ahead in the squat: the hands are in to the squeeze
    # reach when the body is up, not at full stretch until the draw-in.
    pickup = Pickup()
    pickup.posture = posture_for(0.48, G1_BODY, 0.30)
    assert not pickup.posture.hinged
    pickup.grasp = BoxGrasp(np.array([0.49, 0.0, 0.48]), 0.0, 0.30, 0.30, 0.30)
    pickup.palm_pitch = pickup.grip.palm_pitch_squat  # as _phase_perceive sets it
    pickup._enter("lift", _obs(t=10.0))
    ahead = []
    for share in (0.02, 0.25, 0.45):
        hands = pickup._phase_lift(_obs(t=10.0 + share * pickup.config.lift_time)).hands
        ahead.append(hands["left"][0])
    assert ahead[0] == pytest.approx(0.49, abs=0.005)  # still where the hands took it
    assert ahead[0] > ahead[1] > ahead[2]
    assert ahead[2] == pytest.approx(pickup.config.squeeze_reach, abs=0.002)  # up: drawn in


def test_place_after_an_approach_takes_a_target_the_hands_just_reach():
    held = BoxObservation("b1", np.array([0.4, 0.0, 0.90]), 0.0, np.full(3, 0.30))
    place = Place()
    place.start(_obs(boxes={"b1": held}), PlaceParams("b1", (0.44, 0.0, 0.0)))
    place.step(_obs(boxes={"b1": held}))
    reach = place.posture.reach_from_standing()
    assert reach - place.config.reach_margin < 0.44 <= reach
    assert place.phase == "approach"  # first time: step in to the standoff
    place._enter("plan", _obs(boxes={"b1": held}))  # as an approach that arrived does
    place.step(_obs(boxes={"b1": held}))
    assert place.status.status is SkillStatus.RUNNING, place.status.reason
    assert place.phase == "lower"


def _floor_pickup_lowering(box_y: float = 0.0) -> tuple[Pickup, BoxObservation]:
    """A Pickup of a floor box square ahead, stepped through to its lowering."""
    ahead = standoff_distance(0.27, floor=True)
    box = BoxObservation("b1", np.array([ahead, box_y, 0.14]), 0.0, np.full(3, 0.27))
    pickup = Pickup()
    obs = _obs(boxes={"b1": box})
    pickup.start(obs, PickupParams("b1"))
    for _ in range(3):
        pickup.step(obs)
    return pickup, box


def test_a_floor_box_off_centre_is_stepped_square_in_front_of_before_the_hinge():
    # 6 cm to the side: a stacked box's hands make that up, a floor box's far hand came
    # down on its top (Hanoi DR seeds 1020, 1028).
    pickup, _ = _floor_pickup_lowering(box_y=-0.06)
    assert pickup.phase == "approach"
    ahead = standoff_distance(0.27)
    stacked = BoxObservation("b1", np.array([ahead, -0.06, 0.66]), 0.0, np.full(3, 0.27))
    squat = Pickup()
    obs = _obs(boxes={"b1": stacked})
    squat.start(obs, PickupParams("b1"))
    for _ in range(3):
        squat.step(obs)
    assert squat.phase == "lower"


def test_a_hand_held_up_by_the_box_top_while_the_other_goes_down_fails_the_pickup():
    pickup, box = _floor_pickup_lowering()
    assert pickup.phase == "lower" and pickup.posture.hinged
    level = {"left": np.array([0.4, 0.17, -0.35]), "right": np.array([0.4, -0.17, -0.36])}
    t = 0.1
    for _ in range(20):  # together, within 1 cm: it goes on
        pickup.step(_obs(t, boxes={"b1": box}, hands=level))
        t += 0.02
    assert not pickup.status.done
    blocked = {"left": np.array([0.4, 0.17, -0.42]), "right": np.array([0.4, -0.17, -0.34])}
    pickup.step(_obs(t, boxes={"b1": box}, hands=blocked))
    assert not pickup.status.done  # not at once: it must stay so
    for _ in range(6):
        t += 0.02
        directive = pickup.step(_obs(t, boxes={"b1": box}, hands=blocked))
    assert pickup.status.status is SkillStatus.FAILURE
    assert "right hand came down on box b1's top" in pickup.status.reason
    assert directive.base_pitch is None and not directive.hands  # stands up, hands let go


def _stack_top_pickup(centre_z: float) -> tuple[Pickup, list[tuple[str, float, Directive]]]:
    """Run a Pickup of a box on a stack's top, centre ``centre_z`` up, with a stand-in
    that walks as commanded and holds the box where the hands are sent; the phase, the
    pelvis's x and the directive of every tick."""
    width = 0.27
    ahead = standoff_distance(width)
    pickup = Pickup()
    pose = np.zeros(3)
    box = BoxObservation("b1", np.array([ahead, 0.0, centre_z]), 0.0, np.full(3, width))
    grip = pickup.grip
    held = {"left": np.array([0.4, width / 2 + grip.palm_offset, 0.2])}
    held["right"] = held["left"] * np.array([1.0, -1.0, 1.0])
    stack = Obstacle("l1", ahead, 0.0, 0.25)
    obs = _obs(boxes={"b1": box}, obstacles=[stack])
    pickup.start(obs, PickupParams("b1"))
    log = []
    t = 0.0
    while not pickup.status.done and t < 60.0:
        directive = pickup.step(obs)
        log.append((pickup.phase, float(pose[0]), directive))
        if not directive.stand and directive.velocity is not None:
            pose[0] += 0.02 * directive.velocity[0]
        if directive.hands and pickup.phase not in ("perceive", "approach", "lower", "reach"):
            # The box goes where the hands are sent, at the palms' spacing.
            z = float(np.mean([h[2] for h in directive.hands.values()]))
            box = BoxObservation("b1", np.array([pose[0] + 0.4, 0.0, 0.75 + z]), 0.0, box.size)
            held = {s: np.array([0.4, h[1], z]) for s, h in held.items()}
        t += 0.02
        obs = _obs(t, tuple(pose), boxes={"b1": box}, obstacles=[stack], hands=held)
    return pickup, log


def test_a_box_lifted_off_a_tall_stack_is_backed_away_with_before_it_comes_down():
    # 4-box Hanoi seed 0: brought down to the carry height at the stack, b1 met b2's top.
    pickup, log = _stack_top_pickup(1.09)
    assert pickup.status.status is SkillStatus.SUCCESS, pickup.status.reason
    phases = [phase for phase, _, _ in log]
    assert "back out" in phases and "let down" in phases
    backing = [(x, d) for phase, x, d in log if phase == "back out"]
    start_x = backing[0][0]
    lifted = min(h[2] for h in backing[0][1].hands.values())
    carry = PickupConfig().back_out_drop + GripConfig().carry_height
    assert lifted > carry  # held high while walking back
    assert all(min(h[2] for h in d.hands.values()) >= lifted - 0.02 for _, d in backing)
    assert all(d.velocity[0] < 0 for _, d in backing if not d.stand)
    let_down_x = next(x for phase, x, _ in log if phase == "let down")
    assert start_x - let_down_x >= PickupConfig().back_out - 0.03
    final = log[-1][2]
    assert max(h[2] for h in final.hands.values()) == pytest.approx(GripConfig().carry_height)


def test_a_three_box_stack_top_is_lifted_without_backing_away():
    pickup, log = _stack_top_pickup(0.80)
    assert pickup.status.status is SkillStatus.SUCCESS, pickup.status.reason
    assert not {"back out", "let down"} & {phase for phase, _, _ in log}
    assert all(x == 0.0 for _, x, _ in log)


def _carry_to_stack(tops: list[float]) -> GoToWithBox:
    """A GoToWithBox started holding a 0.28 m box at the carry height, its target the
    standoff of a stack whose boxes' tops are ``tops`` (m)."""
    grip = GripConfig()
    box_z = 0.75 + grip.carry_height  # held at its centre
    held = {
        "b1": BoxObservation("b1", np.array([0.4, 0.0, box_z]), 0.0, np.full(3, 0.28)),
    }
    bottom = 0.0
    for i, top in enumerate(tops):
        centre = np.array([2.4, 0.0, (bottom + top) / 2])
        held[f"s{i}"] = BoxObservation(f"s{i}", centre, 0.0, np.full(3, top - bottom))
        bottom = top
    hands = {
        "left": np.array([0.4, 0.18, grip.carry_height]),
        "right": np.array([0.4, -0.18, grip.carry_height]),
    }
    carry = GoToWithBox()
    obs = _obs(boxes=held, hands=hands)
    carry.start(obs, GoToWithBoxParams((2.0, 0.0, 0.0), "b1", 0.28, 0.28))
    return carry


def test_a_box_carried_to_a_stack_taller_than_it_clears_is_raised_over_it():
    # 4-box Hanoi's last move: b1 onto three boxes whose top is ~0.95 m up; carried at
    # the carry height its bottom is ~0.81 m up.
    carry = _carry_to_stack([0.34, 0.66, 0.96])
    grip = GripConfig()
    bottom = G1_BODY.nominal_height + grip.carry_height - 0.14  # standing, held at its centre
    assert carry.lift == pytest.approx(0.96 + grip.tall_stack_margin - bottom, abs=1e-6)
    start = carry.arms(_obs(0.0))["hands"]["left"][2]
    raised = carry.arms(_obs(5.0))["hands"]["left"][2]
    assert start == pytest.approx(GripConfig().carry_height)
    assert raised == pytest.approx(GripConfig().carry_height + carry.lift)
    # Three-box Hanoi's stacks of two: the box clears them at the carry height.
    assert _carry_to_stack([0.34, 0.66]).lift == 0.0
    # A two-box stack 2.3 cm below the held box's bottom: it passed 1.3 cm above it, held
    # lower than planned, and pushed its top box 20 cm over (Hanoi DR seed 2015).
    near = _carry_to_stack([0.35, bottom - 0.023])
    assert near.lift == pytest.approx(grip.tall_stack_margin - 0.023, abs=1e-6)
