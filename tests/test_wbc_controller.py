"""The model-based WBC on the MuJoCo G1: masking rules, the fallback path, short episodes."""

import numpy as np
import pytest

from hanoi_tamp.backends.mujoco_backend import MujocoBackend
from hanoi_tamp.world.instance import sample_instance
from wbc import tsid
from wbc.directive import Directive
from wbc.model_based import ModelBasedWBC


@pytest.fixture
def rig():
    backend = MujocoBackend(sample_instance(0))
    controller = ModelBasedWBC(backend.robot, backend.control_dt)
    proprio = backend.reset()
    controller.reset(proprio)
    return backend, controller, proprio


def run(backend, controller, proprio, directive, seconds):
    for _ in range(int(round(seconds / backend.control_dt))):
        proprio = backend.step(controller.step(proprio, directive))
        if backend.events:
            break
    return proprio


def pelvis(backend):
    return backend.data.xpos[backend.index.base_body]


def hinge_down(backend, controller, proprio):
    """Hinge at the hips to bring the hands to a floor box, ramped over 4 s like a skill
    would; the torso pitch beyond the waist's share is the pelvis's (~1.2 rad), which must
    not count as a fall.  Returns the last proprioception and the final directive."""
    hands = {"left": (0.55, 0.17, -0.36), "right": (0.55, -0.17, -0.36)}
    for i in range(200):
        a = min(1.0, i / 150)
        ramp = {
            s: (0.25 + a * (x - 0.25), y, 0.1 + a * (z - 0.1)) for s, (x, y, z) in hands.items()
        }
        d = Directive(base_height=0.757 + a * (0.53 - 0.757), base_pitch=1.6 * a, hands=ramp)
        proprio = run(backend, controller, proprio, d, 0.02)
    return proprio, d


def test_standing_holds_nominal_height_when_height_is_masked_off(rig):
    backend, controller, proprio = rig
    start = pelvis(backend).copy()
    run(backend, controller, proprio, Directive(), 3.0)
    assert backend.events == []
    assert pelvis(backend)[2] == pytest.approx(start[2], abs=0.01)
    assert np.linalg.norm(pelvis(backend)[:2] - start[:2]) < 0.03
    assert controller.diagnostics.qp_status == "solved"


def test_squat_follows_the_base_height_directive(rig):
    backend, controller, proprio = rig
    proprio = run(backend, controller, proprio, Directive(base_height=0.56, base_pitch=0.2), 3.0)
    assert pelvis(backend)[2] == pytest.approx(0.56, abs=0.02)
    run(backend, controller, proprio, Directive(), 3.0)
    assert backend.events == []
    assert pelvis(backend)[2] > 0.74


def test_hip_hinge_brings_the_hands_to_a_floor_box_and_back_up(rig):
    backend, controller, proprio = rig
    proprio, d = hinge_down(backend, controller, proprio)
    proprio = run(backend, controller, proprio, d, 2.0)
    assert backend.events == []
    low = [controller._hand_in_base(s)[2] + pelvis(backend)[2] for s in ("left", "right")]
    assert max(low) < 0.22  # a 0.26 m box on the floor has its upper faces there
    run(backend, controller, proprio, Directive(), 4.0)
    assert backend.events == []
    assert pelvis(backend)[2] > 0.74


def test_a_load_that_holds_a_joint_on_its_stop_locks_it_there_and_the_robot_rises(rig):
    # 25 N down on each hand in the hip hinge: the waist pitch cannot hold the torso and
    # rests on its stop.  Planned as a free joint the G1 fell rising (measured with
    # stop_lock off); planned as locked there, it stands up and the lock lets go.
    backend, controller, proprio = rig
    proprio, d = hinge_down(backend, controller, proprio)
    proprio = run(backend, controller, proprio, d, 1.0)
    assert controller.stop_locks == {}
    for frame in backend.robot.hands.values():
        backend.pull(frame.body, np.array([0.0, 0.0, -25.0]), 12.0)
    proprio = run(backend, controller, proprio, d, 3.0)
    assert len(controller.stop_locks) == 1
    up = {"left": (0.35, 0.17, 0.1), "right": (0.35, -0.17, 0.1)}
    run(backend, controller, proprio, Directive(hands=up), 5.0)
    assert backend.events == []
    assert pelvis(backend)[2] > 0.72
    assert controller.stop_locks == {}


