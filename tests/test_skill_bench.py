"""The skill benchmark's plumbing: arguments, seeds, draws, summaries and resuming (no physics)."""

import json
import math
from dataclasses import asdict

import pytest

from benchmarks import skill_bench as sb
from benchmarks import trials


def _run(status="success", reason="", truth=True, failed=(), duration=10.0, **extra) -> dict:
    return {
        "status": status,
        "reason": reason,
        "duration": duration,
        "wall": 1.0,
        "foot_force": {"mean": 160.0, "std": 20.0, "left_share": 0.5},
        "com_error": {"mean": 0.01, "max": 0.02},
        "com_offset": {"mean": 0.03, "max": 0.05},
        "collided_with": [],
        "contact_ticks": 0,
        "truth": {"success": truth, "failed": list(failed), **extra},
        "events": [],
    }


def _record(scenario: str, seed: int, dr: bool = True, **fields) -> dict:
    trial = sb.Trial(scenario, dr, seed)
    return {
        "key": trial.key,
        **asdict(trial),
        "setting": trial.setting,
        "settings": asdict(sb.Settings()),
        "error": None,
        **fields,
    }


def _placed(position: float, yaw: float, ok: bool = True) -> dict:
    return _run(
        truth=ok,
        failed=() if ok else ("position",),
        position_error_cm=position,
        along_error_cm=-position,  # short of the target
        yaw_error_deg=yaw,
        height_error_cm=0.5,
        resting_upright=True,
    )


def test_trials_use_base_seed_plus_index_per_scenario_and_setting():
    trials = sb.make_trials(["goto", "pickup-place"], 3, (False, True), base_seed=10)
    assert len(trials) == 12
    assert len({t.key for t in trials}) == 12
    assert sorted({t.seed for t in trials}) == [10, 11, 12]
    assert trials[0].key == "goto/nominal/10"


def test_carry_middle_takes_the_middle_box_of_a_two_box_stack():
    settings = sb.Settings()
    top, target, _ = sb.carry_instance(sb.Trial("goto-with-box", False, 3), settings)
    middle, target_m, _ = sb.carry_instance(sb.Trial("carry-middle", False, 3), settings)
    assert [b.name for b in top.boxes] == ["b1", "b2", "b3"]
    assert [b.name for b in middle.boxes] == ["b2", "b3"]
    assert middle.boxes == top.boxes[1:] and middle.towers == top.towers
    for instance, tower in ((top, target), (middle, target_m)):
        assert tower != instance.start_tower
    # the robot stands off the same widest box, at the start tower
    assert middle.robot_start == pytest.approx(top.robot_start)


def test_carry_floor_carries_one_hanoi_box_from_the_floor_to_another_tower():
    from hanoi_tamp.world.instance import SAMPLING

    settings = sb.Settings()
    instance, tower, draw = sb.floor_carry_instance(sb.Trial("carry-floor", False, 4), settings)
    again, tower_dr, draw_dr = sb.floor_carry_instance(sb.Trial("carry-floor", True, 4), settings)
    (box,) = instance.boxes
    assert instance.start_platform == 0.0 and tower != instance.start_tower
    assert all(SAMPLING.size_range[0] <= e <= SAMPLING.size_range[1] for e in box.size)
    assert box.mass == pytest.approx(draw.mass)
    assert (tower_dr, draw_dr) == (tower, draw)  # the same draw with DR


def test_carry_floor_heavy_draws_its_box_mass_from_the_top_of_the_hanoi_range():
    settings = sb.Settings()
    masses = [
        sb.floor_carry_instance(sb.Trial("carry-floor-heavy", False, s), settings)[0].boxes[0].mass
        for s in range(20)
    ]
    assert all(sb.HEAVY_MASS[0] <= m <= sb.HEAVY_MASS[1] for m in masses)
    assert len(set(masses)) == 20


