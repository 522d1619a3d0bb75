"""`hanoi-tamp instance` and `hanoi-tamp scene`: files, a headless PNG, one-line errors."""

import json

from hanoi_tamp.world.instance import HanoiInstance
from tests.conftest import invoke


def test_instance_sample_is_reproducible(tmp_path):
    first, second = tmp_path / "a.json", tmp_path / "b.json"
    assert invoke("instance", "sample", "--seed", 7, "--dr", "--out", first).exit_code == 0
    assert invoke("instance", "sample", "--seed", 7, "--dr", "--out", second).exit_code == 0
    assert json.loads(first.read_text()) == json.loads(second.read_text())
    assert HanoiInstance.load(first).dr_enabled


def test_scene_png_headless(tmp_path):
    png = tmp_path / "scene.png"
    result = invoke("scene", "--seed", 3, "--png", png)
    assert result.exit_code == 0, result.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 10_000  # a real picture, not a blank


def test_scene_from_instance_file(tmp_path):
    instance = tmp_path / "i.json"
    assert (
        invoke("instance", "sample", "--seed", 2, "--robot", "h1", "--out", instance).exit_code == 0
    )
    png = tmp_path / "h1.png"
    assert invoke("scene", "--instance", instance, "--png", png).exit_code == 0
    assert png.exists()


def test_bad_instance_and_robot_give_one_line(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"seed": 1}')
    result = invoke("scene", "--instance", bad, "--png", tmp_path / "x.png")
    assert result.exit_code == 2
    assert result.stderr.count("\n") == 1 and "bad.json" in result.stderr
    result = invoke("instance", "sample", "--seed", 1, "--robot", "atlas", "--out", bad)
    assert result.exit_code == 2 and "unknown robot 'atlas'" in result.stderr
    result = invoke("scene", "--seed", 1, "--camera", "ceiling", "--png", tmp_path / "x.png")
    assert result.exit_code == 2 and "unknown camera" in result.stderr
