"""The executor's decisions in the symbolic stand-in world: success, replans, budget, falls."""

import math

import py_trees
import pytest

from hanoi_tamp.errors import InvalidPlanError, UnsolvableError
from hanoi_tamp.execution import (
    EpisodeGoal,
    ExecutionConfig,
    Executor,
    Fault,
    SymbolicWorld,
    build_tree,
    symbolic_skills,
    tree_text,
)
from hanoi_tamp.planning import (
    GroundAction,
    SymbolicPlan,
    SymbolicState,
    hanoi_problem,
    load_problem,
    plan,
)
from hanoi_tamp.world.instance import sample_instance
from tests.conftest import DOMAINS

INSTANCE = sample_instance(0)


def run(
    faults=(),
    max_replans=3,
    goal=None,
    plan_given=None,
    instance=INSTANCE,
    planner="pyperplan",
    **config,
):
    world = SymbolicWorld.from_instance(instance, list(faults))
    records = []
    executor = Executor(
        world,
        goal or EpisodeGoal.from_problem(hanoi_problem(3)),
        symbolic_skills(world),
        ExecutionConfig(max_replans=max_replans, planner=planner, **config),
        listeners=[records.append],
        plan_given=plan_given,
    )
    return executor.run(), records, world


def of(records, kind):
    return [r for r in records if r.type == kind]


def test_nominal_hanoi_3_reaches_the_goal():
    result, records, world = run()
    assert result.success, result.reason
    assert result.moves_completed == 7 and result.actions_completed == 28
    assert world.stacks["l3"] == ["b3", "b2", "b1"]
    assert result.replans == [] and len(result.skills) == 28
    assert {s.kind for s in result.skills} == {"goto", "goto_with_box", "pickup", "place"}
    assert result.sim_time > 50  # the stand-in skills take simulated time
    assert records[-1].type == "summary" and of(records, "plan")[0].reason == "initial"


def test_skill_failure_replans_and_recovers():
    result, records, world = run([Fault("pickup", 2, "fail", reason="grasp slipped")])
    assert result.success
    assert [r.cause for r in result.replans] == ["skill"]
    assert "grasp slipped" in result.replans[0].detail
    failed = [s for s in result.skills if s.outcome == "failure"]
    assert len(failed) == 1 and failed[0].kind == "pickup"
    assert len(of(records, "plan")) == 2


def test_a_failed_pickup_walks_up_to_the_tower_again_before_the_next_try():
    result, _, _ = run([Fault("pickup", 2, "fail", reason="box out of the hands' range")])
    assert result.success
    kinds = [s.kind for s in result.skills]
    failed = next(i for i, s in enumerate(result.skills) if s.outcome == "failure")
    # The replan does not count the robot as at the tower it failed at: it walks up again.
    assert kinds[failed + 1 : failed + 3] == ["goto", "pickup"]
    assert result.skills[failed + 1].action.endswith(result.skills[failed].action.split()[-1])


def test_a_directive_the_controller_refuses_fails_the_skill_and_replans():
    result, records, world = run([Fault("pickup", 1, "refuse")])
    assert result.success, result.reason
    failed = [s for s in result.skills if s.outcome == "failure"]
    assert [s.kind for s in failed] == ["pickup"]
    assert "controller refused" in failed[0].reason and "beyond reach" in failed[0].reason
    assert [r.cause for r in result.replans] == ["skill"]


def test_skill_that_reports_success_without_effect_is_caught_by_the_effect_check():
    result, _, world = run([Fault("place", 1, "no_effect")])
    assert result.success
    assert result.replans[0].cause == "effect"
    assert "holding b1, expected nothing" in result.replans[0].detail


def test_box_knocked_off_is_picked_up_again_after_a_replan():
    result, records, world = run([Fault("place", 3, "knock", box="b3")])
    assert result.success, result.reason
    assert world.stacks["l3"] == ["b3", "b2", "b1"] and not world.loose
    replanned = of(records, "plan")[1]
    assert any(a == {"pickup": ["b3", "spot-b3"]} for a in replanned.actions)
    assert any(e.kind == "collapse" for e in result.events)


def test_dropped_box_during_carry_is_recovered():
    result, _, world = run([Fault("goto_with_box", 1, "drop")])
    assert result.success
    assert result.replans[0].cause == "skill"
    assert world.stacks["l3"] == ["b3", "b2", "b1"]


