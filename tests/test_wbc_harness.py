"""The WBC harness: directive programs, validation, factory, `wbc demo`, the benchmark's metrics."""

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from benchmarks import wbc_bench
from hanoi_tamp.backends.mujoco_backend import MujocoBackend
from hanoi_tamp.cli.main import app
from hanoi_tamp.errors import BadInputError
from hanoi_tamp.robots import load_robot
from hanoi_tamp.world.instance import sample_instance
from hanoi_tamp.world.props import (
    CARRY_BOX,
    FAR_RADIUS,
    far_towers_instance,
    pedestal_with_box_hook,
)
from hanoi_tamp.world.scene import robot_body_and_joint_names
from wbc.controller import WholeBodyController
from wbc.directive import Directive, DirectiveLimits
from wbc.errors import DirectiveError, WBCInputError
from wbc.factory import make_controller
from wbc.program import (
    BUILTIN_PROGRAMS,
    DirectiveProgram,
    Segment,
    box_squeeze_hands,
    builtin_program,
    carry_pedestal,
    load_program,
)

runner = CliRunner()


@pytest.fixture(scope="module")
def g1():
    return load_robot("g1")


@pytest.fixture(scope="module")
def hold(g1):
    return make_controller(g1, kind="hold")


# --- programs ------------------------------------------------------------------
def walk_program(blend=0.3):
    return DirectiveProgram(
        [Segment(1.0), Segment(2.0, velocity=(0.3, 0.0, 0.0), stand=False), Segment(1.0)],
        blend=blend,
    )


def integrate(program: DirectiveProgram, dt=0.001):
    """Planar pose reached by a base that follows the program's velocities exactly."""
    x = y = yaw = 0.0
    for t in np.arange(0.0, program.duration, dt):
        vx, vy, wz = program.directive_at(t + dt / 2).planar_velocity()
        x += (vx * math.cos(yaw) - vy * math.sin(yaw)) * dt
        y += (vx * math.sin(yaw) + vy * math.cos(yaw)) * dt
        yaw += wz * dt
    return x, y, yaw


def test_velocity_ramps_and_stepping_continues_through_the_stop():
    program = walk_program()
    assert program.duration == pytest.approx(4.0)
    assert program.directive_at(0.5).velocity is None and program.directive_at(0.5).stand
    ramp_up = program.directive_at(1.15)
    assert not ramp_up.stand and ramp_up.velocity == pytest.approx((0.15, 0.0, 0.0))
    assert program.directive_at(2.0).velocity == pytest.approx((0.3, 0.0, 0.0))
    stopping = program.directive_at(3.15)  # decelerating: still stepping
    assert not stopping.stand and stopping.velocity == pytest.approx((0.15, 0.0, 0.0))
    stopped = program.directive_at(3.5)
    assert stopped.stand and stopped.velocity is None
    # The ramps cost no distance: speed x duration.
    assert integrate(program)[0] == pytest.approx(0.6, abs=1e-3)
    assert integrate(walk_program(blend=0.0))[0] == pytest.approx(0.6, abs=1e-3)


def test_scalars_joints_and_hands_blend_only_where_both_segments_set_them():
    first = Segment(
        1.0,
        base_height=0.75,
        arm_joints={"left_elbow_joint": 1.0},
        hands={"right": (0.3, -0.2, 0.1)},
    )
    second = Segment(
        2.0,
        base_height=0.55,
        base_pitch=0.3,
        arm_joints={"left_elbow_joint": 0.0, "left_wrist_roll_joint": 0.5},
        hands={"right": (0.4, -0.2, 0.0), "left": (0.3, 0.2, 0.0)},
        blend=1.0,
    )
    mid = DirectiveProgram([first, second]).directive_at(1.5)
    assert mid.base_height == pytest.approx(0.65)
    assert mid.base_pitch == 0.3  # switched on: at once
    assert mid.arm_joints == pytest.approx({"left_elbow_joint": 0.5, "left_wrist_roll_joint": 0.5})
    assert mid.hands["right"] == pytest.approx((0.35, -0.2, 0.05))
    assert mid.hands["left"] == (0.3, 0.2, 0.0)
    # A blend longer than its segment is clipped: the segment still ends on its values.
    short = DirectiveProgram([first, Segment(0.2, base_height=0.55, blend=5.0)])
    assert short.directive_at(0.999 + 0.2).base_height == pytest.approx(0.55, abs=1e-2)
    assert short.directive_at(10.0).base_height == 0.55  # after the end the last holds


