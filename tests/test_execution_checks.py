"""Preconditions, effects and grounding of ground actions over symbolic states."""

import math

import pytest

from hanoi_tamp.execution.checks import apply_action, effect_failure, precondition_failure
from hanoi_tamp.execution.grounding import ground, simple_standoff
from hanoi_tamp.execution.world import BoxView, WorldView
from hanoi_tamp.planning import GroundAction, SymbolicState, hanoi_problem, plan

A = GroundAction


def state(**towers):
    return SymbolicState(["b1", "b2", "b3"], towers, "l1")


def test_every_step_of_a_valid_plan_passes_its_preconditions():
    current = SymbolicState.hanoi(3)
    for action in plan(hanoi_problem(3), planner="recursion").plan.actions:
        assert precondition_failure(action, current) is None, action
        current = apply_action(action, current)
    assert current.towers["l3"] == ["b3", "b2", "b1"]


@pytest.mark.parametrize(
    ("action", "needle"),
    [
        (A("unstack", ("b2", "b3", "l1")), "not on top"),
        (A("pickup", ("b1", "l1")), "not on the floor"),
        (A("unstack", ("b1", "b3", "l1")), "stands on b2"),
        (A("putdown", ("b1", "l1")), "holds nothing"),
        (A("pickup", ("b1", "l2")), "robot is at l1"),
        (A("locomotion", ("l1", "nowhere")), "not perceived"),
    ],
)
def test_failed_preconditions_say_why(action, needle):
    s = state(l1=["b3", "b2", "b1"], l2=[], l3=[])
    reason = precondition_failure(action, s)
    assert reason is not None and needle in reason


def test_stack_obeys_the_size_rule_given():
    s = SymbolicState(["b1", "b2", "b3"], {"l1": ["b1"], "l2": ["b2"]}, "l1", "b3")
    action = A("stack", ("b3", "b1", "l1"))
    assert "size rule" in precondition_failure(action, s)
    assert precondition_failure(action, s, rule={("b3", "b1")}) is None


def test_locomotion_does_not_require_robot_at_from():
    s = state(l1=["b3", "b2", "b1"], l2=[], l3=[])
    assert precondition_failure(A("locomotion", ("l3", "l2")), s) is None


def test_effect_check_sees_a_box_knocked_off_elsewhere():
    before = SymbolicState(["b1", "b2"], {"l1": ["b2", "b1"], "l2": []}, "l1")
    action = A("unstack", ("b1", "b2", "l1"))
    expected = apply_action(action, before)
    observed = SymbolicState(["b1", "b2"], {"l1": [], "l2": [], "spot-b2": ["b2"]}, "l1", "b1")
    reason = effect_failure(expected, observed, action)
    assert "l1 has []" in reason and "spot-b2" in reason
    assert effect_failure(expected, expected, action) is None


def _view(holding=None):
    towers = {"l1": ["b2"], "l2": [] if holding else ["b1"]}
    s = SymbolicState(["b1", "b2"], towers, "l1", holding, ["origin"])
    boxes = {
        "b1": BoxView("b1", (0.3, 0.0, 0.9), 0.0, (0.27, 0.28, 0.26)),
        "b2": BoxView("b2", (2.0, 0.0, 0.15), 0.1, (0.33, 0.34, 0.3)),
    }
    locations = {"l1": (2.0, 0.0, 0.0), "l2": (0.0, 2.0, 1.57), "origin": (0.0, 0.0, 0.0)}
    return WorldView(0.0, s, (0.0, 0.0, 0.0), locations, boxes)


def test_grounding_maps_actions_to_skills_and_params():
    view = _view(holding="b1")
    walk = ground(A("locomotion", ("origin", "l1")), view, [A("stack", ("b1", "b2", "l1"))])
    assert walk.kind == "goto_with_box"
    assert walk.params["box"] == "b1"
    # The standoff accounts for the widest box of the stack: b2, 0.34 m deep.
    assert walk.params["target"][0] == pytest.approx(2.0 - (0.25 + 0.17), abs=1e-3)
    place = ground(A("stack", ("b1", "b2", "l1")), view)
    assert place.kind == "place" and place.params["onto"] == "b2"
    assert place.params["location"] == (2.0, 0.0, 0.1)  # the under box's perceived pose
    assert place.releases == "b1"
    put = ground(A("putdown", ("b1", "l2")), view)
    assert put.params["location"] == (0.0, 2.0, 1.57) and put.params["onto"] is None
    empty = _view()
    assert ground(A("locomotion", ("l1", "origin")), empty).params["target"] == (0.0, 0.0, 0.0)
    pick = ground(A("unstack", ("b2", "b3", "l1")), empty)
    assert pick.kind == "pickup" and pick.grasps == "b2"