def test_floor_move_draws_large_hanoi_boxes_over_the_whole_mass_range():
    from hanoi_tamp.world.instance import SAMPLING

    settings = sb.Settings()
    boxes = [
        sb.floor_carry_instance(sb.Trial("floor-move", False, s), settings)[0].boxes[0]
        for s in range(30)
    ]
    low, high = SAMPLING.size_bins["large"]
    assert all(low <= e <= high for b in boxes for e in b.size)
    masses = [b.mass for b in boxes]
    assert min(masses) < 1.5 and max(masses) > 2.5  # not only the heavy ones


def test_benchmark_draws_are_seeded_and_the_same_with_and_without_dr():
    a = sb.draw_pickup(sb.trial_rng(sb.Trial("pickup-place", False, 5)))
    b = sb.draw_pickup(sb.trial_rng(sb.Trial("pickup-place", True, 5)))
    c = sb.draw_pickup(sb.trial_rng(sb.Trial("pickup-place", False, 6)))
    assert a == b
    assert a != c
    draws = [sb.draw_pickup(sb.trial_rng(sb.Trial("pickup-place", True, s))) for s in range(400)]
    low, high = sb.BOX_RANGES["edge_m"]
    assert all(low <= edge <= high for d in draws for edge in d.size)
    assert all(sb.BOX_RANGES["mass_kg"][0] <= d.mass <= sb.BOX_RANGES["mass_kg"][1] for d in draws)
    assert all(0.0 <= d.support <= sb.SUPPORT_RANGE[1] for d in draws)
    assert all(abs(d.yaw_offset) <= sb.YAW_OFFSET for d in draws)
    floor = sum(d.support == 0.0 for d in draws)
    assert 0.04 * len(draws) < floor < 0.2 * len(draws)
    assert sum(d.support < sb.LOW_SUPPORT for d in draws) > floor  # some low platforms too


def test_floor_pickups_draw_hanoi_boxes_on_the_floor():
    from hanoi_tamp.world.instance import SAMPLING

    draws = [
        sb.draw_floor_pickup(sb.trial_rng(sb.Trial("pickup-floor", False, s))) for s in range(50)
    ]
    low, high = SAMPLING.size_range
    assert all(low <= edge <= high for d in draws for edge in d.size)
    assert all(d.support == 0.0 for d in draws)
    assert len({d.size for d in draws}) == 50


def test_turned_standoff_keeps_the_distance_and_faces_the_tower():
    from hanoi_tamp.world.instance import TowerSpec
    from skills.standoff import standoff_pose

    tower = TowerSpec(name="l1", x=2.0, y=0.5, yaw=0.3)
    square = standoff_pose((2.0, 0.5), 0.3, 0.3, (0.0, 0.0))
    assert sb.turned_standoff(tower, 0.3, 0.0) == pytest.approx(square)
    x, y, yaw = sb.turned_standoff(tower, 0.3, 0.25)
    assert yaw == pytest.approx(square[2] + 0.25)
    assert math.hypot(2.0 - x, 0.5 - y) == pytest.approx(math.hypot(2 - square[0], 0.5 - square[1]))
    assert math.atan2(0.5 - y, 2.0 - x) == pytest.approx(yaw)  # the tower is straight ahead


def test_yaw_error_is_taken_mod_90_degrees():
    assert sb._mod90(math.radians(91.0)) == pytest.approx(math.radians(1.0))
    assert sb._mod90(math.radians(-44.0)) == pytest.approx(math.radians(44.0))
    assert sb._mod90(math.radians(180.0)) == pytest.approx(0.0, abs=1e-12)