def test_the_qp_keeps_each_torque_between_its_own_lower_and_upper_bound():
    # One free body (dof 0) and one joint (dof 1) that gravity loads with 10 N·m.
    M, bias = np.eye(2), np.array([0.0, 10.0])
    hold = [tsid.Task("hold", np.array([[0.0, 1.0]]), np.array([0.0]), 1.0)]
    weak = tsid.solve(M, bias, np.array([1]), hold, [], np.array([5.0]))
    assert weak.tau[0] == pytest.approx(5.0) and weak.qdd[1] == pytest.approx(-5.0)
    one_sided = tsid.solve(
        M, bias, np.array([1]), hold, [], np.array([20.0]), torque_lower=np.array([-5.0])
    )
    assert one_sided.tau[0] == pytest.approx(10.0) and one_sided.qdd[1] == pytest.approx(0.0)
    pushed = tsid.solve(
        M, -bias, np.array([1]), hold, [], np.array([20.0]), torque_lower=np.array([-5.0])
    )
    assert pushed.tau[0] == pytest.approx(-5.0) and pushed.qdd[1] == pytest.approx(5.0)


def test_hand_positions_are_obeyed_and_arms_return_when_masked(rig):
    backend, controller, proprio = rig
    target = (0.30, 0.15, 0.05)
    proprio = run(backend, controller, proprio, Directive(hands={"left": target}), 3.0)
    assert backend.events == []
    assert np.linalg.norm(controller._hand_in_base("left") - target) < 0.05
    # The right arm was left to the controller: it keeps the nominal posture.
    right = backend.robot.joint_indices("arms", "right")
    assert np.abs(proprio.q[right] - backend.robot.standing_q[right]).max() < 0.1


def test_a_held_arm_returns_its_redundant_joints_to_where_the_ik_held_them(rig):
    # A box squeezed between the palms twists the wrists; an IK step taken from wherever
    # the joints are now would leave them limp.  In the hand task's null space the step
    # must go back to the held joint targets, without moving the hand.
    backend, controller, proprio = rig
    directive = Directive(hands={"left": (0.35, 0.18, 0.15), "right": (0.35, -0.18, 0.15)})
    proprio = run(backend, controller, proprio, directive, 1.0)
    assert set(controller.arm_hold) == {"left", "right"}
    arm = np.array(controller._arm_side_indices["left"])
    J = controller._hand_jacobian("left")[:3]
    q = controller.robot.data.qpos[controller.robot.qpos_adr[arm]].copy()
    twisted = q + np.linspace(-0.1, 0.1, len(arm))  # as if the load had turned the joints
    step = controller._limb_ik(arm, J, np.zeros(3), hold=twisted) - q
    Ja = J[:, controller.actuated[arm]]
    assert np.linalg.norm(step) > 0.05  # not limp: it moves back towards the hold
    assert np.linalg.norm(Ja @ step) < 1e-3  # and the hand stays where it is
    run(backend, controller, proprio, Directive(), 0.1)
    assert controller.arm_hold == {}  # let go: nothing held any more


def test_arm_joint_targets_are_obeyed(rig):
    backend, controller, proprio = rig
    joint = "left_elbow_joint"
    index = backend.robot.joint_names.index(joint)
    proprio = run(backend, controller, proprio, Directive(arm_joints={joint: 0.6}), 2.0)
    assert proprio.q[index] == pytest.approx(0.6, abs=0.08)


def test_failed_qp_falls_back_to_the_last_targets(rig, monkeypatch):
    backend, controller, proprio = rig
    good = controller.step(proprio, Directive())
    monkeypatch.setattr(tsid, "solve", lambda *args, **kwargs: None)
    held = controller.step(backend.step(good), Directive())
    assert held is good
    assert controller.diagnostics.fallback
    assert "infeasible" in controller.diagnostics.qp_status