def test_walk_to_a_stack_keeps_clear_of_a_bottom_box_set_down_short_of_its_tower():
    from skills.body import G1_BODY
    from skills.standoff import TOE_CLEARANCE, standoff_pose

    # b2 came to rest 12 cm short of l1 (towards the robot), b1 stands on it, turned 5 deg.
    s = SymbolicState(["b1", "b2"], {"l1": ["b2", "b1"], "l2": []}, "origin", None, ["origin"])
    boxes = {
        "b1": BoxView("b1", (1.92, 0.0, 0.45), 0.09, (0.26, 0.26, 0.26)),
        "b2": BoxView("b2", (1.88, 0.0, 0.15), 0.0, (0.30, 0.30, 0.30)),
    }
    locations = {"l1": (2.0, 0.0, 0.0), "l2": (0.0, 2.0, 0.0), "origin": (0.0, 0.0, 0.0)}
    view = WorldView(0.0, s, (0.0, 0.0, 0.0), locations, boxes)
    walk, unstack = A("locomotion", ("origin", "l1")), A("unstack", ("b1", "b2", "l1"))
    call = ground(walk, view, [unstack], standoff_pose)
    x, y, yaw = call.params["target"]
    assert yaw == pytest.approx(0.09, abs=1e-3)  # square to the box the hands will take
    toes_to_b2 = (1.88 - 0.15) - (x + G1_BODY.toe_reach)
    assert toes_to_b2 == pytest.approx(TOE_CLEARANCE, abs=0.01)
    # What the tower's mark alone gives: the toes at b2's face.
    x_mark, _, _ = standoff_pose((2.0, 0.0), 0.0, 0.30, (0.0, 0.0))
    assert (1.88 - 0.15) - (x_mark + G1_BODY.toe_reach) < 0.01


def test_standoff_faces_the_stack():
    x, y, yaw = simple_standoff((2.0, 0.0), 0.0, (0.3, 0.3, 0.3), (0.0, 0.0))
    assert (x, y, yaw) == pytest.approx((1.6, 0.0, 0.0))


def test_a_walk_to_a_stack_stands_at_a_face_another_stack_does_not_crowd():
    from skills.standoff import CROWDED_GAP, standoff_pose

    # l1 and l2 0.94 m apart (as in Hanoi seed 1012); the robot at l2's standoff facing l1.
    s = SymbolicState(["b1", "b2"], {"l1": ["b2"], "l2": ["b1"]}, "l2", None, ["origin"])
    boxes = {
        "b1": BoxView("b1", (2.94, 0.0, 0.15), 0.0, (0.28, 0.28, 0.28)),
        "b2": BoxView("b2", (2.0, 0.0, 0.15), 0.0, (0.30, 0.30, 0.30)),
    }
    locations = {"l1": (2.0, 0.0, 0.0), "l2": (2.94, 0.0, 0.0), "origin": (0.0, 0.0, 0.0)}
    view = WorldView(0.0, s, (2.5, 0.0, math.pi), locations, boxes)
    walk = A("locomotion", ("l2", "l1"))
    x, y, yaw = ground(walk, view, [A("pickup", ("b2", "l1"))], standoff_pose).params["target"]
    # The face towards the robot would put the pelvis in the gap, 0.29 m from b1's disc.
    b1_disc = 0.5 * math.hypot(0.28, 0.28)
    assert math.dist((x, y), (2.94, 0.0)) - b1_disc >= CROWDED_GAP
    assert abs(math.cos(yaw)) < 1e-3  # a side face: turned a quarter from the nearest
    # Without the other stack the nearest face is still the one taken.
    alone = standoff_pose((2.0, 0.0), 0.0, 0.30, (2.5, 0.0))
    assert abs(alone[2]) == pytest.approx(math.pi) and alone[0] > 2.0