def test_directives_handed_out_do_not_share_state():
    program = DirectiveProgram([Segment(1.0, hands={"left": (0.3, 0.2, 0.0)})])
    program.directive_at(0.5).hands.clear()
    assert program.directive_at(0.5).hands == {"left": (0.3, 0.2, 0.0)}


def test_builtin_programs_are_valid_and_walk_square_closes(hold):
    for name in BUILTIN_PROGRAMS:
        builtin_program(name).validate(hold.limits)
    x, y, yaw = integrate(builtin_program("walk-square"), dt=0.002)
    assert yaw == pytest.approx(2 * math.pi, abs=1e-2)
    assert math.hypot(x, y) < 0.1  # back near the start (corners are slightly rounded)
    assert builtin_program("stand").duration == 60.0
    stepping = builtin_program("step-in-place").directive_at(5.0)
    assert not stepping.stand and stepping.velocity == (0.0, 0.0, 0.0)
    assert builtin_program("carry-box").pedestal == carry_pedestal()


def test_floor_reach_program_is_valid_for_the_controller():
    from wbc.model_based import ModelBasedWBC

    limits = ModelBasedWBC(load_robot("g1")).limits
    program = wbc_bench.floor_reach_program(0.7566, 2).validate(limits)
    reaches = [s for s in program.segments if s.label == "reach"]
    assert len(reaches) == 2 and reaches[0].base_pitch == wbc_bench.HINGE_PITCH


def test_box_squeeze_hands():
    hands = box_squeeze_hands(0.35, forward=0.32, height=0.1)
    assert hands["left"] == pytest.approx((0.32, 0.157, 0.1))  # 1.8 cm inside the 0.175 m face
    assert hands["right"] == pytest.approx((0.32, -0.157, 0.1))
    assert box_squeeze_hands(0.3, 0.3, 0.0, squeeze=-0.05)["left"][1] == pytest.approx(0.2)


def test_program_files_load(tmp_path):
    yaml_file = tmp_path / "wave.yaml"
    yaml_file.write_text(
        "blend: 0.5\nsegments:\n  - {duration: 1.0}\n"
        "  - {duration: 2.0, stand: false, velocity: [0.2, 0, 0.1], label: walk}\n"
        "pedestal: {forward: 0.4, top_height: 0.6}\n"
    )
    program = load_program(yaml_file)
    assert program.name == "wave" and program.blend == 0.5 and program.duration == 3.0
    assert program.segments[1].label == "walk" and program.pedestal.top_height == 0.6
    json_file = tmp_path / "p.json"
    json_file.write_text(
        json.dumps({"name": "j", "segments": [{"duration": 2, "base_pitch": 0.1}]})
    )
    assert load_program(json_file).directive_at(1.0).base_pitch == 0.1


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("segments:\n  - {duration: 1.0}\n  - {duration: -2}\n", "segments.1.duration"),
        ("segments:\n  - {duration: 1.0, velocty: [0, 0, 0]}\n", "segments.0.velocty"),
        ("segments:\n  - {duration: 1.0, hands: {middle: [0, 0, 0]}}\n", "segments.0.hands"),
        ("segments:\n  - {duration: 1.0, velocity: [0.1, 0]}\n", "segments.0.velocity"),
        ("name: x\n", "segments: Field required"),
        ("segments: [{duration: 1.0\n", "not valid YAML"),
    ],
)
def test_bad_program_file_is_one_line_naming_file_and_field(tmp_path, text, expected):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(WBCInputError) as caught:
        load_program(path)
    message = str(caught.value)
    assert "bad.yaml" in message and expected in message and "\n" not in message


def test_unknown_program_and_invalid_segment(hold):
    with pytest.raises(WBCInputError, match="unknown program 'nosuch'"):
        load_program("nosuch")
    fast = DirectiveProgram([Segment(1.0), Segment(1.0, velocity=(2.0, 0, 0), stand=False)])
    with pytest.raises(WBCInputError, match=r"segment 1: vx = 2.0 is out of range"):
        fast.validate(hold.limits)


# --- directive validation (wbc/directive.py) -------------------------------------------
LIMITS = DirectiveLimits(
    arm_joints={"l_elbow": (-1.0, 2.0), "r_elbow": (-1.0, 2.0)},
    arm_side={"l_elbow": "left", "r_elbow": "right"},
)