def test_invalid_directive_is_refused_before_anything_moves(rig):
    _, controller, proprio = rig
    from wbc.errors import DirectiveError

    with pytest.raises(DirectiveError, match="vx = 3.0 is out of range"):
        controller.step(proprio, Directive(velocity=(3.0, 0.0, 0.0), stand=False))


def test_stepping_in_place_and_walking_slowly(rig):
    backend, controller, proprio = rig
    start = pelvis(backend).copy()
    proprio = run(backend, controller, proprio, Directive(velocity=(0, 0, 0), stand=False), 4.0)
    assert backend.events == []
    assert np.linalg.norm(pelvis(backend)[:2] - start[:2]) < 0.1
    run(backend, controller, proprio, Directive(velocity=(0.2, 0, 0), stand=False), 6.0)
    assert backend.events == []
    assert pelvis(backend)[0] - start[0] > 0.6


def _hand_axes_in_base(controller, side):
    c, s = np.cos(controller.heading), np.sin(controller.heading)
    heading = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return heading.T @ controller.robot.rotation(controller.robot.hand[side])


def test_palms_turn_the_hands_to_the_asked_pitch_facing_each_other(rig):
    backend, controller, proprio = rig
    hands = {"left": (0.40, 0.10, 0.20), "right": (0.40, -0.10, 0.20)}
    run(backend, controller, proprio, Directive(hands=hands, palms=(0.6, 0.0)), 3.0)
    assert backend.events == []
    for side in hands:
        axes = _hand_axes_in_base(controller, side)
        pitch = np.arctan2(-axes[2, 0], axes[0, 0])
        assert pitch == pytest.approx(0.6, abs=0.08)  # the long axis, pointing down
        assert axes[1, 1] > 0.97  # palm normals across the base: facing each other
        assert np.linalg.norm(controller._hand_in_base(side) - hands[side]) < 0.03


def test_dropping_the_palms_returns_the_freed_arm_joints_at_the_null_rate(rig):
    # Freed at once, the wrists and the elbow's swivel jumped 0.4 rad a tick back to the
    # nominal posture, and the whipping arms kicked the G1 into a capture step.
    backend, controller, proprio = rig
    hands = {"left": (0.40, 0.10, 0.20), "right": (0.40, -0.10, 0.20)}
    proprio = run(backend, controller, proprio, Directive(hands=hands, palms=(0.6, 0.0)), 2.0)
    dt, cfg = backend.control_dt, controller.config
    last, moved = controller.arm_virtual["left"].copy(), []
    for _ in range(20):
        proprio = run(backend, controller, proprio, Directive(hands=hands), dt)
        now = controller.arm_virtual["left"].copy()
        moved.append(np.abs(now - last).max())
        last = now
    # The null-space return's share, plus what the hand task itself asks of the joints.
    assert max(moved) < 2 * cfg.arm_null_rate * dt
    assert backend.events == []


def test_arm_ik_stops_a_joint_at_its_limit_and_the_others_make_up(rig):
    backend, controller, proprio = rig
    hands = {"left": (0.35, 0.15, 0.10), "right": (0.35, -0.15, 0.10)}
    run(backend, controller, proprio, Directive(hands=hands), 1.0)
    arm = np.array(controller._arm_side_indices["left"])
    J = controller._hand_jacobian("left")[:3]
    Ja = J[:, controller.actuated[arm]]
    q = controller.robot.data.qpos[controller.robot.qpos_adr[arm]].copy()
    error = np.array([0.02, 0.0, 0.02])
    # The joint that moves most for this error starts just short of its upper limit.
    step = controller._limb_ik(arm, J, error, q=q) - q
    k = int(np.argmax(step))
    high = controller._ik_high[arm]
    q[k] = high[k] - 0.01
    limited = controller._limb_ik(arm, J, error, q=q)
    assert limited[k] <= high[k] + 1e-9  # stopped at the limit
    assert np.all(limited >= controller._ik_low[arm] - 1e-9)
    assert np.all(limited <= high + 1e-9)
    remaining = error - Ja @ (limited - q)
    assert np.linalg.norm(remaining) < 0.3 * np.linalg.norm(error)  # the others made up


