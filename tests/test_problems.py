"""Parsing PDDL, generating problems from symbolic states and goal specs, and their errors."""

import pytest

from hanoi_tamp.errors import BadInputError, PddlError
from hanoi_tamp.planning import (
    GoalSpec,
    SymbolicState,
    example_problems,
    hanoi_problem,
    load_goal,
    load_problem,
    load_state,
    plan,
)
from tests.conftest import DOMAINS


def test_examples_are_shipped():
    assert {"hanoi_3", "hanoi_4", "reverse_tower", "two_stacks"} <= set(example_problems())


def test_generated_hanoi_matches_shipped_file(domain_path):
    shipped = load_problem(domain_path, DOMAINS / "hanoi_3.pddl")
    assert SymbolicState.from_problem(shipped) == SymbolicState.from_problem(hanoi_problem(3))


def test_state_round_trips_through_pddl():
    state = SymbolicState(
        ["b1", "b2", "b3"],
        {"l1": ["b3", "b1"], "l2": [], "l3": ["b2"]},
        "origin",
        other_locations=["origin"],
    )
    problem = state.to_problem(GoalSpec.hanoi(3, "l2"))
    assert SymbolicState.from_problem(problem) == state


def test_malformed_pddl_names_file_and_line(tmp_path, domain_path):
    bad = tmp_path / "broken.pddl"
    text = (DOMAINS / "hanoi_3.pddl").read_text().replace("(hand-empty)", "(hand-empty")
    bad.write_text(text)
    with pytest.raises(PddlError, match=r"broken\.pddl:\d+: ") as caught:
        load_problem(domain_path, bad)
    assert "\n" not in str(caught.value)


def test_unknown_object_names_problem_and_line(tmp_path, domain_path):
    bad = tmp_path / "unknown.pddl"
    text = (DOMAINS / "hanoi_3.pddl").read_text().replace("(empty l3)", "(empty l9)")
    bad.write_text(text)
    with pytest.raises(PddlError, match=r"unknown\.pddl:\d+: .*l9"):
        load_problem(domain_path, bad)


def test_error_in_domain_blames_the_domain(tmp_path):
    domain = tmp_path / "dom.pddl"
    domain.write_text(
        (DOMAINS / "box_rearrangement.pddl").read_text().replace(":effect", ":efect", 1)
    )
    with pytest.raises(PddlError, match=r"dom\.pddl"):
        load_problem(domain, DOMAINS / "hanoi_3.pddl")


def test_missing_file(domain_path, tmp_path):
    with pytest.raises(BadInputError, match="problem file not found"):
        load_problem(domain_path, tmp_path / "nope.pddl")


def test_goal_spec_and_state_files(tmp_path):
    (tmp_path / "state.yaml").write_text(
        "boxes: [b1, b2]\ntowers: {l1: [b2, b1], l2: [], l3: []}\nrobot_at: l1\n"
    )
    (tmp_path / "goal.json").write_text('{"towers": {"l2": ["b2", "b1"]}, "robot_at": "l3"}')
    state = load_state(tmp_path / "state.yaml")
    goal = load_goal(tmp_path / "goal.json")
    result = plan(state.to_problem(goal), "pyperplan")
    assert result.plan.actions[-1].name == "locomotion"
    assert result.plan.actions[-1].args[1] == "l3"


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("towers: [l1]", "towers"),
        ("towers: {l3: [b3]}\nextra: 1", "extra"),
        ("towers: {l3: [b3, b2", "not valid JSON/YAML"),
    ],
)
def test_bad_goal_files(tmp_path, content, message):
    path = tmp_path / "goal.yaml"
    path.write_text(content)
    with pytest.raises(BadInputError, match="goal.yaml") as caught:
        load_goal(path)
    assert message in str(caught.value)


def test_goal_with_unknown_names():
    state = SymbolicState.hanoi(3)
    with pytest.raises(BadInputError, match="unknown tower location 'l7'"):
        state.to_pddl(GoalSpec(towers={"l7": ["b3"]}))
    with pytest.raises(BadInputError, match=r"unknown boxes \['b9'\]"):
        state.to_pddl(GoalSpec(towers={"l3": ["b9"]}))


def test_inconsistent_state_is_refused():
    with pytest.raises(BadInputError, match="more than one place"):
        SymbolicState(["b1"], {"l1": ["b1"], "l2": ["b1"]}, "l1")
    with pytest.raises(BadInputError, match="does not say where"):
        SymbolicState(["b1", "b2"], {"l1": ["b1"]}, "l1")