@pytest.mark.parametrize(
    ("directive", "message"),
    [
        (Directive(velocity=(0.9, 0.0, 0.0)), "vx = 0.9 is out of range"),
        (Directive(velocity=(0.0, 0.0, -2.0)), "yaw_rate = -2.0 is out of range"),
        (Directive(velocity=(0.1, 0.0)), "velocity must be"),
        (Directive(base_height=0.3), "base_height = 0.3 is out of range"),
        (Directive(base_pitch=float("nan")), "base_pitch = nan"),
        (Directive(arm_joints={"l_elbow": 2.5}), "l_elbow = 2.5 is out of range"),
        (Directive(arm_joints={"l_knee": 0.1}), "unknown arm joint 'l_knee'; valid: l_elbow"),
        (Directive(hands={"middle": (0.3, 0, 0)}), "unknown hand 'middle'"),
        (Directive(hands={"left": (0.9, 0.3, 0.0)}), "beyond reach"),
        (Directive(hands={"left": (0.3, 0.2)}), "3 finite numbers"),
        (Directive(palms=(0.6, 0.0)), "palms needs hand targets"),
        (Directive(hands={"left": (0.3, 0.2, 0.0)}, palms=(2.0, 0.0)), "palm pitch = 2.0"),
        (Directive(hands={"left": (0.3, 0.2, 0.0)}, palms=(0.6,)), "palms must be (pitch, yaw)"),
        (
            Directive(arm_joints={"l_elbow": 0.5}, hands={"left": (0.3, 0.2, 0.0)}),
            "both arm joints (l_elbow) and a hand position are active for the left arm",
        ),
    ],
)
def test_directive_validation_errors(directive, message):
    with pytest.raises(DirectiveError) as caught:
        directive.validate(LIMITS)
    assert message in str(caught.value)


def test_directive_validation_accepts_one_arm_by_joints_the_other_by_hand():
    directive = Directive(
        velocity=(0.3, 0.0, 0.5),
        stand=False,
        base_height=0.6,
        arm_joints={"r_elbow": 1.0},
        hands={"left": (0.3, 0.2, 0.0)},
    )
    assert directive.validate(LIMITS) is directive


# --- factory and the hold controller --------------------------------------------------
def test_factory_hold_controller_holds_standing_pose_and_validates(g1, hold):
    assert isinstance(hold, WholeBodyController)
    backend = MujocoBackend(sample_instance(0), g1)
    proprio = backend.reset()
    assert np.allclose(hold.reset(proprio).q, g1.standing_q)
    assert np.allclose(
        hold.step(proprio, Directive(velocity=(0.3, 0, 0), stand=False)).q, g1.standing_q
    )
    assert hold.diagnostics.time == proprio.time
    with pytest.raises(DirectiveError):
        hold.step(proprio, Directive(base_height=2.0))
    with pytest.raises(WBCInputError, match="unknown controller 'nosuch'; valid: model-based"):
        make_controller(g1, kind="nosuch")


# --- props ----------------------------------------------------------------------------
def test_pedestal_box_rests_on_pedestal_and_far_towers(g1):
    instance = far_towers_instance(4, dr=True, robot=g1)
    bodies, joints = robot_body_and_joint_names(g1)
    sampled = sample_instance(4, dr=True, body_names=bodies, joint_names=joints)
    assert instance.dynamics == sampled.dynamics and instance.boxes == sampled.boxes
    assert instance.radius == FAR_RADIUS
    for tower in instance.towers:
        assert math.hypot(tower.x, tower.y) == pytest.approx(FAR_RADIUS)
    backend = MujocoBackend(
        instance, g1, spec_hook=pedestal_with_box_hook(0.35, 0.0, top_height=0.6, box_mass=2.0)
    )
    backend.reset()
    box = backend.model.body(CARRY_BOX).id
    assert backend.model.body_subtreemass[box] == pytest.approx(2.0)
    assert backend.data.xpos[box] == pytest.approx([0.35, 0.0, 0.6 + 0.175], abs=3e-3)
    with pytest.raises(BadInputError, match="carry box: mass"):
        pedestal_with_box_hook(0.3, 0.0, 0.6, box_mass=0.1)


# --- CLI ------------------------------------------------------------------------------
def test_wbc_demo_runs_a_short_program_with_the_hold_controller(tmp_path):
    program = tmp_path / "short.yaml"
    program.write_text(
        "segments:\n  - {duration: 0.5}\n  - {duration: 1.0, stand: false, velocity: [0.2, 0, 0]}\n"
    )
    result = runner.invoke(app, ["wbc", "demo", "--program", str(program), "--controller", "hold"])
    assert result.exit_code == 0, result.output
    assert "1.50 of 1.50 s simulated" in result.stdout and "events: none" in result.stdout
    assert "real-time factor" in result.stdout and "distance walked" in result.stdout