def test_a_replan_after_a_drop_takes_the_fewest_moves():
    # Dropped on the sixth carry: a satisficing replan took 10 moves in all, the optimal 7.
    faults = [Fault("goto_with_box", 6, "drop")]
    fewest, records, _ = run(faults)
    satisficing, _, _ = run(faults, optimal_up_to_boxes=0)
    assert fewest.success and satisficing.success
    assert [r.planner for r in of(records, "plan")] == ["pyperplan-opt"] * 2
    assert fewest.moves_completed < satisficing.moves_completed


def test_precondition_failure_waits_then_replans():
    world = SymbolicWorld.from_instance(INSTANCE)
    records = []
    config = ExecutionConfig(condition_wait=0.5)
    goal = EpisodeGoal.from_problem(hanoi_problem(3))
    executor = Executor(world, goal, symbolic_skills(world), config, listeners=[records.append])
    executor.ctx.obs = world.start()
    # A plan whose first step cannot run: the robot stands at the origin, not at l1.
    executor.plans = 1
    executor._install(SymbolicPlan([GroundAction("unstack", ("b1", "b2", "l1"))]))
    result = executor._loop()
    assert result.success
    assert result.replans[0].cause == "precondition"
    assert "robot is at origin, not at l1" in result.replans[0].detail
    # It waited condition_wait (plus the settle time) before replanning.
    assert result.replans[0].time == pytest.approx(0.5, abs=0.03)
    ends = of(records, "action_end")
    assert ends[0].outcome == "failure" and ends[0].stage == "precondition"


def test_replan_budget_exhausted_ends_the_episode():
    faults = [Fault("pickup", k, "fail") for k in range(1, 10)]
    result, records, _ = run(faults, max_replans=2)
    assert not result.success
    assert "replan budget exhausted (2 replans)" in result.reason
    assert len(result.replans) == 2 and result.moves_completed == 0
    assert sum(s.outcome == "failure" for s in result.skills) == 3


def test_zero_replan_budget_fails_on_first_failure():
    result, _, _ = run([Fault("place", 1, "fail")], max_replans=0)
    assert not result.success and result.replans == []


def test_fall_ends_the_episode_without_replanning():
    result, records, _ = run([Fault("goto_with_box", 2, "fall")])
    assert not result.success
    assert result.reason == "the robot fell"
    assert result.replans == []
    assert result.moves_completed == 1
    assert result.skills[-1].outcome == "aborted"


def test_given_plan_is_checked_against_the_perceived_state():
    wrong = SymbolicPlan([GroundAction("locomotion", ("origin", "l2"))])
    with pytest.raises(InvalidPlanError):
        run(plan_given=wrong)
    good = plan(hanoi_problem(3), planner="recursion").plan
    result, records, _ = run(plan_given=good)
    assert result.success and of(records, "plan")[0].reason == "given"


def test_pddl_problem_goal_runs_from_the_perceived_state():
    problem = load_problem(DOMAINS / "box_rearrangement.pddl", DOMAINS / "reverse_tower.pddl")
    result, records, world = run(goal=EpisodeGoal.from_problem(problem))
    assert result.success
    # The problem allows any order (equal sizes), so b3 ends on top of b1, b2.
    assert world.stacks["l2"] == ["b1", "b2", "b3"]


def test_impossible_goal_raises_unsolvable():
    text = "(and (on b3 b1))"  # a larger box on a smaller one: never allowed
    bad = SymbolicState.hanoi(3).to_problem(text, name="impossible")
    with pytest.raises(UnsolvableError):
        run(goal=EpisodeGoal.from_problem(bad))


def test_recursion_planner_falls_back_when_the_state_is_not_hanoi():
    result, records, _ = run([Fault("place", 3, "knock", box="b3")], planner="recursion")
    assert result.success
    assert of(records, "plan")[0].planner == "recursion"


def test_bt_status_changes_are_recorded_once_per_change():
    _, records, _ = run()
    changes = of(records, "bt")
    first = [r for r in changes if r.node.startswith("1 (locomotion")]
    statuses = [(r.node.split(" / ")[-1], r.status) for r in first]
    assert ("run goto", "RUNNING") in statuses and ("run goto", "SUCCESS") in statuses
    assert statuses.count(("run goto", "RUNNING")) == 1


def test_tree_shape_and_text():
    p = plan(hanoi_problem(1)).plan
    root = build_tree(p)
    assert [c.name for c in root.children][-1] == "goal"
    first = root.children[0]
    assert isinstance(first, py_trees.composites.Sequence)
    assert [c.name for c in first.children] == ["preconditions", "ground", "run goto", "effects"]
    assert "run pickup" in tree_text(root)


