"""The Humanoid Hanoi harness: metrics, failure causes, resume, determinism, Ray, the CLI."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
from conftest import invoke, one_error_line
from rich.console import Console

from benchmarks import hanoi_bench as hb
from benchmarks import hanoi_compare as hc
from hanoi_tamp.errors import BadInputError

# Fields that depend on the machine or the output directory, not on the episode.
MACHINE_FIELDS = ("wall_seconds", "episode_wall", "trace", "trace_dir", "settings")


def _record(success, moves, skills_ok, events=(), reason="", failed_kind="pickup"):
    skills = [{"kind": "goto", "outcome": "success", "reason": "", "duration": 1.0}] * skills_ok
    if not success:
        skills = [*skills, {"kind": failed_kind, "outcome": "failure", "reason": reason}]
    record = {
        "key": "x",
        "setting": "nominal",
        "success": success,
        "reason": reason,
        "moves_completed": moves,
        "skills_succeeded": skills_ok,
        "skills": skills,
        "events": [{"kind": k, "time": 1.0, "detail": ""} for k in events],
        "sim_time": 10.0,
        "episode_wall": 5.0,
        "pose_error": {"b1": (0.01, -0.02, 0.03)} if success else None,
        "error": None,
    }
    record["failure"] = None if success else hb.classify_failure(record)
    return record


def test_failures_are_put_down_to_a_cause_and_a_skill():
    fall = _record(False, 1, 5, events=["fall"], reason="robot fell", failed_kind="goto_with_box")
    assert fall["failure"] == {"skill": "goto_with_box", "cause": "fall"}
    drop = _record(False, 2, 9, events=["drop"], reason="replan budget exhausted")
    assert drop["failure"]["cause"] == "drop"
    seen = _record(False, 0, 1, reason="box b1 not perceived (never seen)")
    assert seen["failure"] == {"skill": "pickup", "cause": "perception"}
    assert _record(False, 0, 1, reason="hands closed on nothing")["failure"]["cause"] == "skill"


def test_summary_has_survival_failures_and_errors_over_successes():
    records = [
        _record(True, 7, 30),  # replanned: more skills than the plan's 28, still survives all
        _record(False, 1, 5, events=["fall"], reason="fell", failed_kind="goto_with_box"),
        _record(False, 3, 13, events=["drop"]),
        _record(False, 0, 0, reason="not perceived"),
    ]
    s = hb.summarize_setting(records, boxes=3)
    assert s["episodes"] == 4 and s["successes"] == 1 and s["success_rate"] == 0.25
    low, high = s["success_ci95"]
    assert 0.0 < low < 0.25 < high < 1.0
    assert len(s["survival_per_skill"]) == 28 and len(s["survival_per_move"]) == 7
    assert s["survival_per_skill"][0] == 0.75  # one episode failed its first skill
    assert s["survival_per_skill"][5] == 0.5  # ... and one after five
    assert s["survival_per_skill"][-1] == s["survival_per_move"][-1] == 0.25
    assert s["failures_by_cause"] == {"fall": 1, "drop": 1, "perception": 1}
    assert s["failures_by_skill"]["goto_with_box"] == 1
    assert s["moves_completed"] == {0: 1, 1: 1, 3: 1, 7: 1}
    assert s["final_pose_error"]["y_m"]["mean"] == pytest.approx(0.02)
    assert s["real_time_factor"] == pytest.approx(2.0)


def test_wilson_interval_and_the_two_proportion_test():
    assert hb.wilson_interval(0, 10)[0] == 0.0 and hb.wilson_interval(10, 10)[1] == 1.0
    assert hb.wilson_interval(0, 0) is None
    assert hc.two_proportion_p(5, 10, 5, 10) == pytest.approx(1.0)
    assert hc.two_proportion_p(10, 10, 0, 10) < 0.001
    assert 0.05 < hc.two_proportion_p(7, 10, 5, 10) < 1.0


def _run(tmp_path, episodes, **kwargs):
    settings = hb.Settings(world="symbolic", **kwargs)
    return hb.run_benchmark(
        episodes, (False,), settings, tmp_path, workers=1, console=Console(quiet=True)
    )


def test_paired_comparison_counts_the_seeds_that_flipped(tmp_path):
    assert hc.mcnemar_p(0, 0) == 1.0
    assert hc.mcnemar_p(0, 6) == pytest.approx(2 / 64)
    assert hc.mcnemar_p(3, 1) == pytest.approx(0.625)
    a = {1: True, 2: True, 3: False, 4: False, 5: True}
    b = {1: True, 2: False, 3: True, 4: False, 6: False}
    pairs = hc.paired(a, b)
    assert (pairs["seeds"], pairs["both"], pairs["neither"]) == (4, 1, 1)
    assert (pairs["only_a"], pairs["only_b"]) == ([2], [3])
    assert hc.paired(a, {7: True}) is None
    log = tmp_path / "trials.jsonl"
    record = {"setting": "dr", "seed": 2000, "success": False}
    log.write_text(json.dumps(record) + "\n" + json.dumps(record | {"success": True}) + "\n")
    assert hc.load_outcomes(tmp_path) == {"dr": {2000: True}}  # the last record counts
    log.write_text('{"setting": "dr"}\n')
    with pytest.raises(BadInputError, match="line 1 is not a hanoi benchmark trial"):
        hc.load_outcomes(tmp_path)


def test_an_interrupted_run_resumes_and_keeps_every_trace(tmp_path):
    first = _run(tmp_path, 2)
    assert first["trials_run"] == 2 and first["results"]["nominal"]["successes"] == 2
    again = _run(tmp_path, 3)
    assert again["trials_run"] == 1 and again["trials_reused"] == 2
    lines = (tmp_path / "trials.jsonl").read_text().splitlines()
    assert len(lines) == 3
    assert len(list((tmp_path / "traces").glob("*.jsonl"))) == 3
    assert (tmp_path / "survival.png").stat().st_size > 0
    # The metrics can be recomputed from the records alone.
    again_summary = hb.resummarize(tmp_path, console=Console(quiet=True))
    assert again_summary["results"] == again["results"]
    # Other settings are other results: nothing is reused for them.
    assert _run(tmp_path, 1, planner="recursion")["trials_reused"] == 0


def test_ctrl_c_keeps_a_summary_of_the_finished_episodes_and_resumes(tmp_path, monkeypatch):
    from hanoi_tamp.errors import RunInterruptedError

    play = hb.run_episode_trial

    def interrupted_at_the_third(episode, settings):
        if episode.index == 2:
            raise KeyboardInterrupt  # what Ctrl-C raises in the middle of an episode
        return play(episode, settings)

    monkeypatch.setattr(hb, "run_episode_trial", interrupted_at_the_third)
    with pytest.raises(RunInterruptedError, match="2 of 4 episodes unfinished"):
        _run(tmp_path, 4)
    partial = json.loads((tmp_path / "summary.json").read_text())
    assert partial["interrupted"] and partial["trials_missing"] == 2
    assert partial["results"]["nominal"]["episodes"] == 2
    monkeypatch.setattr(hb, "run_episode_trial", play)
    done = _run(tmp_path, 4)
    assert (done["trials_reused"], done["trials_run"], done["trials_missing"]) == (2, 2, 0)
    assert not done["interrupted"] and done["results"]["nominal"]["episodes"] == 4


def test_a_run_resumed_on_other_code_says_which_episodes_ran_on_which(tmp_path):
    from benchmarks import trials

    _run(tmp_path, 1)
    log = tmp_path / "trials.jsonl"
    record = json.loads(log.read_text())
    here = trials.code_label(record["code"])
    record["code"] = {"commit": "0123456789" * 4, "modified": True}  # an earlier session's
    log.write_text(json.dumps(record) + "\n")
    resumed = _run(tmp_path, 3)
    assert resumed["trials_by_code"] == {"0123456+modified": 1, here: 2}
    assert trials.code_label(None) == "unrecorded"


@dataclass(frozen=True)
class Nap:
    """A trial that sleeps (spawned workers import it and its runner from here)."""

    seconds: float

    @property
    def key(self) -> str:
        return f"nap/{self.seconds}"


def _sleep_for(trial: Nap, settings) -> dict:
    time.sleep(trial.seconds)
    return {"key": trial.key}


def test_an_interrupt_ends_the_running_workers_and_writes_none_of_their_trials(tmp_path):
    from benchmarks import trials

    def interrupt_after_the_first(records):
        raise KeyboardInterrupt  # Ctrl-C while the main process handles a finished trial

    console = Console(quiet=True)
    naps = [Nap(0.0), Nap(600.0), Nap(600.0)]
    with pytest.raises(KeyboardInterrupt):
        trials.run_resumable(
            naps, None, tmp_path, 2, _sleep_for, console, status=interrupt_after_the_first
        )
    # The 600 s naps were ended, not waited for, and never logged.
    lines = (tmp_path / "trials.jsonl").read_text().splitlines()
    assert [json.loads(line)["key"] for line in lines] == ["nap/0.0"]


def _note_pid_and_sleep(trial: Nap, settings: str) -> dict:
    (Path(settings) / f"{os.getpid()}.pid").touch()
    time.sleep(trial.seconds)
    return {"key": trial.key}


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"  # a zombie has exited (nobody may reap it in a container)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_the_workers_of_a_killed_run_end_with_it(tmp_path):
    script = (
        "import sys; sys.path[:0] = [sys.argv[1], sys.argv[2]]\n"
        "from rich.progress import Progress\n"
        "from benchmarks import trials\n"
        "import test_hanoi_bench as t\n"
        "log = trials.TrialLog(trials.Path(sys.argv[3]) / 'trials.jsonl')\n"
        "naps = [t.Nap(600.0), t.Nap(601.0)]\n"
        "trials.run_all(naps, sys.argv[3], 2, log, Progress(), t._note_pid_and_sleep)\n"
    )
    here = Path(__file__).resolve().parent
    args = [sys.executable, "-c", script, str(here), str(here.parent), str(tmp_path)]
    run = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while len(list(tmp_path.glob("*.pid"))) < 2 and time.time() < deadline:
            time.sleep(0.2)
        workers = [int(p.stem) for p in tmp_path.glob("*.pid")]
        assert len(workers) == 2 and all(_running(pid) for pid in workers)
    finally:
        run.kill()  # SIGKILL: no handler in the run gets to end its workers
        run.wait()
    deadline = time.time() + 20
    while any(_running(pid) for pid in workers) and time.time() < deadline:
        time.sleep(0.2)
    assert not any(_running(pid) for pid in workers)


def test_looking_around_is_no_plan_step():
    from hanoi_tamp.execution.executor import LOOK_AROUND

    skills = [
        {"kind": "goto", "action": str(LOOK_AROUND), "outcome": "success"},
        {"kind": "goto", "action": "(locomotion origin l1)", "outcome": "success"},
        {"kind": "pickup", "action": "(unstack b1 b2 l1)", "outcome": "failure"},
    ]
    assert hb.plan_skills_succeeded(skills) == 1


def _episode_fields(record):
    return {k: v for k, v in record.items() if k not in MACHINE_FIELDS}


def test_the_same_instance_plays_out_the_same_with_physics():
    settings = hb.Settings(max_sim_time=5.0)
    episode = hb.Episode(0, dr=True)
    first = hb.run_one(episode, settings)
    second = hb.run_one(episode, settings)
    assert first["error"] is None, first["error"]
    assert first["sim_time"] >= 5.0  # it ran to the time budget
    assert _episode_fields(first) == _episode_fields(second)


def test_ray_gives_the_same_episodes_as_the_process_pool(tmp_path):
    pytest.importorskip("ray")
    import ray

    settings = hb.Settings(world="symbolic", planner="recursion")
    console = Console(quiet=True)
    pool = hb.run_benchmark(3, (False, True), settings, tmp_path / "pool", 2, console=console)
    try:
        cluster = hb.run_benchmark(
            3, (False, True), settings, tmp_path / "ray", 2, ray_address="local", console=console
        )
    finally:
        ray.shutdown()

    def outcomes(result):
        timing = ("episode_wall_s", "real_time_factor")
        return {s: {k: v for k, v in r.items() if k not in timing} for s, r in result.items()}

    assert outcomes(pool["results"]) == outcomes(cluster["results"])

    def by_key(directory):
        lines = (directory / "trials.jsonl").read_text().splitlines()
        return {r["key"]: _episode_fields(r) for r in map(json.loads, lines)}

    assert by_key(tmp_path / "pool") == by_key(tmp_path / "ray")


def test_cli_runs_compares_overlays_and_refuses_bad_input(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for out, planner in ((a, "pyperplan"), (b, "recursion")):
        result = invoke(
            "bench",
            "hanoi",
            "--episodes",
            2,
            "--world",
            "symbolic",
            "--workers",
            1,
            "--planner",
            planner,
            "--out",
            out,
        )
        assert result.exit_code == 0, result.output
        assert json.loads((out / "summary.json").read_text())["results"]["nominal"]["episodes"] == 2
    compared = invoke("bench", "compare", a, b, "--json", tmp_path / "c.json")
    assert compared.exit_code == 0, compared.output
    nominal = json.loads((tmp_path / "c.json").read_text())["nominal"]
    assert nominal["significant"] is False
    assert nominal["paired"]["seeds"] == 2 and nominal["paired"]["both"] == 2
    chart = tmp_path / "survival.png"
    overlaid = invoke("bench", "survival", a, b, "--out", chart, "--label", "A", "--label", "B")
    assert overlaid.exit_code == 0, overlaid.output
    assert "A, nominal (n=2)" in overlaid.output and "B, nominal (n=2)" in overlaid.output
    assert chart.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    unlabelled = invoke("bench", "survival", a, b, "--out", chart, "--label", "A")
    assert unlabelled.exit_code == 2 and "1 labels for 2 result sets" in one_error_line(unlabelled)
    bad = invoke("bench", "hanoi", "--episodes", 1, "--planner", "nope", "--out", tmp_path / "x")
    assert bad.exit_code == 2 and "unknown planner 'nope'" in one_error_line(bad)
    missing = invoke("bench", "compare", a, tmp_path / "nowhere")
    assert missing.exit_code == 2 and "no benchmark results" in one_error_line(missing)


def test_records_from_before_the_contact_solver_setting_count_as_noslip(tmp_path):
    first = _run(tmp_path, 2, contact_solver="noslip")
    assert first["trials_run"] == 2
    log = tmp_path / "trials.jsonl"
    records = [json.loads(line) for line in log.read_text().splitlines()]
    for record in records:  # as written before the contact solver was a setting
        del record["settings"]["contact_solver"]
    log.write_text("".join(json.dumps(r) + "\n" for r in records))
    assert _run(tmp_path, 2, contact_solver="noslip")["trials_reused"] == 2
    summary = tmp_path / "summary.json"
    old = json.loads(summary.read_text())
    del old["settings"]["contact_solver"]
    summary.write_text(json.dumps(old))
    assert (
        hb.resummarize(tmp_path, console=Console(quiet=True))["results"]["nominal"]["episodes"] == 2
    )
    # They ran noslip, not the default of today (hard-friction).
    assert _run(tmp_path, 1)["trials_reused"] == 0


def test_place_errors_measure_each_placed_box_against_its_true_target(tmp_path):
    from hanoi_tamp.trace import TraceWriter
    from hanoi_tamp.trace.schema import HeaderRecord, SkillEndRecord, StateSampleRecord

    path = tmp_path / "t.jsonl"
    with TraceWriter(path) as write:
        header = HeaderRecord(
            world="mujoco",
            planner="pyperplan",
            goal_source="<x>",
            goal_pddl="(and)",
            max_replans=1,
            locations={"l3": (2.0, 0.0, 0.0)},
        )
        write(header)

        def place(action, end):
            write(
                SkillEndRecord(
                    time=end,
                    invocation=1,
                    kind="place",
                    action=action,
                    outcome="success",
                    start=end - 10.0,
                    duration=10.0,
                )
            )

        def sample(time, boxes):
            write(StateSampleRecord(time=time, robot_believed=(0, 0, 0), boxes_true=boxes))

        sample(9.9, {"b2": (1.0, 0.0, 0.15, 0.0)})  # still in the hands: not this one
        place("(putdown b2 l3)", 10.0)
        sample(10.5, {"b2": (2.03, -0.01, 0.15, 0.05)})
        place("(stack b1 b2 l3)", 20.0)
        # b1 sits 2 cm off b2 and turned 0.1 rad from it (and a quarter turn, the same box)
        sample(20.5, {"b2": (2.03, -0.01, 0.15, 0.05), "b1": (2.05, -0.01, 0.45, 0.15 + 1.5708)})
    errors = hb.place_errors(path)
    assert [e["onto"] for e in errors] == ["floor", "box"]
    assert errors[0]["dx"] == pytest.approx(0.03) and errors[0]["dyaw"] == pytest.approx(0.05)
    assert errors[1]["dx"] == pytest.approx(0.02) and errors[1]["dy"] == pytest.approx(0.0)
    assert errors[1]["dyaw"] == pytest.approx(0.1, abs=1e-4)
    summary = hb.summarize_setting([_record(True, 7, 28) | {"place_errors": errors}], boxes=3)
    assert summary["place_error"]["floor"]["distance_m"]["mean"] == pytest.approx(
        math.hypot(0.03, 0.01)
    )
    assert summary["place_error"]["box"]["yaw_rad"]["n"] == 1
