"""Perception model (gating, noise, drop-outs, memory, odometry) and the symbolic state from it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from hanoi_tamp.planning.state import SymbolicState
from hanoi_tamp.world.localization import PoseFilter
from hanoi_tamp.world.perception import (
    GroundTruth,
    Perception,
    PerceptionConfig,
    TrueBox,
    footprint_yaw,
    quat_from_yaw,
    quat_mul,
    up_axis,
    yaw_of_quat,
)
from hanoi_tamp.world.symbolic import PerceptionError, symbolic_state_from_percept

EDGE = 0.3
TOWERS = {
    "l1": (2.0, 0.0, 0.0),
    "l2": (2.0 * math.cos(2 * math.pi / 3), 2.0 * math.sin(2 * math.pi / 3), 2 * math.pi / 3),
    "l3": (2.0 * math.cos(-2 * math.pi / 3), 2.0 * math.sin(-2 * math.pi / 3), -2 * math.pi / 3),
}
NOISE_FREE = PerceptionConfig(noise_free=True)


def box(name: str, x: float, y: float, z: float, yaw: float = 0.0, size=EDGE) -> TrueBox:
    return TrueBox(name, np.array([x, y, z]), quat_from_yaw(yaw), np.full(3, size, dtype=float))


def hanoi_boxes() -> dict[str, TrueBox]:
    """b3 on the floor at l1, b2 on it, b1 on top."""
    x, y, _ = TOWERS["l1"]
    return {
        "b3": box("b3", x, y, 0.15),
        "b2": box("b2", x, y, 0.45),
        "b1": box("b1", x, y, 0.75),
    }


def truth_at(
    x: float = 0.0,
    y: float = 0.0,
    yaw: float = 0.0,
    boxes: dict[str, TrueBox] | None = None,
    towers=None,
    time: float = 0.0,
    pitch: float = 0.35,
) -> GroundTruth:
    """The robot's base at (x, y, yaw); a head camera 1.3 m up, pitched down by ``pitch``."""
    c, s = math.cos(yaw), math.sin(yaw)
    pitch_quat = np.array([math.cos(pitch / 2), 0.0, math.sin(pitch / 2), 0.0])
    return GroundTruth(
        time=time,
        base_pos=np.array([x, y, 0.75]),
        base_quat=quat_from_yaw(yaw),
        camera_pos=np.array([x + 0.05 * c, y + 0.05 * s, 1.3]),
        camera_quat=quat_mul(quat_from_yaw(yaw), pitch_quat),
        boxes=hanoi_boxes() if boxes is None else boxes,
        towers=TOWERS if towers is None else towers,
    )


def xy_error(percept, truth: GroundTruth) -> float:
    return float(np.linalg.norm(percept.base_pos[:2] - truth.base_pos[:2]))


# --- gating ---------------------------------------------------------------------------------


def test_box_in_front_is_seen_and_behind_is_not():
    perception = Perception(NOISE_FREE, np.random.default_rng(0))
    assert sorted(perception.reset(truth_at(yaw=0.0)).boxes) == ["b1", "b2", "b3"]
    perception = Perception(NOISE_FREE, np.random.default_rng(0))
    assert perception.reset(truth_at(yaw=math.pi)).boxes == {}


def test_range_and_horizontal_fov_gating():
    boxes = {
        "near": box("near", 2.0, 0.0, 0.45),
        "far": box("far", 5.0, 0.0, 0.5),  # beyond max_range
        "side": box("side", 1.5, 2.5, 0.5),  # 59 deg off axis, outside the 86 deg FOV
        "close": box("close", 0.15, 0.0, 1.3),  # under min_range of the camera
    }
    percept = Perception(NOISE_FREE, np.random.default_rng(0)).reset(truth_at(boxes=boxes))
    assert sorted(percept.boxes) == ["near"]


def test_occlusion_callback_is_honoured_for_boxes_and_towers():
    calls = []

    def occluded(camera_pos, point, name):
        calls.append(name)
        return name in ("b2", None)

    perception = Perception(NOISE_FREE, np.random.default_rng(0), occluded=occluded)
    perception.reset(truth_at())
    percept = perception.update(truth_at(time=0.1))
    assert sorted(percept.boxes) == ["b1", "b3"]
    assert not percept.towers["l1"].visible and not percept.localized
    assert None in calls and "b2" in calls


