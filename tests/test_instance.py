"""Instance sampling against the published distribution, DR, and the instance file form."""

import json
import math

import numpy as np
import pytest

from hanoi_tamp.errors import BadInputError
from hanoi_tamp.world.instance import (
    POINT_MASS,
    SAMPLING,
    HanoiInstance,
    sample_instance,
)
from hanoi_tamp.world.randomization import DR_RANGES, DynamicsParams, sample_dynamics

BODIES = ["pelvis", "torso_link", "left_knee_link", "right_knee_link"]
JOINTS = ["left_knee_joint", "right_knee_joint", "waist_yaw_joint"]
N_SAMPLES = 1000


@pytest.fixture(scope="module")
def instances() -> list[HanoiInstance]:
    return [sample_instance(seed) for seed in range(N_SAMPLES)]


def _within(value: float, bounds: tuple[float, float]) -> bool:
    return bounds[0] <= value <= bounds[1]


def test_every_sample_satisfies_the_published_constraints(instances):
    for inst in instances:
        assert _within(inst.radius, SAMPLING.radius)
        assert [t.name for t in inst.towers] == ["l1", "l2", "l3"]
        points = np.array([[t.x, t.y] for t in inst.towers])
        np.testing.assert_allclose(np.linalg.norm(points, axis=1), inst.radius, rtol=1e-12)
        for i in range(3):
            for j in range(i + 1, 3):
                assert np.linalg.norm(points[i] - points[j]) >= SAMPLING.min_tower_separation
        for t in inst.towers:
            wrapped = math.remainder(t.yaw - math.atan2(t.y, t.x), 2 * math.pi)
            assert abs(wrapped) < 1e-9
        assert [b.name for b in inst.boxes] == ["b1", "b2", "b3"]
        assert [b.category for b in inst.boxes] == ["small", "medium", "large"]
        for b in inst.boxes:
            assert all(_within(edge, SAMPLING.size_bins[b.category]) for edge in b.size)
            assert _within(b.mass, SAMPLING.mass) and b.mass >= POINT_MASS
            assert _within(b.friction, SAMPLING.friction)
            assert (b.rolling_friction, b.torsional_friction) == (0.02, 0.005)
        assert (inst.start_tower, inst.goal_tower, inst.robot_start) == ("l1", "l3", (0, 0, 0))
        assert not inst.dr_enabled


def test_samples_look_uniform(instances):
    radius = np.array([inst.radius for inst in instances])
    mass = np.array([b.mass for inst in instances for b in inst.boxes])
    friction = np.array([b.friction for inst in instances for b in inst.boxes])
    # Tolerances are >= 5 standard errors of the mean for 1000 (3000) draws.
    assert abs(radius.mean() - 2.0) < 0.05
    assert radius.min() < 1.52 and radius.max() > 2.48
    assert abs(mass.mean() - 1.75) < 0.08
    assert mass.min() < 0.52 and mass.max() > 2.98
    assert abs(friction.mean() - 0.6) < 0.01
    assert friction.min() < 0.502 and friction.max() > 0.698
    for category, (low, high) in SAMPLING.size_bins.items():
        boxes = [b for inst in instances for b in inst.boxes if b.category == category]
        edges = np.array([b.size for b in boxes])
        assert abs(edges.mean() - (low + high) / 2) < 0.002
        assert edges.min() < low + 0.001 and edges.max() > high - 0.001
    # Rejection of whole angle triples keeps each tower's direction uniform on the circle.
    quadrants = np.histogram(
        [t.yaw for inst in instances for t in inst.towers], bins=4, range=(-np.pi, np.pi)
    )[0]
    assert all(abs(count - 750) < 120 for count in quadrants)


def test_same_seed_same_instance_and_different_seeds_differ():
    assert sample_instance(42).model_dump() == sample_instance(42).model_dump()
    assert sample_instance(42).model_dump() != sample_instance(43).model_dump()
    with_dr = sample_instance(42, dr=True, body_names=BODIES, joint_names=JOINTS)
    assert with_dr == sample_instance(42, dr=True, body_names=BODIES, joint_names=JOINTS)


def test_save_load_round_trip(tmp_path):
    for inst in (
        sample_instance(3),
        sample_instance(4, n_boxes=5, goal_tower="l2", dr=True, body_names=BODIES),
    ):
        path = tmp_path / f"instance_{inst.seed}.json"
        inst.save(path)
        assert HanoiInstance.load(path).model_dump() == inst.model_dump()
        assert json.loads(path.read_text())["seed"] == inst.seed


def test_dr_within_table_ranges_and_leaves_the_scene_unchanged():
    for seed in range(50):
        inst = sample_instance(seed, dr=True, body_names=BODIES, joint_names=JOINTS)
        assert inst.dr_enabled
        dyn = inst.dynamics
        assert set(dyn.body_mass_scale) == set(dyn.com_scale) == set(BODIES)
        assert set(dyn.joint_damping_scale) == set(JOINTS)
        assert all(_within(s, DR_RANGES["body_mass_scale"]) for s in dyn.body_mass_scale.values())
        assert all(
            _within(s, DR_RANGES["joint_damping_scale"]) for s in dyn.joint_damping_scale.values()
        )
        assert all(_within(s, DR_RANGES["com_scale"]) for s in dyn.com_scale.values())
        assert _within(dyn.friction_scale, DR_RANGES["friction_scale"])
        assert 0.002 <= dyn.comm_delay <= 0.004
        scene = {"radius", "towers", "boxes", "robot_start", "start_tower", "goal_tower"}
        plain = sample_instance(seed)
        assert inst.model_dump(include=scene) == plain.model_dump(include=scene)


