"""The MuJoCo world: scenes for both robots, standing under constant PD, monitors, perception."""

import math

import numpy as np
import pytest

from hanoi_tamp.backends.mujoco_backend import MujocoBackend
from hanoi_tamp.errors import BadInputError
from hanoi_tamp.planning import SymbolicState
from hanoi_tamp.robots import load_robot
from hanoi_tamp.world.instance import sample_instance
from hanoi_tamp.world.perception import PerceptionConfig
from hanoi_tamp.world.scene import build_scene, robot_body_and_joint_names
from hanoi_tamp.world.symbolic import symbolic_state_from_percept
from wbc.signals import JointTargets


def instance_for(robot_name: str, seed: int, dr: bool):
    robot = load_robot(robot_name)
    bodies, joints = robot_body_and_joint_names(robot) if dr else ((), ())
    return robot, sample_instance(
        seed, robot=robot_name, dr=dr, body_names=bodies, joint_names=joints
    )


def run(backend: MujocoBackend, seconds: float, targets=None) -> None:
    hold = targets or JointTargets.hold(backend.robot.standing_q)
    for _ in range(int(round(seconds / backend.control_dt))):
        backend.step(hold)


@pytest.mark.parametrize("robot_name", ["g1", "h1"])
@pytest.mark.parametrize("seed", [0, 11, 123])
def test_scene_builds_for_any_seed(robot_name, seed):
    robot, instance = instance_for(robot_name, seed, dr=True)
    model, index = build_scene(instance, robot)
    assert model.nu == 2 * len(robot.joints)  # a PD servo and a torque motor per joint
    assert set(index.box_bodies) == {"b1", "b2", "b3"}
    # Gains and torque limits are the spec's, not the model file's stiff servos.
    assert np.allclose(model.actuator_gainprm[index.servos, 0], robot.kp)
    joints = model.dof_jntid[index.joint_dof]
    assert np.allclose(model.jnt_actfrcrange[joints, 1], robot.torque_limits)


@pytest.mark.parametrize("robot_name", ["g1", "h1"])
@pytest.mark.parametrize("dr", [False, True])
def test_standing_30s_under_constant_targets(robot_name, dr):
    robot, instance = instance_for(robot_name, 5, dr)
    backend = MujocoBackend(instance, robot)
    backend.reset()
    run(backend, 30.0)
    assert backend.time == pytest.approx(30.0)
    assert backend.events == []
    height = backend.data.xpos[backend.index.base_body][2]
    assert height > 0.9 * robot.nominal_base_height
    # The initial tower stays stacked: b1 on b2 on b3 on the floor at l1.
    supports = backend.monitor.supports(backend.data)
    assert (supports["b1"].kind, supports["b1"].under) == ("box", "b2")
    assert (supports["b2"].kind, supports["b2"].under) == ("box", "b3")
    assert (supports["b3"].kind, supports["b3"].tower) == ("floor", "l1")


def test_comm_delay_comes_from_the_instance():
    _, instance = instance_for("g1", 2, dr=True)
    backend = MujocoBackend(instance)
    assert 0.002 <= backend.delay <= 0.004
    assert MujocoBackend(sample_instance(2)).delay == 0.0


def test_torques_respect_limits():
    backend = MujocoBackend(sample_instance(1))
    backend.reset()
    wild = JointTargets.hold(backend.robot.standing_q + 2.0)
    backend.step(wild)
    assert np.all(np.abs(backend.last_torque) <= backend.robot.torque_limits + 1e-9)
    assert np.any(np.isclose(np.abs(backend.last_torque), backend.robot.torque_limits))


def test_proprioception_is_sane_when_standing():
    backend = MujocoBackend(sample_instance(1))
    proprio = backend.reset()
    run(backend, 1.0)
    proprio = backend.proprioception()
    assert proprio.q.shape == (29,)
    assert np.linalg.norm(proprio.accel) == pytest.approx(9.81, abs=0.5)  # gravity only
    assert abs(proprio.imu_quat[0]) > 0.99  # upright
    total = sum(proprio.foot_force.values())
    assert total == pytest.approx(33.3 * 9.81, rel=0.15)


def test_monitor_detects_scripted_fall():
    backend = MujocoBackend(sample_instance(1))
    backend.reset()
    backend.push(np.array([60.0, 0.0, 0.0]), duration=0.1)
    run(backend, 3.0)
    kinds = [event.kind for event in backend.events]
    assert "fall" in kinds