def test_omniscient_sees_everything_even_behind():
    config = PerceptionConfig(noise_free=True, omniscient=True)
    percept = Perception(config, np.random.default_rng(0)).reset(truth_at(yaw=math.pi))
    assert sorted(percept.boxes) == ["b1", "b2", "b3"]
    assert all(t.visible for t in percept.towers.values())


# --- drop-outs and noise --------------------------------------------------------------------


def visibility_pattern(seed: int, updates: int, config: PerceptionConfig) -> list[bool]:
    perception = Perception(config, np.random.default_rng(seed))
    perception.reset(truth_at())
    pattern = []
    for k in range(updates):
        percept = perception.update(truth_at(time=0.05 * (k + 1)))
        pattern.extend(b.visible for _, b in sorted(percept.boxes.items()))
        pattern.append(percept.towers["l1"].visible)
    return pattern


def test_dropouts_occur_at_about_dropout_prob_and_are_reproducible():
    config = PerceptionConfig(dropout_prob=0.1)
    pattern = visibility_pattern(3, 1500, config)
    missed = 1.0 - float(np.mean(pattern))
    assert missed == pytest.approx(0.1, abs=0.015)  # 6000 detections: std of the rate 0.004
    assert visibility_pattern(3, 300, config) == pattern[: 300 * 4]
    assert visibility_pattern(4, 300, config) != pattern[: 300 * 4]


def test_default_dropout_rate():
    pattern = visibility_pattern(5, 1500, PerceptionConfig())
    assert 1.0 - float(np.mean(pattern)) == pytest.approx(0.02, abs=0.008)


def test_position_noise_grows_with_range():
    boxes = {"near": box("near", 1.0, 0.0, 0.9), "far": box("far", 3.5, 0.0, 0.5)}
    config = PerceptionConfig(dropout_prob=0.0)
    truth = truth_at(boxes=boxes, towers={})  # no tower tags, standing still: no base error
    perception = Perception(config, np.random.default_rng(11))
    perception.reset(truth)
    errors = {"near": [], "far": []}
    for _ in range(400):
        percept = perception.update(truth)
        for name in errors:
            errors[name].append(percept.boxes[name].pos - boxes[name].pos)
    std = {name: float(np.std(np.array(e)[:, 0])) for name, e in errors.items()}
    near_range = float(np.linalg.norm(boxes["near"].pos - truth.camera_pos))
    expected_near = config.pos_noise_base + config.pos_noise_per_m * near_range
    assert std["near"] == pytest.approx(expected_near, rel=0.2)
    assert std["far"] > 1.6 * std["near"]


def test_noise_free_is_exact():
    truth = truth_at(x=0.3, y=-0.2, yaw=0.1)
    perception = Perception(NOISE_FREE, np.random.default_rng(0))
    for percept in (perception.reset(truth), perception.update(truth)):
        assert percept.base_pose_2d == pytest.approx((0.3, -0.2, 0.1), abs=1e-12)
        np.testing.assert_allclose(percept.base_quat, truth.base_quat, atol=1e-12)
        for name, true_box in truth.boxes.items():
            seen = percept.boxes[name]
            np.testing.assert_allclose(seen.pos, true_box.pos, atol=1e-12)
            np.testing.assert_allclose(seen.quat, true_box.quat, atol=1e-12)
            np.testing.assert_allclose(seen.size, true_box.size, atol=1e-12)
        tower = percept.towers["l1"]
        assert (tower.x, tower.y, tower.yaw) == pytest.approx(TOWERS["l1"], abs=1e-12)


def test_box_in_base_frame():
    boxes = {"b1": box("b1", 1.0, 2.0, 0.45, yaw=math.pi / 2 + 0.1)}
    truth = truth_at(x=1.0, y=1.0, yaw=math.pi / 2, boxes=boxes, towers={})
    percept = Perception(NOISE_FREE, np.random.default_rng(0)).reset(truth)
    pos, yaw = percept.box_in_base("b1")
    np.testing.assert_allclose(pos, [1.0, 0.0, 0.45], atol=1e-12)
    assert yaw == pytest.approx(0.1)
    with pytest.raises(KeyError, match="b9"):
        percept.box_in_base("b9")