def test_virtual_arm_targets_ignore_what_a_box_does_to_the_arm(rig):
    # Squeezing a box, the measured arm is wherever the box stops it; the joint targets
    # must stay those of the IK's own arm, or the squeeze walks the arm onto its stops.
    backend, controller, proprio = rig
    hands = {"left": (0.40, 0.10, 0.20), "right": (0.40, -0.10, 0.20)}
    run(backend, controller, proprio, Directive(hands=hands, palms=(0.6, 0.0)), 2.0)
    arm = np.array(controller._arm_side_indices["left"])
    adr = controller.robot.qpos_adr[arm]
    heading = controller._heading_rotation()
    goal = controller.estimator.state.pos + heading @ np.array(hands["left"])
    virtual, palm = controller.arm_virtual["left"].copy(), controller.palm_ref["left"].copy()
    as_measured = controller._virtual_arm_ik("left", arm, goal, heading, (0.6, 0.0))
    controller.arm_virtual["left"], controller.palm_ref["left"] = virtual, palm
    controller.robot.data.qpos[adr] += np.linspace(-0.2, 0.2, len(arm))  # pushed by a box
    pushed = controller._virtual_arm_ik("left", arm, goal, heading, (0.6, 0.0))
    assert np.abs(pushed - as_measured).max() < 1e-9
    assert np.abs(pushed - controller.robot.data.qpos[adr]).max() > 0.1  # not the measured


def test_the_first_step_is_with_the_foot_on_the_side_moved_to():
    from wbc.gait import FootPose, Gait

    def first_swing(velocity):
        gait = Gait()
        gait.reset(
            {
                "left": FootPose(np.array([0.0, 0.12]), 0.0),
                "right": FootPose(np.array([0.0, -0.12]), 0.0),
            }
        )
        for _ in range(200):
            state = gait.update(0.01, np.array(velocity), True, 3.9)
            if state.liftoff:
                return state.liftoff
        return None

    # Right with a slight left turn (a fine correction of GoTo): the right foot first.
    assert first_swing((0.05, -0.046, 0.04)) == "right"
    assert first_swing((0.0, 0.05, -0.04)) == "left"
    assert first_swing((0.0, 0.0, 0.5)) == "left"  # turning left: the left foot leads


def test_from_a_walk_to_a_turn_in_place_the_walk_ramps_down_before_the_turn_ramps_up(rig):
    _, controller, proprio = rig
    walk = Directive(velocity=(0.3, 0.0, 0.0), stand=False)
    turn = Directive(velocity=(0.0, 0.0, 0.5), stand=False)
    for _ in range(60):
        controller.step(proprio, walk)
    assert controller.velocity_ref[0] == pytest.approx(0.3)
    refs = []
    for _ in range(120):
        controller.step(proprio, turn)
        refs.append(controller.velocity_ref.copy())
    refs = np.array(refs)
    still = controller.config.still_speed
    assert np.all(np.abs(refs[np.hypot(refs[:, 0], refs[:, 1]) > still, 2]) < 1e-9)
    assert refs[-1] == pytest.approx([0.0, 0.0, 0.5])
    refs = []
    for _ in range(120):  # and back: the turn ramps down first
        controller.step(proprio, walk)
        refs.append(controller.velocity_ref.copy())
    refs = np.array(refs)
    turning = np.abs(refs[:, 2]) > controller.config.still_yaw_rate
    assert np.all(refs[turning, 0] == 0.0) and refs[-1] == pytest.approx([0.3, 0.0, 0.0])


def _standing_gait():
    from wbc.gait import FootPose, Gait

    gait = Gait()
    gait.reset(
        {
            "left": FootPose(np.array([0.0, 0.12]), 0.0),
            "right": FootPose(np.array([0.0, -0.12]), 0.0),
        }
    )
    return gait