def test_monitor_detects_scripted_drop():
    backend = MujocoBackend(sample_instance(1))
    backend.reset()
    # Toss the top box up and away: it flies unsupported, as if dropped from a height.
    backend.nudge_box("b1", np.array([0.0, 0.0, 6.0]) * 2.0, duration=0.05)
    run(backend, 1.0)
    drops = [event for event in backend.events if event.kind == "drop"]
    assert drops and drops[0].detail.startswith("b1")


def test_monitor_detects_scripted_collapse():
    backend = MujocoBackend(sample_instance(1))
    backend.reset()
    instance = backend.instance
    tower = instance.tower(instance.start_tower)
    outward = np.array([math.cos(tower.yaw), math.sin(tower.yaw), 0.0])
    backend.nudge_box("b2", 8.0 * outward, duration=0.05)  # knock the middle box out
    run(backend, 3.0)
    kinds = [event.kind for event in backend.events]
    assert "collapse" in kinds
    assert "fall" not in kinds


def test_monitor_detects_hanoi_rule_violation_by_support():
    backend = MujocoBackend(sample_instance(1))
    backend.reset()
    monitor = backend.monitor
    monitor._rank = {"b1": 2, "b2": 1, "b3": 0}  # pretend sizes are reversed
    monitor.check(backend.data)
    assert any(event.kind == "rule_violation" for event in backend.events)


def facing_start_tower(seed: int) -> MujocoBackend:
    """A reset backend whose robot faces the start tower, as it does looking for the boxes."""
    instance = sample_instance(seed)
    start = instance.tower(instance.start_tower)
    facing = instance.model_copy(update={"robot_start": (0.0, 0.0, math.atan2(start.y, start.x))})
    backend = MujocoBackend(facing)
    backend.reset()
    return backend


def test_fresh_instance_is_perceived_as_the_hanoi_start():
    backend = facing_start_tower(9)
    perceived = symbolic_state_from_percept(backend.perceive())
    assert perceived.state == SymbolicState.hanoi(3)


def test_a_tower_with_a_stack_on_it_still_gives_pose_fixes():
    # The tag lies on the marker beside the stack: a ray to the tower's centre meets the
    # bottom box, one to the tag does not (when the test point was the centre, a robot
    # among three covered towers went without a fix for 70 s: 14 cm of drift, Hanoi DR
    # seed 1016, and a knee on the box it was to pick up).
    backend = facing_start_tower(9)
    instance = backend.instance
    start = instance.tower(instance.start_tower)
    truth = backend.ground_truth()
    centre = np.array([start.x, start.y, 0.0])
    assert backend._occluded(truth.camera_pos, centre, None)
    assert np.linalg.norm(truth.tower_tags[start.name][:2] - centre[:2]) > max(
        max(box.size[:2]) / 2 for box in instance.boxes
    )
    percept = backend.perceive()
    assert percept.towers[start.name].visible and percept.localized


def test_omniscient_perception_gives_the_hanoi_start_from_any_heading():
    backend = MujocoBackend(sample_instance(4), perception=PerceptionConfig(omniscient=True))
    backend.reset()
    assert symbolic_state_from_percept(backend.percept).state == SymbolicState.hanoi(3)


def test_perception_noise_is_seeded_and_observable():
    def box_estimates(perception_seed):
        instance = sample_instance(9)
        start = instance.tower(instance.start_tower)
        facing = instance.model_copy(
            update={"robot_start": (0.0, 0.0, math.atan2(start.y, start.x))}
        )
        backend = MujocoBackend(facing, perception_seed=perception_seed)
        backend.reset()
        return [backend.perceive().boxes["b1"].pos.copy() for _ in range(20)]

    first, again, other = box_estimates(1), box_estimates(1), box_estimates(2)
    assert np.array_equal(np.array(first), np.array(again))
    assert not np.array_equal(np.array(first), np.array(other))
    assert np.std(np.array(first)[:, 0]) > 1e-4  # noisy, not exact


def test_unknown_robot_and_missing_joint(tmp_path):
    with pytest.raises(BadInputError, match="unknown robot 'atlas'"):
        load_robot("atlas")
    spec = (load_robot("g1").spec_dir / "g1.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        spec.replace("left_knee_joint", "left_knee_jnt").replace("mjcf: asset:", "mjcf: asset:")
    )
    with pytest.raises(BadInputError, match="joint 'left_knee_jnt' is not in the MJCF"):
        load_robot(bad)
    missing = tmp_path / "missing.yaml"
    missing.write_text(spec.replace("asset:mujoco_menagerie/unitree_g1/g1.xml", "nowhere.xml"))
    with pytest.raises(BadInputError, match="MJCF file not found"):
        load_robot(missing)