# --- memory and odometry --------------------------------------------------------------------


def test_last_seen_memory_keeps_estimate_out_of_view():
    perception = Perception(NOISE_FREE, np.random.default_rng(0))
    first = perception.reset(truth_at(yaw=0.0, time=0.0))
    later = perception.update(truth_at(yaw=math.pi, time=1.0))
    for name, belief in later.boxes.items():
        assert not belief.visible
        assert belief.last_seen == 0.0
        np.testing.assert_array_equal(belief.pos, first.boxes[name].pos)
    assert first.boxes["b1"].visible  # the earlier percept is a snapshot, not a live view


def test_a_blind_camera_sees_nothing_until_its_drop_out_ends():
    perception = Perception(NOISE_FREE, np.random.default_rng(0))
    perception.reset(truth_at(time=0.0))
    perception.blind(until=2.0)
    blind = perception.update(truth_at(time=1.0))
    assert blind.boxes and not any(b.visible for b in blind.boxes.values())
    assert all(b.last_seen == 0.0 for b in blind.boxes.values())  # remembered, not seen
    seeing = perception.update(truth_at(time=2.0))
    assert all(b.visible and b.last_seen == 2.0 for b in seeing.boxes.values())


def test_odometry_drift_grows_with_distance_and_tower_tag_corrects_it():
    towers = {"l1": (-7.5, 0.0, 0.0)}  # ahead of the robot walking along -x, out of range first
    config = PerceptionConfig(dropout_prob=0.0)
    at = {1.0: [], 3.0: [], "fixed": []}
    for seed in range(25):
        perception = Perception(config, np.random.default_rng(seed))
        perception.reset(truth_at(yaw=math.pi, boxes={}, towers=towers))
        for step in range(1, 251):  # 2 cm a tick; the drift does not depend on the rate
            x = -0.02 * step
            truth = truth_at(x=x, yaw=math.pi, boxes={}, towers=towers, time=0.04 * step)
            percept = perception.update(truth)
            if step in (50, 150):
                assert not percept.localized
                at[step / 50].append(xy_error(percept, truth))
        assert percept.localized
        at["fixed"].append(xy_error(percept, truth))
    rms = {k: math.sqrt(float(np.mean(np.square(v)))) for k, v in at.items()}
    assert rms[1.0] > 0.005
    assert rms[3.0] > 1.3 * rms[1.0]
    assert max(at["fixed"]) < 0.06  # a few sigma of tag noise at ~2.8 m
    assert rms["fixed"] < 0.5 * rms[3.0]


def test_same_seed_gives_identical_percepts():
    def run(seed: int) -> list[dict]:
        perception = Perception(PerceptionConfig(), np.random.default_rng(seed))
        out = [perception.reset(truth_at()).to_dict()]
        for k in range(1, 60):
            truth = truth_at(x=0.01 * k, yaw=0.02 * k - 0.6, time=0.05 * k)
            out.append(perception.update(truth).to_dict())
        return out

    assert run(7) == run(7)
    assert run(7) != run(8)


def test_update_before_reset_and_bad_config_fail_early():
    with pytest.raises(RuntimeError, match="reset"):
        Perception(NOISE_FREE, np.random.default_rng(0)).update(truth_at())
    with pytest.raises(ValidationError):
        PerceptionConfig(dropout_prob=1.5)
    with pytest.raises(ValidationError):
        PerceptionConfig(fov=1.0)


# --- symbolic state -------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(10))
def test_fresh_hanoi_scene_is_hanoi_3(seed):
    percept = Perception(PerceptionConfig(), np.random.default_rng(seed)).reset(truth_at())
    perceived = symbolic_state_from_percept(percept)
    assert perceived.state == SymbolicState.hanoi(3)
    assert list(perceived.state.towers) == ["l1", "l2", "l3"]
    assert perceived.unseen == [] and perceived.unplaced == []