class _NearSighted(SymbolicWorld):
    """Sees the boxes first when the robot faces l1, then remembers them (as perception does)."""

    seen = False

    def perceive(self):
        if self.seen:
            return super().perceive()
        from hanoi_tamp.world.symbolic import PerceptionError

        tx, ty, _ = self.towers["l1"]
        x, y, yaw = self.pose
        if abs(math.remainder(math.atan2(ty - y, tx - x) - yaw, 2 * math.pi)) > 0.5:
            raise PerceptionError("boxes ['b1', 'b2', 'b3'] have never been seen")
        self.seen = True
        return super().perceive()

    def look_targets(self):
        x, y, _ = self.pose
        return [(x, y, math.atan2(t[1] - y, t[0] - x)) for t in self.towers.values()]


def test_unseen_boxes_at_the_start_make_the_robot_look_around():
    world = _NearSighted.from_instance(INSTANCE)
    goal = EpisodeGoal.from_problem(hanoi_problem(3))
    result = Executor(world, goal, symbolic_skills(world)).run()
    assert result.success, result.reason
    assert result.skills[0].action == "(locomotion here look)"


class _BlindToTheTop(_NearSighted):
    """Never sees b1 (a tall stack's top box above the camera's view), the rest facing l1."""

    def perceive(self):
        from hanoi_tamp.world.symbolic import PerceptionError

        super().perceive()  # raises while the robot does not face l1
        raise PerceptionError("boxes ['b1'] have never been seen")


def test_a_box_still_unseen_after_looking_around_is_the_reason_given():
    world = _BlindToTheTop.from_instance(INSTANCE)
    goal = EpisodeGoal.from_problem(hanoi_problem(3))
    result = Executor(world, goal, symbolic_skills(world)).run()
    assert not result.success
    assert "['b1']" in result.reason and "b2" not in result.reason
    assert result.skills and result.skills[0].action == "(locomotion here look)"


def test_a_place_that_let_go_and_then_failed_leaves_the_hands_empty():
    from types import SimpleNamespace

    from hanoi_tamp.execution.executor import RunningSkill
    from hanoi_tamp.execution.grounding import SkillCall

    world = SymbolicWorld.from_instance(INSTANCE)
    executor = Executor(world, EpisodeGoal.from_problem(hanoi_problem(3)), symbolic_skills(world))
    put = GroundAction("putdown", ("b1", "l3"))
    call = SkillCall("place", {"box": "b1"}, put, releases="b1")
    for released, held_after in ((False, "b1"), (True, None)):
        world.held_box = "b1"
        running = RunningSkill(SimpleNamespace(released=released), call, 0.0, 60.0, 1)
        executor.ctx.end_skill(running, "failure", "box b1 came to rest 7 cm from the target")
        assert world.held_box == held_after


def test_looking_around_with_physics_turns_first_then_walks_up_to_each_seen_stack():
    # A tall stack's top box is above the head camera's view from afar: after turning to
    # every tower, the robot walks to the standoff of each tower with boxes seen on it.
    from types import SimpleNamespace

    import numpy as np

    from hanoi_tamp.execution.session_world import SessionWorld
    from hanoi_tamp.world.perception import BoxBelief, TowerBelief

    towers = {
        "l1": TowerBelief("l1", 2.0, 0.0, 0.0, 0.0, True),
        "l2": TowerBelief("l2", 0.0, 2.0, 0.0, 0.0, True),
    }
    seen = BoxBelief(
        "b4", np.array([2.0, 0.0, 0.17]), np.array([1.0, 0, 0, 0]), np.full(3, 0.34), 0.0, True
    )
    percept = SimpleNamespace(
        base_pose_2d=(0.0, 0.0, 0.0),
        base_pos=np.zeros(3),
        towers=towers,
        boxes={"b4": seen},
        known_boxes=["b1", "b2", "b3", "b4"],
    )
    world = SessionWorld(SimpleNamespace(percept=percept, held_box=None))
    targets = list(world.look_targets())
    assert [t[:2] for t in targets[:2]] == [(0.0, 0.0), (0.0, 0.0)]  # turns in place
    assert [round(t[2], 3) for t in targets[:2]] == [0.0, round(math.pi / 2, 3)]
    assert len(targets) == 3  # only l1 has a stack seen on it
    x, y, yaw = targets[2]
    assert 0.3 < 2.0 - x < 0.6 and abs(y) < 1e-9 and abs(yaw) < 1e-9  # its standoff, facing it
