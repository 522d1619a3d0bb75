"""SymbolicPlan: the public JSON format, the text form, simplification, file errors."""

import json

import pytest

from hanoi_tamp.errors import InvalidPlanError, PlanFileError
from hanoi_tamp.planning import GroundAction, SymbolicPlan, hanoi_problem, plan, validate_plan

PUBLIC_STYLE = {
    "plan": [
        {"unstack": ["b1", "b2", "l1"]},
        {"locomotion": ["l1", "l3"]},
        {"putdown": ["b1", "l3"]},
    ],
    "cost": 3,
}


def test_json_round_trip(tmp_path):
    original = plan(hanoi_problem(3, robot_at="l1"), "recursion").plan
    path = tmp_path / "plan.json"
    original.save(path)
    data = json.loads(path.read_text())
    assert data["cost"] == 27
    assert data["plan"][0] == {"unstack": ["b1", "b2", "l1"]}
    assert SymbolicPlan.load(path).actions == original.actions


def test_text_round_trip(tmp_path):
    original = plan(hanoi_problem(3), "recursion").plan
    path = tmp_path / "plan.txt"
    original.save(path)
    assert "; move 7" in path.read_text()
    assert SymbolicPlan.load(path).actions == original.actions


def test_reads_public_format():
    parsed = SymbolicPlan.from_json_dict(PUBLIC_STYLE)
    assert parsed.actions[0] == GroundAction("unstack", ("b1", "b2", "l1"))
    assert parsed.moves == 1 and parsed.cost == 3


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{not json", "not valid JSON"),
        ('{"steps": []}', 'a "plan" list'),
        ('{"plan": [{"a": ["x"], "b": []}]}', "one {action: [args]} pair"),
        ('{"plan": [{"pickup": "b1"}]}', "string list"),
        ("unstack b1 b2 l1\n", "expected '(action arg ...)'"),
    ],
)
def test_malformed_plan_files(tmp_path, content, message):
    path = tmp_path / "bad.plan"
    path.write_text(content)
    with pytest.raises(PlanFileError, match="bad.plan") as caught:
        SymbolicPlan.load(path)
    assert message in str(caught.value)


@pytest.mark.parametrize(
    ("step", "message"),
    [
        ({"fly": ["l1", "l3"]}, "unknown action 'fly'"),
        ({"locomotion": ["l1", "l9"]}, "unknown objects ['l9']"),
        ({"pickup": ["b1"]}, "takes 2 arguments, got 1"),
    ],
)
def test_unknown_actions_objects_and_arity(step, message):
    problem = hanoi_problem(3, robot_at="l1")
    with pytest.raises(PlanFileError, match="step 1") as caught:
        validate_plan(problem, SymbolicPlan.from_json_dict({"plan": [step]}))
    assert message in str(caught.value)


def test_inapplicable_step_is_named():
    problem = hanoi_problem(3, robot_at="l1")
    wrong = SymbolicPlan.from_json_dict({"plan": [{"pickup": ["b3", "l1"]}]})
    with pytest.raises(InvalidPlanError, match="step 1 pickup"):
        validate_plan(problem, wrong)


def test_incomplete_plan_does_not_validate():
    problem = hanoi_problem(3, robot_at="l1")
    with pytest.raises(InvalidPlanError, match="does not validate"):
        validate_plan(problem, SymbolicPlan.from_json_dict(PUBLIC_STYLE))


def _walk(a, b):
    return GroundAction("locomotion", (a, b))


def test_simplify_merges_walks_and_round_trips():
    detour = SymbolicPlan(
        [
            _walk("origin", "l1"),
            _walk("l1", "l2"),
            _walk("l2", "l1"),
            GroundAction("unstack", ("b1", "b2", "l1")),
            GroundAction("stack", ("b1", "b2", "l1")),  # put straight back
            GroundAction("unstack", ("b1", "b2", "l1")),
            _walk("l1", "l2"),
            GroundAction("putdown", ("b1", "l2")),
            _walk("l2", "l3"),
            _walk("l3", "l2"),
            GroundAction("pickup", ("b1", "l2")),  # and carried on to l3
            _walk("l2", "l3"),
            GroundAction("putdown", ("b1", "l3")),
        ]
    )
    simple = detour.simplify()
    assert [str(a) for a in simple.actions] == [
        "(locomotion origin l1)",
        "(unstack b1 b2 l1)",
        "(locomotion l1 l3)",
        "(putdown b1 l3)",
    ]