def test_hanoi_scene_behind_robot_with_omniscient_perception():
    config = PerceptionConfig(omniscient=True)
    percept = Perception(config, np.random.default_rng(0)).reset(truth_at(yaw=math.pi))
    assert symbolic_state_from_percept(percept).state == SymbolicState.hanoi(3)


def test_robot_near_a_tower_is_at_it():
    percept = Perception(NOISE_FREE, np.random.default_rng(0)).reset(truth_at(x=1.0))
    assert symbolic_state_from_percept(percept).state == SymbolicState.hanoi(3, robot_at="l1")


def test_knocked_off_box_on_the_floor_gets_a_spot():
    boxes = hanoi_boxes()
    boxes["b1"] = box("b1", 2.0, 0.8, 0.15, yaw=0.3)
    percept = Perception(PerceptionConfig(), np.random.default_rng(1)).reset(truth_at(boxes=boxes))
    perceived = symbolic_state_from_percept(percept)
    state = perceived.state
    assert state.boxes == ["b1", "b2", "b3"]
    assert state.towers == {"l1": ["b3", "b2"], "l2": [], "l3": [], "spot-b1": ["b1"]}
    assert list(state.towers)[-1] == "spot-b1"
    assert perceived.spots["spot-b1"][:2] == pytest.approx((2.0, 0.8), abs=0.05)


def test_box_on_a_loose_box_shares_its_spot():
    boxes = hanoi_boxes()
    boxes["b2"] = box("b2", 2.0, 0.8, 0.15)
    boxes["b1"] = box("b1", 2.02, 0.8, 0.45)
    del boxes["b3"]
    percept = Perception(NOISE_FREE, np.random.default_rng(0)).reset(truth_at(boxes=boxes))
    state = symbolic_state_from_percept(percept).state
    assert state.towers["spot-b2"] == ["b2", "b1"]
    assert state.towers["l1"] == []


def test_unseen_boxes_raise_or_are_listed():
    def occluded(camera_pos, point, name):
        return name == "b1"

    perception = Perception(NOISE_FREE, np.random.default_rng(0), occluded=occluded)
    percept = perception.reset(truth_at())
    with pytest.raises(PerceptionError, match=r"\['b1'\]") as caught:
        symbolic_state_from_percept(percept)
    assert "\n" not in str(caught.value)
    perceived = symbolic_state_from_percept(percept, allow_unseen=True)
    assert perceived.unseen == ["b1"]
    assert perceived.state.boxes == ["b2", "b3"]
    assert perceived.state.towers["l1"] == ["b3", "b2"]


def test_held_box_is_out_of_the_towers_and_a_floating_one_is_unplaced():
    boxes = hanoi_boxes()
    boxes["b1"] = box("b1", 0.9, 0.0, 1.0)  # in the robot's hands, in front of it
    percept = Perception(NOISE_FREE, np.random.default_rng(0)).reset(truth_at(boxes=boxes))
    state = symbolic_state_from_percept(percept, holding="b1").state
    assert state.holding == "b1"
    assert state.towers["l1"] == ["b3", "b2"]
    assert state.boxes == ["b1", "b2", "b3"]

    with pytest.raises(PerceptionError, match="b1"):
        symbolic_state_from_percept(percept)
    perceived = symbolic_state_from_percept(percept, allow_unplaced=True)
    assert perceived.unplaced == ["b1"]
    assert perceived.state.boxes == ["b2", "b3"]


def test_a_box_level_with_a_stack_top_but_off_its_tower_rests_on_it():
    # b2 remembered 0.33 m off the tower (a far view through a drifted heading), its bottom
    # level with b3's top: on b3.  At stack height 0.6 m from anything it is unplaced.
    x, y, _ = TOWERS["l1"]
    boxes = {"b3": box("b3", x, y, 0.15), "b2": box("b2", x + 0.1, y + 0.315, 0.45)}
    percept = Perception(NOISE_FREE, np.random.default_rng(0)).reset(truth_at(boxes=boxes))
    assert symbolic_state_from_percept(percept).state.towers["l1"] == ["b3", "b2"]
    boxes["b2"] = box("b2", x + 0.6, y, 0.45)
    percept = Perception(NOISE_FREE, np.random.default_rng(0)).reset(truth_at(boxes=boxes))
    with pytest.raises(PerceptionError, match="b2"):
        symbolic_state_from_percept(percept)


