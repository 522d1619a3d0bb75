"""Every planner on the Hanoi and example problems: move counts, validation, unsolvable goals."""

import os
import subprocess
import sys

import pytest

from hanoi_tamp.errors import (
    PlannerNotApplicableError,
    UnknownPlannerError,
    UnsolvableError,
)
from hanoi_tamp.planning import (
    GoalSpec,
    SymbolicState,
    get_planner,
    hanoi_problem,
    load_problem,
    plan,
    planner_names,
    validate_plan,
)
from hanoi_tamp.planning.engine_process import shared_engine_process
from tests.conftest import DOMAINS

ALL_VARIANTS = [(name, optimal) for name in planner_names() for optimal in (False, True)]


@pytest.mark.parametrize(("planner", "optimal"), ALL_VARIANTS)
@pytest.mark.parametrize(("robot_at", "actions"), [("l1", 27), ("origin", 28)])
def test_hanoi_3_has_seven_moves(planner, optimal, robot_at, actions):
    result = plan(hanoi_problem(3, robot_at=robot_at), planner, optimal=optimal)
    assert result.plan.moves == 7
    assert len(result.plan) == actions
    assert [a.name for a in result.plan.actions].count("locomotion") == actions - 14


@pytest.mark.parametrize(("planner", "optimal"), ALL_VARIANTS)
def test_every_planner_gives_three_box_hanoi_the_same_plan(planner, optimal):
    # The Hanoi benchmark runs pyperplan; the same actions from every other planner make
    # its physics episodes the episodes of those planners too (they replay to the tick).
    reference = plan(hanoi_problem(3, robot_at="origin"), "pyperplan").plan.actions
    result = plan(hanoi_problem(3, robot_at="origin"), planner, optimal=optimal)
    assert [str(a) for a in result.plan.actions] == [str(a) for a in reference]


@pytest.mark.parametrize("planner", planner_names())
def test_hanoi_4_has_fifteen_moves(planner):
    result = plan(hanoi_problem(4), planner)
    assert result.plan.moves == 15
    assert len(result.plan) == 60


@pytest.mark.parametrize("goal", ["l2", "l3"])
def test_recursion_reaches_any_goal_tower(goal):
    problem = hanoi_problem(5, goal=goal)
    result = plan(problem, "recursion")
    assert result.plan.moves == 31
    last = result.plan.actions[-1]
    assert last.name == "stack" and last.args[-1] == goal


@pytest.mark.parametrize("name", ["reverse_tower", "two_stacks"])
@pytest.mark.parametrize("planner", ["pyperplan", "fast-downward"])
def test_examples_solve_and_validate(name, planner):
    problem = load_problem(DOMAINS / "box_rearrangement.pddl", DOMAINS / f"{name}.pddl")
    result = plan(problem, planner)
    validate_plan(problem, result.plan)  # raises if invalid
    assert result.plan.moves >= 3


def test_every_plan_obeys_the_size_order():
    result = plan(hanoi_problem(4), "pyperplan")
    for action in result.plan.actions:
        if action.name == "stack":
            box, under, _ = action.args
            assert int(box[1:]) < int(under[1:])


@pytest.mark.parametrize("planner", ["pyperplan", "fast-downward"])
def test_large_on_small_is_unsolvable(planner):
    state = SymbolicState.hanoi(3)
    problem = state.to_problem("(and (on b3 b1))", name="impossible")
    with pytest.raises(UnsolvableError) as caught:
        plan(problem, planner)
    assert "unsolvable" in caught.value.status


def test_recursion_refuses_non_hanoi_goal():
    problem = load_problem(DOMAINS / "box_rearrangement.pddl", DOMAINS / "two_stacks.pddl")
    with pytest.raises(PlannerNotApplicableError, match="not a Hanoi goal"):
        plan(problem, "recursion")


def test_recursion_from_a_scattered_state():
    state = SymbolicState(
        ["b1", "b2", "b3"], {"l1": ["b3"], "l2": ["b1"], "l3": ["b2"]}, robot_at="l2"
    )
    problem = state.to_problem(GoalSpec.hanoi(3, "l1"), name="scattered")
    recursion = plan(problem, "recursion")
    optimal = plan(problem, "fast-downward", optimal=True)
    assert recursion.plan.moves == 2  # b2 onto b3, then b1 onto b2
    assert recursion.plan.moves == optimal.plan.moves


