"""``hanoi-tamp run``, ``trace show/plot`` and ``bt show`` on the symbolic stand-in world."""

from hanoi_tamp.trace import read_trace
from tests.conftest import DOMAIN, DOMAINS, invoke, one_error_line


def test_run_symbolic_hanoi_with_trace_then_show_and_plot(tmp_path):
    trace = tmp_path / "h2.jsonl"
    result = invoke("run", "--hanoi", 2, "--world", "symbolic", "--seed", 3, "--trace", trace)
    assert result.exit_code == 0, result.output
    assert "goal reached · 3 moves, 12 actions" in result.stdout
    assert "final state: l1 [] | l2 [] | l3 [b2 b1]" in result.stdout
    assert read_trace(trace).header.seed == 3
    shown = invoke("trace", "show", trace)
    assert shown.exit_code == 0 and "(putdown b2 l3)" in shown.stdout
    png = tmp_path / "h2.png"
    assert invoke("trace", "plot", trace, "--out", png).exit_code == 0
    assert png.stat().st_size > 0


def test_run_pddl_problem_and_given_plan(tmp_path):
    result = invoke("run", DOMAIN, DOMAINS / "two_stacks.pddl", "--world", "symbolic")
    assert result.exit_code == 0, result.output
    assert "l2 [b4 b2] | l3 [b3 b1]" in result.stdout
    plan_file = tmp_path / "plan.json"
    assert invoke("plan", "--hanoi", 3, "--json", plan_file).exit_code == 0
    given = invoke("run", "--plan", plan_file, "--world", "symbolic", "--planner", "recursion")
    assert given.exit_code == 0, given.output
    assert "7 moves" in given.stdout


def test_run_bad_goal_file_fails_with_one_line(tmp_path):
    bad = tmp_path / "bad.pddl"
    bad.write_text("(define (problem x) (:domain box-rearrangement) (:objects")
    result = invoke("run", DOMAIN, bad, "--world", "symbolic")
    assert result.exit_code == 2
    assert str(bad) in one_error_line(result)


def test_run_impossible_goal_exits_3_and_keeps_the_trace(tmp_path):
    problem = tmp_path / "impossible.pddl"
    text = (DOMAINS / "hanoi_3.pddl").read_text()
    start = text.index("(:goal")
    problem.write_text(text[:start] + "(:goal (and (on b3 b1))))\n")
    trace = tmp_path / "t.jsonl"
    result = invoke("run", DOMAIN, problem, "--world", "symbolic", "--trace", trace)
    assert result.exit_code == 3, result.output
    one_error_line(result)
    records = read_trace(trace).records
    assert records[-1].type == "error" and records[-1].exit_code == 3


def test_run_plan_that_does_not_fit_the_scene_exits_4(tmp_path):
    plan_file = tmp_path / "plan.json"
    plan_file.write_text('{"plan": [{"unstack": ["b1", "b2", "l1"]}], "cost": 1}')
    result = invoke("run", "--plan", plan_file, "--hanoi", 3, "--world", "symbolic")
    assert result.exit_code == 4
    assert "not applicable" in one_error_line(result)


def test_run_option_errors():
    assert invoke("run", "--world", "symbolic").exit_code == 2
    assert invoke("run", "--hanoi", 3, "--planner", "nope").exit_code == 2
    both = invoke("run", "--hanoi", 3, "--seed", 1, "--instance", "x.json")
    assert both.exit_code == 2 and "at most one" in one_error_line(both)


def test_trace_show_bad_file_fails_with_one_line(tmp_path):
    path = tmp_path / "x.jsonl"
    path.write_text("not json\n")
    result = invoke("trace", "show", path)
    assert result.exit_code == 2 and "x.jsonl:1" in one_error_line(result)


def test_bt_show_prints_the_tree(tmp_path):
    result = invoke("bt", "show", "--hanoi", 1, "--dot", tmp_path / "t.dot")
    assert result.exit_code == 0, result.output
    assert "(pickup b1 l1)" in result.stdout and "run place" in result.stdout
    assert "digraph" in (tmp_path / "t.dot").read_text()


def test_run_unknown_contact_solver_fails_with_one_line():
    result = invoke("run", "--hanoi", 2, "--contact-solver", "rigid")
    assert result.exit_code == 2
    assert "valid: noslip, hard-friction" in one_error_line(result)