def test_wbc_demo_bad_input_is_one_line_exit_2(tmp_path):
    result = runner.invoke(app, ["wbc", "demo", "--program", "nosuch", "--controller", "hold"])
    assert result.exit_code == 2
    assert result.stderr.count("\n") == 1 and "unknown program 'nosuch'" in result.stderr
    bad = tmp_path / "bad.json"
    bad.write_text('{"segments": [{"duration": 1, "base_height": 5.0}]}')
    result = runner.invoke(app, ["wbc", "demo", "--program", str(bad), "--controller", "hold"])
    assert result.exit_code == 2 and result.stderr.count("\n") == 1
    assert "base_height = 5.0 is out of range" in result.stderr
    result = runner.invoke(app, ["wbc", "demo", "--program", "stand", "--controller", "nope"])
    assert result.exit_code == 2 and "unknown controller 'nope'" in result.stderr


def test_wbc_programs_lists_builtins():
    result = runner.invoke(app, ["wbc", "programs"])
    assert result.exit_code == 0
    for name in BUILTIN_PROGRAMS:
        assert name in result.stdout


@pytest.mark.slow
def test_wbc_demo_writes_a_video(tmp_path):
    program = tmp_path / "tiny.yaml"
    program.write_text("segments:\n  - {duration: 0.2}\n")
    video = tmp_path / "out.mp4"
    args = ["wbc", "demo", "--program", str(program), "--controller", "hold", "--video", video]
    result = runner.invoke(app, [str(a) for a in args])
    assert result.exit_code == 0, result.output
    assert video.stat().st_size > 1000 and "wrote" in result.stdout


# --- benchmark metrics -------------------------------------------------------------------
def trajectory(duration, dt, velocity_world, yaw_of_t):
    t = np.arange(0.0, duration + dt / 2, dt)
    xy = np.column_stack([velocity_world[0] * t, velocity_world[1] * t])
    return t, xy, yaw_of_t(t)


def test_windowed_velocity_of_a_translation_is_in_the_heading_frame():
    heading = 2.5  # rad; a pure translation at 0.3 m/s along it
    t, xy, yaw = trajectory(
        5.0, 0.01, 0.3 * np.array([np.cos(heading), np.sin(heading)]), lambda t: 0 * t + heading
    )
    planar, yaw_rate = wbc_bench.windowed_velocity(t, xy, yaw)
    assert planar == pytest.approx(np.tile([0.3, 0.0], (len(planar), 1)), abs=1e-9)
    assert yaw_rate == pytest.approx(0.0, abs=1e-9)
    # Moving to the base's left is +vy in the heading frame.
    left = heading + math.pi / 2
    t, xy, yaw = trajectory(
        5.0, 0.01, 0.2 * np.array([np.cos(left), np.sin(left)]), lambda t: 0 * t + heading
    )
    planar, _ = wbc_bench.windowed_velocity(t, xy, yaw)
    assert planar == pytest.approx(np.tile([0.0, 0.2], (len(planar), 1)), abs=1e-9)
    errors = wbc_bench.tracking_errors(t, xy, yaw, (0.0, 0.25, 0.0))
    assert errors["rms_planar"] == pytest.approx(0.05) and errors["heading_change"] == 0.0


def test_windowed_yaw_rate_of_a_constant_turn_across_the_wrap():
    t = np.arange(0.0, 6.0, 0.01)
    wrapped = np.angle(np.exp(1j * (3.0 + 0.8 * t)))  # crosses +-pi
    _, yaw_rate = wbc_bench.windowed_velocity(t, np.zeros((len(t), 2)), wrapped)
    assert yaw_rate == pytest.approx(0.8, abs=1e-9)


def test_a_perfect_arc_tracker_has_zero_error():
    v, w, dt = 0.4, 0.5, 0.01
    t = np.arange(0.0, 8.0, dt)
    yaw = 0.3 + w * t
    xy = np.column_stack(
        [(np.sin(yaw) - np.sin(0.3)) * v / w, -(np.cos(yaw) - np.cos(0.3)) * v / w]
    )
    errors = wbc_bench.tracking_errors(t, xy, yaw, (v, 0.0, w))
    assert errors["rms_planar"] < 1e-9 and errors["rms_yaw"] < 1e-9
    assert errors["mean_velocity"][0] < v  # the chord of the arc is shorter than the arc