def test_start_platform_holds_the_stack_and_counts_as_support():
    from hanoi_tamp.world.scene import PLATFORM_INSET, START_PLATFORM

    instance = sample_instance(3, n_boxes=1).model_copy(update={"start_platform": 0.45})
    backend = MujocoBackend(instance)
    backend.reset()
    run(backend, 1.0)
    model, index = backend.model, backend.index
    assert index.platform_geom >= 0
    assert model.geom(index.platform_geom).name == START_PLATFORM
    box = instance.boxes[0]
    # A static geom, its footprint inside the bottom box's, its top at the platform height.
    half = model.geom_size[index.platform_geom]
    assert model.body_weldid[model.geom_bodyid[index.platform_geom]] == 0
    assert half[:2] == pytest.approx(np.array(box.size[:2]) / 2 - PLATFORM_INSET)
    assert half[2] * 2 == pytest.approx(0.45)
    z = backend.data.xpos[index.box_bodies[box.name]][2]
    assert z == pytest.approx(0.45 + box.size[2] / 2, abs=3e-3)
    support = backend.monitor.supports(backend.data)[box.name]
    assert (support.kind, support.tower, support.on_platform) == ("floor", "l1", True)
    assert backend.events == []  # resting on the platform is neither a drop nor a collapse


def test_no_platform_by_default():
    backend = MujocoBackend(sample_instance(3, n_boxes=1))
    assert backend.index.platform_geom == -1
    backend.reset()
    support = backend.monitor.supports(backend.data)["b1"]
    assert (support.kind, support.on_platform) == ("floor", False)


def test_the_g1_hands_are_solid_and_only_feet_and_hands_may_touch_the_floor():
    backend = MujocoBackend(sample_instance(0))
    model, index, monitor = backend.model, backend.index, backend.monitor
    names = {model.body(int(model.geom_bodyid[g])).name for g in index.robot_geoms}
    hands = [
        g
        for g in index.robot_geoms
        if model.geom_dataid[g] >= 0 and model.mesh(model.geom_dataid[g]).name.endswith("hand")
    ]
    assert len(hands) == 2  # the rubber hands collide
    feet = [g for geoms in index.foot_geoms.values() for g in geoms]
    assert not any(monitor._is_body_geom[g] for g in [*hands, *feet])
    knee = [g for g in index.robot_geoms if "knee" in model.body(int(model.geom_bodyid[g])).name]
    assert knee and all(monitor._is_body_geom[g] for g in knee)
    assert "pelvis" in names


def test_rubber_palms_get_the_specs_torsional_friction():
    robot = load_robot("g1")
    for value in (robot.contact_torsional_friction, 0.011):
        model, index = build_scene(
            sample_instance(0), robot.model_copy(update={"contact_torsional_friction": value})
        )
        meshes = {
            g: model.mesh(model.geom_dataid[g]).name
            for g in index.robot_geoms
            if model.geom_dataid[g] >= 0
        }
        palms = [g for g, name in meshes.items() if name in robot.contact_meshes]
        assert len(palms) == 2
        assert all(model.geom_friction[g, 1] == pytest.approx(value) for g in palms)
        # Everything else keeps the MJCF's (small) torsional friction.
        others = [g for g in index.robot_geoms if g not in palms]
        assert all(model.geom_friction[g, 1] < 0.01 for g in others)
    with pytest.raises(ValueError, match="contact_torsional_friction"):
        robot.model_validate(robot.model_dump() | {"contact_torsional_friction": -0.1})


def test_an_unknown_contact_mesh_is_refused():
    robot = load_robot("g1").model_copy(update={"contact_meshes": ["left_paw"]})
    with pytest.raises(BadInputError, match=r"contact_meshes \['left_paw'\] are not meshes"):
        build_scene(sample_instance(0), robot)