def test_unknown_planner_lists_valid_names():
    with pytest.raises(UnknownPlannerError, match="pyperplan, fast-downward, recursion"):
        get_planner("lama")


def test_timeout_reports_unsolvable_with_timeout_status():
    with pytest.raises(UnsolvableError) as caught:
        plan(hanoi_problem(8), "pyperplan", optimal=True, timeout=0.5)
    assert caught.value.status == "timeout"
    # The stopped search's process is replaced: the next search works.
    assert plan(hanoi_problem(3), "pyperplan").plan.moves == 7


def test_a_time_limit_counts_the_search_not_the_planning_process_start():
    shared_engine_process().close()  # the next search starts a new child (about 1.5 s)
    assert plan(hanoi_problem(3), "pyperplan", timeout=1.0).plan.moves == 7


# A replan after a dropped box (seed 0, at 288 s); in-process pyperplan gave
# plans of 4 to 6 moves for it, depending on PYTHONHASHSEED.
REPLAN_AFTER_A_DROP = """(define (problem replan-after-a-drop) (:domain box-rearrangement)
  (:objects b1 b2 b3 - box l1 l2 l3 spot-b2 origin - location)
  (:init (robot-at l2) (holding b1) (on-floor b3 l1) (box-at b3 l1) (clear b3)
    (on-floor b2 spot-b2) (box-at b2 spot-b2) (clear b2) (empty l2) (empty l3)
    (smaller b1 b2) (smaller b1 b3) (smaller b2 b3))
  (:goal (and (on-floor b3 l3) (on b2 b3) (on b1 b2))))
"""


def _plans_in_fresh_processes(tmp_path, text: str, seeds, optimal: bool = False) -> set:
    """The plans for problem ``text``, each planned by a new Python process started under
    ``PYTHONHASHSEED`` = each of ``seeds``."""
    problem = tmp_path / "problem.pddl"
    problem.write_text(text)
    code = (
        "import sys; from hanoi_tamp.planning import load_problem, plan; "
        f"print(plan(load_problem(sys.argv[1], sys.argv[2]), optimal={optimal}).plan.actions)"
    )
    args = [sys.executable, "-c", code, str(DOMAINS / "box_rearrangement.pddl"), str(problem)]
    plans = set()
    for seed in seeds:
        env = {**os.environ, "PYTHONHASHSEED": seed}
        done = subprocess.run(args, env=env, capture_output=True, text=True, check=True)
        plans.add(done.stdout)
    return plans


def test_a_plan_does_not_depend_on_the_callers_hash_seed(tmp_path):
    assert len(_plans_in_fresh_processes(tmp_path, REPLAN_AFTER_A_DROP, ("1", "2", "3"))) == 1


# A replan of Hanoi DR seed 1030 after b3 was dropped: b1 can go to l1 or to b3's old
# spot for the same number of actions, and which one the optimal search took varied
# from one fresh planning process to the next (2 of 5 against 3 of 5).
REPLAN_WITH_TIES = """(define (problem replan-with-ties) (:domain box-rearrangement)
  (:objects b1 b2 b3 - box l1 l2 l3 spot-b3 origin - location)
  (:init (robot-at origin) (hand-empty) (empty l1) (on-floor b2 l2) (on b1 b2)
    (box-at b2 l2) (box-at b1 l2) (clear b1) (empty l3) (on-floor b3 spot-b3)
    (box-at b3 spot-b3) (clear b3) (smaller b1 b2) (smaller b1 b3) (smaller b2 b3))
  (:goal (and (on-floor b3 l3) (on b2 b3) (on b1 b2))))
"""


def test_an_optimal_plan_is_the_same_in_every_fresh_planning_process(tmp_path):
    # The same hash seed each time: the order left to chance was the objects' addresses.
    plans = _plans_in_fresh_processes(tmp_path, REPLAN_WITH_TIES, ["0"] * 6, optimal=True)
    assert len(plans) == 1


def test_a_planning_process_that_is_not_ready_in_time_says_so(monkeypatch):
    from hanoi_tamp.planning import engine_process

    monkeypatch.setattr(engine_process, "STARTUP_TIMEOUT", 0.001)
    child = engine_process.EngineProcess()
    with pytest.raises(engine_process.EngineProcessError, match=r"did not get ready within"):
        child.request({"engine": "pyperplan"}, timeout=1.0)
    assert child._process is None  # stopped, so the next request starts a fresh one