# --- the benchmark end to end ------------------------------------------------------------
def bench(tmp_path, *extra):
    args = ["--quick", "--controller", "hold", "--workers", "1", "--dr", "off", "--trials", "1"]
    out = tmp_path / "wbc.json"
    code = wbc_bench.main([*args, *extra, "--out", str(out), "--out-dir", str(tmp_path / "trials")])
    assert code == 0
    return json.loads(out.read_text())


def test_bench_quick_runs_writes_json_and_resumes(tmp_path):
    first = bench(tmp_path, "--scenarios", "squat")
    squat = first["summary"]["squat"]["nominal"]
    assert squat["trials"] == 1 and squat["falls"] == 0 and squat["errors"] == 0
    assert first["trials_run"] == 1 and first["criteria"]["falls_and_drops_nominal"]["pass"]
    assert set(first["git"]) == {"commit", "modified"}  # which code the numbers came from
    log = tmp_path / "trials" / "trials.jsonl"
    assert len(log.read_text().splitlines()) == 1
    with log.open("a") as f:
        f.write('{"key": "squat/squat-ri')  # a line torn by a killed run
    again = bench(tmp_path, "--scenarios", "squat")
    assert again["trials_run"] == 0 and again["trials_reused"] == 1
    assert again["summary"] == first["summary"]
    lines = log.read_text().splitlines()
    assert len(lines) == 2 and json.loads(lines[0])["key"] == "squat/squat-rise/nominal/0"


def test_bench_push_and_carry_trials(g1):
    settings = wbc_bench.Settings(controller="hold", quick=True)
    push = wbc_bench.run_trial(wbc_bench.Trial("push", "stand-lateral-10", False, 1), settings)
    assert push["error"] is None and push["survived"]
    # Odd seed: pushed to the right of the heading (the robot starts facing +x).
    assert push["impulse"] == pytest.approx([0.0, -10.0, 0.0], abs=0.3)
    carry = wbc_bench.run_trial(wbc_bench.Trial("carry", "course", False, 0), settings)
    assert carry["error"] is None and not carry["fell"]
    # The hold controller never takes the box: it stays on the pedestal, untouched.
    assert carry["dropped"] and carry["drop"]["why"] == "box not touching the robot"


def test_a_carried_box_stays_pressed_from_both_sides_through_a_turn_in_place():
    # Traced (Hanoi): carried boxes were lost at the onset and the end of turns.
    from wbc.program import carry_stand, carry_turn, carry_walk, grasp_segments

    settings = wbc_bench.Settings()
    height = wbc_bench.nominal_height(settings)
    program = DirectiveProgram(
        [
            *grasp_segments(height),
            carry_walk(-0.5, -0.2, height, label="back"),
            carry_turn(math.pi / 2, 0.5, height, label="turn left"),
            carry_walk(1.5, 0.3, height, label="forward"),
            carry_turn(-math.pi / 2, 0.5, height, label="turn right"),
            carry_stand(1.0, height),
        ],
        name="turn",
        pedestal=carry_pedestal(),
    )
    p = program.pedestal
    hook = pedestal_with_box_hook(p.forward, 0.0, p.top_height, p.box_size, p.box_mass, p.friction)
    episode = wbc_bench.Episode(
        wbc_bench.Trial("carry", "course", False, 0), settings, program, hook
    )
    watch = wbc_bench.BoxWatch(episode)
    episode.run_until(program.starts[len(grasp_segments(height))])
    presses: list[float] = []
    episode.run_until(program.duration, lambda: presses.append(watch.weaker_press(episode.base)))
    assert episode.fall_time is None and watch.height() > 0.6
    # 3 kg at the box's friction 0.6 needs 24.5 N from each side (measured here: 41.5 N)
    assert min(presses) > 30.0


def test_bench_cases_select_trials_and_unknown_ones_are_refused(capsys):
    chosen = wbc_bench.make_trials(["push", "velocity"], 2, (False,), ["walk-lateral-10"])
    assert {(t.scenario, t.case) for t in chosen} == {("push", "walk-lateral-10")}
    assert len(chosen) == 2
    with pytest.raises(SystemExit):
        wbc_bench.main(["--scenarios", "push", "--cases", "all-three"])
    assert "unknown case(s) all-three" in capsys.readouterr().err