def test_size_order_is_by_footprint():
    x, y, _ = TOWERS["l1"]
    boxes = {  # names deliberately against size: "big" is the largest
        "big": box("big", x, y, 0.175, size=0.35),
        "mid": box("mid", x, y, 0.35 + 0.15, size=0.30),
        "tiny": box("tiny", x, y, 0.65 + 0.13, size=0.26),
    }
    percept = Perception(PerceptionConfig(), np.random.default_rng(0)).reset(truth_at(boxes=boxes))
    state = symbolic_state_from_percept(percept).state
    assert state.boxes == ["tiny", "mid", "big"]
    assert state.towers["l1"] == ["big", "mid", "tiny"]


def test_a_held_box_is_let_go_once_the_hands_close_on_nothing():
    from types import SimpleNamespace

    from hanoi_tamp.execution.session_world import SessionWorld

    boxes = hanoi_boxes()
    boxes["b1"] = box("b1", 0.4, 0.0, 0.95)  # last seen in the hands, in front of the robot
    percept = Perception(NOISE_FREE, np.random.default_rng(0)).reset(truth_at(boxes=boxes))
    width = float(percept.boxes["b1"].size[1])

    def session(separation: float):
        hands = {"left": (0.4, separation / 2, 0.2), "right": (0.4, -separation / 2, 0.2)}
        observation = SimpleNamespace(diagnostics=SimpleNamespace(hands=hands))
        backend = SimpleNamespace(instance=SimpleNamespace(robot_start=(0.0, 0.0, 0.0)))
        return SimpleNamespace(
            held_box="b1", percept=percept, observe=lambda: observation, backend=backend
        )

    holding = SessionWorld(session(width + 0.09))  # palms on the faces
    assert holding.perceive().state.holding == "b1"
    dropped = SessionWorld(session(width - 0.05))  # closed past where the faces were
    with pytest.raises(PerceptionError, match="b1"):  # not held: where is it?
        dropped.perceive()
    assert dropped.session.held_box is None


def test_the_world_view_and_the_trace_give_a_rolled_box_its_footprint_yaw():
    # Boxes roll a quarter turn in the grip.  With the x axis pointing up, the x axis's
    # heading is noise, and it was the yaw a box stacked onto this one was squared to
    # (traced, Hanoi nominal seed 1045 at 8a426c3: b1 set 15° off b2's faces).
    from types import SimpleNamespace

    from hanoi_tamp.execution.session_world import SessionWorld

    boxes = hanoi_boxes()
    footprint = 0.3
    half = math.pi / 4
    roll = np.array([math.cos(half), 0.0, math.sin(half), 0.0])  # x axis up
    for tilt in (0.02, -0.02):  # tipped a little along a diagonal of its footprint
        s = math.sin(tilt / 2) / math.sqrt(2)
        wobble = np.array([math.cos(tilt / 2), 0.0, s, s])
        rolled = quat_mul(quat_mul(quat_from_yaw(footprint), roll), wobble)
        boxes["b2"] = TrueBox("b2", boxes["b2"].pos, rolled, boxes["b2"].size)
        truth = truth_at(boxes=boxes)
        percept = Perception(NOISE_FREE, np.random.default_rng(0)).reset(truth)
        session = SimpleNamespace(
            held_box=None,
            time=0.0,
            percept=percept,
            backend=SimpleNamespace(
                instance=SimpleNamespace(robot_start=(0.0, 0.0, 0.0)),
                ground_truth=lambda truth=truth: truth,
            ),
        )
        world = SessionWorld(session)
        sample = world.state_sample()
        for yaw in (
            world.perceive().boxes["b2"].yaw,
            sample.boxes_perceived["b2"][3],
            sample.boxes_true["b2"][3],
        ):
            assert math.remainder(yaw - footprint, math.pi / 2) == pytest.approx(0.0, abs=1e-3)