def test_a_standing_gait_steps_where_the_dcm_goes_when_it_leaves_the_feet():
    omega = 3.6
    # Forwards (a little to the left: the left foot carries, the right steps); sideways.
    for dcm, swing_side in (((0.16, 0.02), "right"), ((0.0, -0.2), "right"), ((0.0, 0.2), "left")):
        gait = _standing_gait()
        dcm = np.array(dcm)
        assert gait.update(0.01, np.zeros(3), False, omega, dcm, None, None).phase == "stand"
        outside = dcm - np.clip(dcm, [-0.08, -0.15], [0.07, 0.15])
        lifted = None
        for _ in range(100):
            # The DCM stays where it is relative to the (standing) reference.
            state = gait.update(0.01, np.zeros(3), False, omega, dcm - gait._dcm_ref, None, outside)
            lifted = lifted or state.liftoff
            if state.touchdown:
                break
        assert lifted == swing_side and state.touchdown == swing_side
        landed = gait.feet[swing_side].xy
        other = gait.feet["right" if swing_side == "left" else "left"].xy
        # Beyond the DCM, never across the stance foot.
        sign = 1.0 if swing_side == "left" else -1.0
        assert sign * (landed[1] - other[1]) > 0.15
        if dcm[0] > 0.1:
            assert landed[0] > dcm[0]
        else:
            assert sign * (landed[1] - dcm[1]) > 0
        # It stands split until the DCM is back, then the other foot joins.
        for _ in range(300):
            state = gait.update(0.01, np.zeros(3), False, omega, np.zeros(2), None, np.zeros(2))
        assert state.phase == "stand" and gait._feet_together(width=True)


def test_a_capture_step_lands_where_it_was_aimed_as_it_began():
    # The measured DCM running on during the swing (as the swing leg's own momentum moves
    # it) does not drag the foot after it.
    omega = 3.6
    gait = _standing_gait()
    dcm = np.array([0.16, 0.02])
    outside = dcm - np.clip(dcm, [-0.08, -0.15], [0.07, 0.15])
    aimed = None
    for _ in range(100):
        state = gait.update(0.01, np.zeros(3), False, omega, dcm - gait._dcm_ref, None, outside)
        if gait.phase == "single":
            aimed = aimed if aimed is not None else gait.target.xy.copy()
            dcm = dcm + np.array([0.01, 0.0])  # 1 m/s forwards: far off the first aim
        if state.touchdown:
            break
    assert state.touchdown and aimed is not None
    assert np.allclose(gait.feet[state.touchdown].xy, aimed)


def test_a_stop_that_leaves_the_feet_too_wide_takes_another_step():
    omega, walk = 3.6, np.array([0.2, 0.0, 0.0])
    gait = _standing_gait()
    for _ in range(150):
        gait.update(0.01, walk, True, omega, np.zeros(2), None, np.zeros(2))
    # Told to stop while a DCM error sideways (away from the stance foot) widens the steps.
    widest, touchdowns, state = 0.0, 0, None
    for _ in range(800):
        side = 1.0 if gait.stance_side == "right" else -1.0  # towards the swing foot
        # A DCM running off sideways beyond the ZMP's reach (error and excess alike): the
        # step adjustment lands the foot 6 cm further out, short of a capture step.
        remaining = max(gait.swing_duration - gait.phase_time, 0.0)
        grown = 0.06 * np.exp(-omega * remaining)
        error = np.array([0.0, side * grown]) if touchdowns < 1 else np.zeros(2)
        state = gait.update(0.01, np.zeros(3), False, omega, error, error, np.zeros(2))
        if state.touchdown:
            touchdowns += 1
            widest = max(widest, gait.stance_width()) if touchdowns == 1 else widest
        if state.phase == "stand":
            break
    cfg = gait.config
    assert widest > cfg.step_width + cfg.stop_width_margin
    assert state.phase == "stand"
    assert cfg.min_width <= gait.stance_width() <= cfg.step_width + cfg.stop_width_margin


GAIT_OMEGA, GAIT_WALK = 3.6, np.array([0.2, 0.0, 0.0])


def _walk_to_touchdown(gait):
    """Walk on the plan until a foot lands; that tick's state."""
    for _ in range(400):
        state = gait.update(0.01, GAIT_WALK, True, GAIT_OMEGA, np.zeros(2), None, np.zeros(2))
        if state.touchdown:
            return state
    raise AssertionError("no foot landed")