def test_pickup_place_summary_counts_both_definitions_and_low_boxes():
    records = [
        _record("pickup-place", 0, low=True, pickup=_run(), place=_placed(2.0, 1.0)),
        _record("pickup-place", 1, low=False, pickup=_run(), place=_placed(4.0, 3.0, ok=False)),
        _record(
            "pickup-place",
            2,
            low=True,
            pickup=_run("failure", "target unreachable: box centre 0.15 m", False, ["lifted"]),
            place=None,
        ),
        # the skill says success, ground truth disagrees: not a success, and counted
        _record("pickup-place", 3, low=False, pickup=_run(truth=False, failed=["held_only"])),
        _record("pickup-place", 4, low=False, error="RuntimeError: boom"),
    ]
    records[3]["place"] = None
    s = sb.summarize(records)["pickup-place"]["dr"]
    assert (s["trials"], s["errors"], s["unreachable"]) == (5, 1, 1)
    pick = s["all"]["pickup"]
    assert pick["runs"] == 4
    assert pick["success"] == 0.5
    assert pick["success_skill"] == 0.75
    assert pick["success_truth"] == 0.5
    assert (pick["skill_yes_truth_no"], pick["skill_no_truth_yes"]) == (1, 0)
    assert pick["failure_reasons"] == {"target unreachable": 1, "ground truth: held_only": 1}
    place = s["all"]["place"]
    assert place["runs"] == 2 and place["success"] == 0.5
    assert place["success_of_trials"] == 0.25
    assert place["position_error_cm"]["mean"] == pytest.approx(3.0)
    assert place["yaw_error_deg"]["max"] == pytest.approx(3.0)
    low = s["low"]
    assert low["trials"] == 2
    assert low["pickup"]["success"] == 0.5 and low["place"]["success"] == 1.0


def test_goto_summary_errors_collisions_and_tolerance():
    def goto(position, yaw, ok, collided=(), status="success"):
        run = _run(
            status,
            "" if status == "success" else "timeout after 40 s, 9 cm from the target",
            ok,
            () if ok else ("position",),
            position_error_cm=position,
            yaw_error_deg=yaw,
            tolerance_cm=5.0,
            tolerance_deg=4.0,
        )
        run["collided_with"] = list(collided)
        run["collision"] = bool(collided)
        return run

    records = [
        _record("goto", 0, goto=goto(1.0, 1.0, True)),
        _record("goto", 1, goto=goto(3.0, 2.0, True, ["b3"])),
        _record("goto", 2, goto=goto(9.0, 1.0, False, status="failure")),
        _record("goto", 3, dr=False, goto=goto(2.0, 0.5, True)),
    ]
    summary = sb.summarize(records)["goto"]
    g = summary["dr"]["goto"]
    assert g["runs"] == 3
    assert g["success"] == pytest.approx(2 / 3)
    assert g["within_tolerance"] == pytest.approx(2 / 3)
    assert g["collision_trials"] == 1
    assert g["position_error_cm"]["mean"] == pytest.approx(13 / 3)
    assert g["failure_reasons"] == {"timeout after # s, # cm from the target": 1}
    assert summary["nominal"]["goto"]["runs"] == 1
    assert sb.tables(sb.summarize(records))  # renders


@pytest.mark.parametrize("scenario", sb.MOVE_SCENARIOS)
def test_move_summary_scores_the_carry_and_the_place_after_it(scenario):
    def carry(ok=True):
        run = _run(truth=ok, failed=() if ok else ("box_held",), position_error_cm=2.0)
        run["truth"] |= {"yaw_error_deg": 1.0, "tolerance_cm": 6.0, "tolerance_deg": 4.0}
        run["collision"], run["dropped"] = False, not ok
        return run

    records = [
        _record(scenario, 0, pickup=_run(), goto=carry(), place=_placed(2.0, 1.0)),
        _record(scenario, 1, pickup=_run(), goto=carry(), place=_placed(12.0, 3.0, False)),
        _record(scenario, 2, pickup=_run(), goto=carry(False), place=None),
    ]
    s = sb.summarize(records)[scenario]["dr"]
    assert s["goto_with_box"]["runs"] == 3 and s["goto_with_box"]["dropped"] == 1
    assert s["place"]["runs"] == 2
    assert s["place"]["success"] == pytest.approx(0.5)
    assert s["place"]["position_error_cm"]["mean"] == pytest.approx(7.0)  # both came to rest
    assert s["place"]["along_error_cm"]["mean"] == pytest.approx(-7.0)
    (table,) = sb.tables({scenario: {"dr": s}})
    assert "place (on the floor)" in list(table.columns[0].cells)


