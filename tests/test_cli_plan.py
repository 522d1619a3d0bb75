"""The plan/validate CLI: output, files, one-line errors and exit codes."""

import json

import pytest

from tests.conftest import DOMAIN, DOMAINS, invoke, one_error_line


def test_plan_hanoi_prints_plan_and_summary(tmp_path):
    out = tmp_path / "plan.json"
    result = invoke("plan", "--hanoi", 3, "--json", out)
    assert result.exit_code == 0, result.output
    assert "7 moves, 28 actions" in result.stdout
    assert json.loads(out.read_text())["cost"] == 28


def test_plan_then_validate(tmp_path):
    out = tmp_path / "plan.json"
    assert invoke("plan", DOMAIN, DOMAINS / "two_stacks.pddl", "--json", out).exit_code == 0
    result = invoke("validate", DOMAIN, DOMAINS / "two_stacks.pddl", out)
    assert result.exit_code == 0
    assert "valid" in result.stdout


def test_validate_rejects_plan_for_other_problem(tmp_path):
    out = tmp_path / "plan.json"
    assert invoke("plan", "--hanoi", 3, "--json", out).exit_code == 0
    result = invoke("validate", DOMAIN, DOMAINS / "two_stacks.pddl", out)
    assert result.exit_code == 4
    one_error_line(result)


@pytest.mark.parametrize(
    ("args", "code", "fragment"),
    [
        (("plan", "--hanoi", 3, "--planner", "lama"), 2, "valid planners"),
        (("plan", DOMAIN, DOMAINS / "missing.pddl"), 2, "not found"),
        (("plan", DOMAIN, DOMAINS / "two_stacks.pddl", "--planner", "recursion"), 2, "Hanoi"),
        (("plan", "--hanoi", 3, "--goal", "l9"), 2, "l9"),
        (("plan",), 2, "exactly one of"),
    ],
)
def test_bad_input_exit_code_2(args, code, fragment):
    result = invoke(*args)
    assert result.exit_code == code
    assert fragment in one_error_line(result)


def test_malformed_pddl_exit_code_2(tmp_path):
    bad = tmp_path / "bad.pddl"
    bad.write_text("(define (problem x) (:domain box-rearrangement) (:objects b1 - box")
    result = invoke("plan", DOMAIN, bad)
    assert result.exit_code == 2
    assert "bad.pddl:1" in one_error_line(result)


def test_unsolvable_exit_code_3(tmp_path):
    state = tmp_path / "state.yaml"
    state.write_text("boxes: [b1, b2]\ntowers: {l1: [b2, b1], l2: []}\nrobot_at: l1\n")
    result = invoke("plan", "--state", state, "--goal-pddl", "(and (on b2 b1))")
    assert result.exit_code == 3
    assert "no plan" in one_error_line(result)


def test_bad_plan_file_exit_code_2(tmp_path):
    bad = tmp_path / "plan.json"
    bad.write_text('{"plan": [{"teleport": ["l1"]}]}')
    result = invoke("validate", DOMAIN, DOMAINS / "hanoi_3.pddl", bad)
    assert result.exit_code == 2
    assert "unknown action 'teleport'" in one_error_line(result)