# --- the pose estimate ----------------------------------------------------------------------


def test_pose_filter_averages_noisy_fixes_and_trusts_odometry_by_its_variance():
    rng = np.random.default_rng(3)
    truth = np.array([1.0, -0.5, 0.3])
    pose_filter = PoseFilter((1.0, -0.5, 0.3))
    pose_filter.predict(np.array([0.0, 0.0, 0.0]), np.array([0.05, 0.05, 0.05]) ** 2)
    fix_std = np.array([0.02, 0.02, 0.03])
    for _ in range(100):
        pose_filter.correct(truth + rng.normal(0.0, fix_std), fix_std**2)
    error = pose_filter.pose - truth
    assert np.all(np.abs(error) < 0.4 * fix_std)  # 100 fixes: std / 10 expected
    assert np.all(pose_filter.std < 0.2 * fix_std)
    # A step moves the estimate in the base frame and widens it.
    before, start = pose_filter.std.copy(), pose_filter.pose
    pose_filter.predict(np.array([0.1, 0.0, 0.0]), np.array([1e-4, 1e-4, 1e-4]))
    assert pose_filter.pose[0] == pytest.approx(start[0] + 0.1 * math.cos(start[2]))
    assert np.all(pose_filter.std > before)


def test_filtered_localization_beats_jumping_to_each_fix():
    towers = {"l1": (-5.5, 0.0, 0.0)}  # comes into range half-way through a 3 m walk
    errors = {"filter": [], "reset": []}
    for mode in errors:
        config = PerceptionConfig(dropout_prob=0.0, localization=mode)
        for seed in range(20):
            perception = Perception(config, np.random.default_rng(seed))
            perception.reset(truth_at(yaw=math.pi, boxes={}, towers=towers))
            for step in range(1, 191):  # 150 steps of 2 cm, then 40 updates standing
                x = -0.02 * min(step, 150)
                truth = truth_at(x=x, yaw=math.pi, boxes={}, towers=towers, time=0.1 * step)
                percept = perception.update(truth)
            assert percept.localized
            errors[mode].append(xy_error(percept, truth))
    rms = {k: math.sqrt(float(np.mean(np.square(v)))) for k, v in errors.items()}
    assert rms["filter"] < 0.4 * rms["reset"]


@pytest.mark.parametrize("yaw", [0.3, -2.0])
def test_footprint_yaw_is_steady_for_a_box_rolled_onto_its_side(yaw):
    upright = quat_from_yaw(yaw)
    assert footprint_yaw(upright) == pytest.approx(yaw_of_quat(upright))
    # rolled a quarter turn about its own y axis, then wobbling a little about it
    for wobble in (-0.05, 0.0, 0.05):
        half = 0.5 * (math.pi / 2 + wobble)
        rolled = quat_mul(upright, np.array([math.cos(half), 0.0, math.sin(half), 0.0]))
        # the footprint keeps its heading mod a quarter turn; x's heading is gone
        offset = (footprint_yaw(rolled) - yaw + math.pi / 4) % (math.pi / 2) - math.pi / 4
        assert offset == pytest.approx(0.0, abs=1e-6)


def test_up_axis_is_the_box_edge_nearest_vertical_pointing_up():
    assert up_axis(np.array([1.0, 0, 0, 0])) == pytest.approx((0.0, 0.0, 1.0))
    # Upside down (half a turn about x): still the vertical edge, pointing up.
    assert up_axis(np.array([0.0, 1.0, 0, 0])) == pytest.approx((0.0, 0.0, 1.0))
    # Leaning 20° forwards (a turn about y): the top points along +x by sin 20°.
    a = math.radians(20)
    up = up_axis(np.array([math.cos(a / 2), 0.0, math.sin(a / 2), 0.0]))
    assert up == pytest.approx((math.sin(a), 0.0, math.cos(a)))
    # On its side (a quarter turn about x): its y edge is now the vertical one.
    q = np.array([math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0])
    assert up_axis(q) == pytest.approx((0.0, 0.0, 1.0))