def test_resume_skips_finished_trials_and_torn_lines(tmp_path):
    log = trials.TrialLog(tmp_path / "trials.jsonl")
    log.append(_record("goto", 0))
    other = _record("goto", 1) | {"settings": {"robot": "h1", "bench_version": 1}}
    log.append(other)
    with log.path.open("a") as f:
        f.write('{"key": "goto/dr/2", "sett')  # killed mid-line
    log = trials.TrialLog(log.path)
    log.append(_record("goto", 3))
    finished = trials.load_finished(log.path, sb.Settings())
    assert sorted(finished) == ["goto/dr/0", "goto/dr/3"]


def test_main_summarizes_a_finished_log_without_running(tmp_path):
    out_dir = tmp_path / "runs"
    log = trials.TrialLog(out_dir / "trials.jsonl")
    for seed in range(2):
        goto = _run(position_error_cm=1.0, yaw_error_deg=1.0, tolerance_cm=5.0, tolerance_deg=4.0)
        goto["collision"] = False
        log.append(_record("goto", seed, goto=goto))
    out = tmp_path / "result.json"
    argv = ["--scenarios", "goto", "--trials", "2", "--dr", "on", "--out", str(out)]
    assert sb.main([*argv, "--out-dir", str(out_dir)]) == 0
    result = json.loads(out.read_text())
    assert result["trials_run"] == 0 and result["trials_reused"] == 2
    assert set(result["git"]) == {"commit", "modified"}
    assert result["summary"]["goto"]["dr"]["goto"]["success"] == 1.0
    assert result["ranges"]["box_edge_m"] == [0.2, 0.4]
    assert result["settings"]["seeds"].startswith("0..1")


@pytest.mark.parametrize(
    "argv",
    [["--trials", "0"], ["--workers", "0"], ["--dr", "maybe"], ["--scenarios", "dance"]],
)
def test_bad_arguments_exit(argv, tmp_path):
    with pytest.raises(SystemExit):
        sb.main([*argv, "--out-dir", str(tmp_path)])


def test_a_crashing_trial_is_an_error_record(monkeypatch):
    def boom(trial, settings):
        raise RuntimeError("no\nphysics")

    monkeypatch.setitem(sb.TRIALS, "goto", boom)
    record = sb.run_trial(sb.Trial("goto", False, 0), sb.Settings())
    assert record["error"] == "RuntimeError: no physics"
    assert record["key"] == "goto/nominal/0"


@pytest.mark.slow
def test_one_goto_trial_with_physics():
    record = sb.run_trial(sb.Trial("goto", False, 1), sb.Settings())
    assert record["error"] is None
    run = record["goto"]
    assert run["status"] in ("success", "failure", "fell", "capped")
    assert run["foot_force"]["mean"] > 0
    assert "position_error_cm" in run["truth"]


def test_stats_skip_missing_values_and_report_the_spread():
    summary = trials.stats([3.0, None, 1.0, 2.0])
    assert summary["n"] == 3 and summary["median"] == 2.0
    assert (summary["min"], summary["max"], summary["p95"]) == (1.0, 3.0, 3.0)
    assert trials.stats([None]) is None


def test_provenance_names_the_numerical_packages_results_depend_on():
    header = trials.provenance("test", "benchmarks.test", [])
    assert header["packages"]["numpy"] and header["packages"]["qpsolvers"]
    assert set(header["packages"]) == set(trials.RESULT_PACKAGES)


def test_grip_sink_is_the_held_box_sliding_rate_after_the_grip_settles():
    # Seated 1 cm in the first 3 s, then sliding 0.1 cm/s: only the slide counts.
    samples = [(t, -0.01 * min(t, 3.0) / 3.0 - 0.001 * max(t - 3.0, 0.0)) for t in range(13)]
    assert sb.grip_sink(samples) == pytest.approx(0.001)
    assert sb.grip_sink([(t, 0.0) for t in range(13)]) == pytest.approx(0.0, abs=1e-12)
    assert sb.grip_sink(samples[:5]) is None  # under 2 s left after the settling
    assert sb.grip_sink([]) is None