def _through_double_support(gait, error):
    """The rest of the double support off the plan by ``error`` (none of it outside the
    feet); the state at its end."""
    while gait.phase == "double":
        state = gait.update(0.01, GAIT_WALK, True, GAIT_OMEGA, error, None, np.zeros(2))
    return state


def test_a_walking_gait_keeps_both_feet_down_while_its_dcm_is_off_the_plan():
    omega, walk = GAIT_OMEGA, GAIT_WALK

    def to_end_of_a_double_support(gait, error):
        _walk_to_touchdown(gait)
        return _through_double_support(gait, np.array(error))

    # 6 cm off (past hold_error, short of catch_error): the next foot stays down.
    gait = _standing_gait()
    state = to_end_of_a_double_support(gait, (0.0, -0.06))
    assert state.phase == "stand" and state.liftoff is None and gait.recovering
    # Once settled it walks on.
    for _ in range(200):
        state = gait.update(0.01, walk, True, omega, np.zeros(2), None, np.zeros(2))
    assert not gait.recovering and state.phase in ("shift", "single", "double")
    # On the plan, the next foot lifts as usual.
    gait = _standing_gait()
    state = to_end_of_a_double_support(gait, (0.0, -0.01))
    assert state.phase == "single" and state.liftoff is not None


def test_a_smaller_dcm_error_towards_the_foot_about_to_lift_keeps_it_down():
    def end_of_double_support_with(error_towards_lift):
        gait = _standing_gait()
        landed = _walk_to_touchdown(gait).touchdown
        # the foot that lifts next is the one that carried the robot through the step
        lift = "left" if landed == "right" else "right"
        towards = gait.feet[lift].xy - gait.feet[landed].xy
        error = error_towards_lift * towards / np.linalg.norm(towards)
        return gait, _through_double_support(gait, error)

    # 4 cm (short of hold_error) towards the lifting foot: it stays down
    gait, state = end_of_double_support_with(0.04)
    assert state.phase == "stand" and state.liftoff is None and gait.recovering
    # the same 4 cm towards the foot that carries next: it lifts
    gait, state = end_of_double_support_with(-0.04)
    assert state.phase == "single" and state.liftoff is not None


def test_a_standing_robot_pushed_forward_10_ns_steps_and_stays_up(rig):
    backend, controller, proprio = rig
    proprio = run(backend, controller, proprio, Directive(), 1.0)
    start = pelvis(backend).copy()
    heading = controller.heading
    assert controller.diagnostics.settled
    backend.push(10.0 * np.array([np.cos(heading), np.sin(heading), 0.0]), duration=0.1)
    settled = []
    for _ in range(500):
        proprio = backend.step(controller.step(proprio, Directive()))
        settled.append(controller.diagnostics.settled)
    assert backend.events == []
    assert np.dot(pelvis(backend)[:2] - start[:2], [np.cos(heading), np.sin(heading)]) > 0.1
    assert controller.gait.phase == "stand" and not controller.gait.recovering
    # not settled while it steps and recovers, settled again once it stands
    assert not all(settled) and settled[-1]


def test_told_to_stand_while_walking_it_steps_on_until_the_walk_has_ramped_down(rig):
    import dataclasses

    _, controller, proprio = rig
    # The body is frozen (the same proprioception every tick), so its DCM runs off the
    # plan: capture steps off, to see the stop alone.
    gait = controller.gait
    gait.config = dataclasses.replace(
        gait.config,
        catch_error=None,
        recovery_outside=None,
        hold_error=None,
        hold_toward_lift=None,
    )
    walk = Directive(velocity=(0.3, 0.0, 0.0), stand=False)
    for _ in range(80):
        controller.step(proprio, walk)
    assert controller.gait.phase != "stand"
    phases = []
    for _ in range(150):
        controller.step(proprio, Directive())
        phases.append((controller.gait.phase, controller.velocity_ref[0]))
    # No stop (stopping flag) while the reference is still moving; it ramps at max_accel.
    still = controller.config.still_speed
    assert all(phase != "stand" for phase, v in phases if v > still)
    assert phases[0][1] > 0.25 and phases[-1][1] == pytest.approx(0.0)