def test_collision_excludes_keep_the_pelvis_and_hip_roll_links_apart():
    import mujoco

    robot = load_robot("g1")
    model, _ = build_scene(sample_instance(0), robot)
    pairs = set()
    for signature in model.exclude_signature:
        first, second = int(signature) >> 16, int(signature) & 0xFFFF
        pairs.add(frozenset((model.body(first).name, model.body(second).name)))
    assert pairs == {frozenset(pair) for pair in robot.collision_excludes}
    assert frozenset(("pelvis", "left_hip_roll_link")) in pairs
    # the rest of the robot still collides with itself (no blanket self-collision off)
    assert not model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    bad = robot.model_copy(update={"collision_excludes": [("pelvis", "tail_link")]})
    with pytest.raises(BadInputError, match=r"collision_excludes names \['tail_link'\]"):
        build_scene(sample_instance(0), bad)


def test_every_tower_is_an_obstacle_even_with_its_stack_unseen_or_carried():
    from hanoi_tamp.backends.session import UNSEEN_STACK_RADIUS, stack_obstacles
    from skills.base import BoxObservation

    towers = {"l1": (0.0, 0.0, 0.0), "l2": (1.5, 0.0, 0.0)}
    big = BoxObservation("b3", np.array([0.02, 0.0, 0.17]), 0.0, np.full(3, 0.40))
    held = BoxObservation("b1", np.array([1.0, 1.0, 0.9]), 0.0, np.full(3, 0.27))
    obstacles = {o.name: o for o in stack_obstacles({"b3": big, "b1": held}, towers, "b1")}
    assert set(obstacles) == {"l1", "l2"}  # the carried box is no obstacle, nor loose
    assert obstacles["l1"].radius == pytest.approx(math.hypot(0.4, 0.4) / 2)
    # nothing perceived on l2 (its boxes hidden, or it is empty): still a disc
    assert obstacles["l2"].radius == pytest.approx(UNSEEN_STACK_RADIUS)
    assert (obstacles["l2"].x, obstacles["l2"].y) == (1.5, 0.0)


def test_a_tower_disc_follows_boxes_set_down_off_the_mark_and_covers_them():
    from hanoi_tamp.backends.session import stack_obstacles
    from skills.base import BoxObservation

    towers = {"l1": (0.0, 0.0, 0.0)}
    bottom = BoxObservation("b2", np.array([-0.12, 0.0, 0.15]), 0.0, np.full(3, 0.30))
    top = BoxObservation("b1", np.array([-0.08, 0.03, 0.45]), 0.0, np.full(3, 0.26))
    (disc,) = stack_obstacles({"b2": bottom, "b1": top}, towers)
    for box in (bottom, top):
        reach = math.hypot(box.pos[0] - disc.x, box.pos[1] - disc.y) + math.hypot(*box.size[:2]) / 2
        assert reach <= disc.radius + 1e-9
    # the bottom box's far corner on the robot's side (-x) is inside; round the mark it was not
    assert disc.x - disc.radius <= -0.12 - math.hypot(0.3, 0.3) / 2 + 1e-9


def test_a_pull_on_a_named_body_is_applied_and_an_unknown_body_refused():
    backend = MujocoBackend(sample_instance(1))
    backend.reset()
    backend.pull("b1", np.array([0.0, 0.0, 200.0]), duration=0.5)  # lifts the top box
    start = backend.data.xpos[backend.index.box_bodies["b1"]][2]
    run(backend, 0.3)
    assert backend.data.xpos[backend.index.box_bodies["b1"]][2] > start + 0.05
    with pytest.raises(BadInputError, match="no body named 'nowhere'"):
        backend.pull("nowhere", np.zeros(3), duration=1.0)


def test_contact_solver_is_chosen_by_name_and_an_unknown_one_is_refused():
    from hanoi_tamp.world.contact_solver import CONTACT_SOLVERS, get_contact_solver

    default = MujocoBackend(sample_instance(0))
    assert default.model.opt.noslip_iterations == 0 and default.model.opt.impratio == 100
    noslip = MujocoBackend(sample_instance(0), contact_solver="noslip")
    assert noslip.model.opt.noslip_iterations == 10 and noslip.model.opt.impratio == 10
    # Both stand the robot up from the same start: the hold on boxes is all that differs.
    for backend in (default, noslip):
        backend.reset()
        run(backend, 0.5)
        assert backend.data.qpos[backend.index.base_qpos + 2] > 0.6
    with pytest.raises(BadInputError, match="valid: " + ", ".join(CONTACT_SOLVERS)):
        get_contact_solver("rigid")
    with pytest.raises(BadInputError, match="unknown contact solver"):
        MujocoBackend(sample_instance(0), contact_solver="rigid")