def test_nominal_dynamics_and_independent_draws():
    nominal = DynamicsParams.nominal(BODIES, JOINTS)
    assert set(nominal.body_mass_scale.values()) == {1.0}
    assert set(nominal.joint_damping_scale.values()) == {1.0}
    assert set(nominal.com_scale.values()) == {1.0}
    assert (nominal.friction_scale, nominal.comm_delay) == (1.0, 0.0)
    drawn = sample_dynamics(np.random.default_rng(0), BODIES, JOINTS)
    assert len(set(drawn.body_mass_scale.values())) == len(BODIES)
    with pytest.raises(BadInputError, match="more than once"):
        sample_dynamics(np.random.default_rng(0), ["pelvis", "pelvis"], JOINTS)


def test_five_boxes_have_strictly_increasing_size_bins():
    width = (0.35 - 0.26) / 5
    bins = [(0.26 + k * width, 0.26 + (k + 1) * width) for k in range(5)]
    for seed in range(100):
        inst = sample_instance(seed, n_boxes=5)
        assert [b.name for b in inst.boxes] == [f"b{k}" for k in range(1, 6)]
        assert [b.category for b in inst.boxes] == [f"size-{k}" for k in range(1, 6)]
        for box, (low, high) in zip(inst.boxes, bins):
            assert all(low - 1e-12 <= edge <= high + 1e-12 for edge in box.size)
        for smaller, larger in zip(inst.boxes, inst.boxes[1:]):
            assert max(smaller.size) <= min(larger.size)


def test_tower_lookup():
    inst = sample_instance(0)
    assert inst.tower("l2") is inst.towers[1]
    with pytest.raises(BadInputError, match=r"unknown tower 'l9'; valid: \['l1', 'l2', 'l3'\]"):
        inst.tower("l9")


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"n_boxes": 0}, "n_boxes"),
        ({"dr": True}, "body names"),
        ({"goal_tower": "l1"}, "must differ"),
        ({"goal_tower": "l7"}, "goal_tower 'l7'"),
    ],
)
def test_bad_sampler_arguments(kwargs, needle):
    with pytest.raises(BadInputError, match=needle):
        sample_instance(0, **kwargs)


def _edit(data: dict, case: str) -> dict:
    if case == "wrong type":
        data["boxes"][1]["mass"] = "heavy"
    elif case == "same towers":
        data["goal_tower"] = data["start_tower"]
    elif case == "unknown field":
        data["gravity"] = 9.81
    elif case == "light box":
        data["boxes"][0]["mass"] = 0.1
    elif case == "duplicate box":
        data["boxes"][1]["name"] = "b1"
    return data


@pytest.mark.parametrize(
    ("case", "needle"),
    [
        ("missing file", "cannot read instance file"),
        ("invalid json", "not valid JSON"),
        ("wrong type", "boxes.1.mass"),
        ("same towers", "start_tower and goal_tower"),
        ("unknown field", "gravity"),
        ("light box", "boxes.0.mass"),
        ("duplicate box", "boxes: names ['b1']"),
    ],
)
def test_bad_instance_files_fail_with_one_line(tmp_path, case, needle):
    path = tmp_path / "instance.json"
    if case == "invalid json":
        path.write_text('{"seed": 1,\n "radius": }\n')
    elif case != "missing file":
        path.write_text(json.dumps(_edit(sample_instance(1).model_dump(mode="json"), case)))
    with pytest.raises(BadInputError) as caught:
        HanoiInstance.load(path)
    message = str(caught.value)
    assert str(path) in message
    assert needle in message
    assert "\n" not in message


def test_start_platform_defaults_to_none_and_older_files_load(tmp_path):
    inst = sample_instance(1)
    assert inst.start_platform == 0.0
    data = inst.model_dump(mode="json")
    del data["start_platform"]  # a version-1 file written before the field existed
    path = tmp_path / "old.json"
    path.write_text(json.dumps(data))
    assert HanoiInstance.load(path) == inst
    raised = inst.model_copy(update={"start_platform": 0.4})
    raised.save(tmp_path / "new.json")
    assert HanoiInstance.load(tmp_path / "new.json").start_platform == 0.4


def test_negative_start_platform_fails_with_one_line(tmp_path):
    data = sample_instance(1).model_dump(mode="json") | {"start_platform": -0.1}
    path = tmp_path / "instance.json"
    path.write_text(json.dumps(data))
    with pytest.raises(BadInputError) as caught:
        HanoiInstance.load(path)
    assert "start_platform" in str(caught.value)
    assert "\n" not in str(caught.value)
