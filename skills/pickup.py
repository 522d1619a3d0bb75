"""Pickup: take a perceived box with both hands and stand up holding it.

Phases: wait for a fresh detection of the box; approach (a fine GoTo) if the
box is beyond what the hands can make up; lower to the box's height with the
hands open beside it (first beside its near half, then level with its centre);
squeeze; lift by standing up and drawing the box to the chest; check the hands
still hold it.  Failures name the reason: not perceived, yaw outside the
grasp range, out of reach, hands closed on nothing, box slipped, timeout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from skills.base import Observation
from skills.body import G1_BODY, BodyGeometry
from skills.goto import APPROACH_CONFIG, GoTo, GoToConfig, GoToParams
from skills.grip import (
    GripConfig,
    LossDetector,
    carry_directive,
    hand_separation,
    hold_hands,
    open_margin,
    palms_for,
)
from skills.manipulation import ManipulationSkill
from skills.reach import (
    BoxGrasp,
    HandServo,
    ReachError,
    box_grasp,
    hand_targets,
    posture_for,
)
from skills.standoff import stack_depth, standoff_distance
from wbc.directive import Directive


def smoothstep(x: float) -> float:
    """0 to 1 with zero slope at both ends."""
    return x * x * (3.0 - 2.0 * x)


@dataclass(frozen=True)
class PickupConfig:
    """Timings (s), tolerances (m, rad) of Pickup; defaults for the G1."""

    max_yaw: float = math.radians(18.0)  # box yaw from square-on the hands accept
    # a floor box turned more than this is faced square-on first: in the hip hinge the
    # hands come down steeply and the near corner of a turned box is under one of them
    max_yaw_floor: float = math.radians(7.0)
    width_slack: float = 0.015  # m of perception noise on a box as wide as the hands take
    lateral_slack: float = 0.08  # m of sideways box offset the hands make up
    # the same for a floor box before the first approach: bent over it, the hand on the
    # far side of a box 5-9 cm off centre came down on its top (traced, Hanoi DR seeds
    # 1020 and 1028: 60-120 N on the box, the torso stopped pitching, the G1 fell over
    # backwards within 1.2 s)
    lateral_slack_floor: float = 0.04
    # m one open hand may stay above the other while they come down in the hinge: more,
    # and it rests on the box (the two go down within 2 cm of each other otherwise,
    # measured on skill bench pickup-floor seeds 0 and 1, centred and 7.5 cm off)
    blocked_hand: float = 0.05
    blocked_time: float = 0.1  # s it must stay so
    forward_slack: float = 0.06  # m closer than the standoff distance the hands make up
    # m further than the standoff distance the box may be before the robot steps in: the
    # pelvis moves back ~8 cm into the squat, and a box gripped at arm's length slips out
    # (measured after GoTo, which stops 4-8 cm short: squeezed 51-53 cm ahead, slipped 2/2;
    # 44-50 cm ahead, held 6/6)
    forward_tolerance: float = 0.02
    reach_margin: float = 0.02  # m short of the hands' reach the box must be at the start
    perception_wait: float = 4.0  # s to wait for a fresh detection of the box
    look_down_after: float = 1.0  # s without a fresh detection before looking down
    look_down_pitch: float = 0.4  # rad of torso pitch to look down
    fresh: float = 0.5  # s; a detection older than this is not fresh
    lower_time: float = 3.0  # s to lower and bring the open hands beside the box
    # s over which the pelvis goes down into a squat (the controller's own ramp takes under
    # 1 s; traced, Hanoi seed 1003: squatting that fast to 0.52 m for a stack's middle box,
    # the G1 fell over backwards before its hands reached the box)
    squat_time: float = 2.0
    # share of the hip bend after which the pelvis is down in a hinge; measured on 6 floor
    # pickups: 1.0 (in step) fell twice, 0.5 fell none (lowering it at once pushed the box away)
    bend_lead: float = 0.5
    # m, lowest pelvis height to squat to (0: the body's limit); lower, the knees come
    # forward onto the box below (skill bench carry-middle, b2 off b3: at the G1's
    # 0.515 m 3 of 6 nominal trials fell as they squatted; at 0.62 m 6 of 6 nominal and
    # 8 of 8 DR trials picked and carried; at 0.66 m, where the hands grip the box 6 cm
    # above its centre, one DR carry of 8 dropped it)
    squat_height: float = 0.62
    # rad of torso pitch with the hands as low as a squat takes them (0.14 m below the
    # pelvis; BodyGeometry.max_reach_pitch is Place's).  At 0.40 the hands got 6 cm short
    # of and 7 cm above a point 0.37 m ahead of the standing pelvis and 0.14 m below the
    # squatting one (pelvis at 0.62 m, moved back 8 cm); at 0.6, 3 cm short and 4 cm
    # above; at 0.8, on it (measured on the G1).  Short so, the hands closed on a
    # mid-stack box's near half, and it was carried tilted (up to 43 deg) or far ahead
    # (traced, Hanoi seeds 1014 and 1019: set down 11-15 cm off target, or tipped over)
    low_reach_pitch: float = 0.8
    reach_time: float = 1.5  # s to bring the open hands level with the box's centre
    squeeze_time: float = 1.5  # s to close the hands and let the grip settle
    raise_time: float = 1.5  # s to raise the squeezed box off its support
    raise_height: float = 0.12  # m the hands rise before drawing the box in (the box lags them)
    # the same for a floor box, taken in the hip hinge: there is nothing below to drag it
    # across, and raised 0.12 m its top met the bent-over shoulders and elbows (57-115 N
    # traced, skill bench pickup-floor seeds 2 and 3), which pushed it sideways out of the
    # hands (pickup-floor, 10 + 10 trials: 9 + 6 picked at 0.03 m, 7 + 4 at 0.12 m)
    raise_height_floor: float = 0.03
    lift_time: float = 5.0  # s to stand up with the box and draw it in
    # m ahead of the pelvis the hands come in to while standing up with a box taken in a
    # squat, in step with the rise: the shoulders go back as the torso straightens, and
    # hands left where they gripped (0.49 m) ended the rise at full stretch, the elbows
    # straight; the squeeze went, the forearms held the box and it turned 28-44° in the
    # grip (skill bench carry-middle, seeds 1 and 2, nominal and DR)
    squeeze_reach: float = 0.43
    lift_check: float = 0.03  # m the box must rise to count as lifted
    # A box lifted off a stack taller than three boxes ends the lift with the hands above
    # their carry height.  Brought down to it where it was lifted, it comes down onto the
    # box below: traced, 4-box Hanoi seed 0, b1 (2.5 kg, centre 1.09 m up) met b2's top
    # with 60-110 N as the hands went to the carry height, and the G1 fell backwards.  If
    # the hands would come down more than ``back_out_drop`` (m), the robot first walks
    # back ``back_out`` (m, less if a stack is behind) at ``back_out_speed`` (m/s) with the
    # box held where it was lifted, then lets it down over ``let_down_time`` (s).
    back_out_drop: float = 0.06
    back_out: float = 0.40
    back_out_speed: float = 0.10
    back_out_keep: float = 0.10  # m kept between the heels and a stack behind
    let_down_time: float = 2.0
    timeout: float = 40.0


@dataclass(frozen=True)
class PickupParams:
    box: str


class Pickup(ManipulationSkill):
    """Pick up ``params.box``; ends standing with the box held at the chest."""

    name = "pickup"
    first_phase = "perceive"
    approach_must_arrive = False

    def __init__(
        self,
        config: PickupConfig | None = None,
        grip: GripConfig | None = None,
        body: BodyGeometry = G1_BODY,
        goto: GoToConfig | None = None,
    ):
        super().__init__(config or PickupConfig(), grip, body, goto or APPROACH_CONFIG)
        self.box = ""
        self.grasp: BoxGrasp | None = None
        self.start_z = 0.0
        self.loss = LossDetector(self.grip)
        self.servo = HandServo()
        self._blocked_since: float | None = None
        self._lifted_hands: dict | None = None  # hand targets at the end of the lift

    def _start(self, obs: Observation, params: PickupParams) -> None:
        self.box = params.box
        self._enter("perceive", obs)

    def hold_directive(self, obs: Observation) -> Directive:
        if self.succeeded and self.grasp is not None:
            return carry_directive(self.grasp.width, self.grip, self.palm_pitch, stand=True)
        if self.posture is not None and self.phase in ("squeeze", "lift"):
            # Failed holding on: put the hands down gently at the current height.
            return Directive(stand=True, base_height=self.posture.base_height)
        return Directive(stand=True)

    def _step(self, obs: Observation) -> Directive:
        if self.grasp is not None and self.phase in ("lower", "reach"):
            self._track_box(obs)
            blocked = self._blocked_hand(obs)
            if blocked is not None:
                self.fail(blocked)
                return self.hold_directive(obs)
        return self._run_phase(obs)

    def _blocked_hand(self, obs: Observation) -> str | None:
        """Why the open hands must not go on down: one rests on the box (None: they may).

        In the hip hinge both hands come down together; one held up by the box's top while
        the other goes on is pressing on the box, and the height servo would press harder.
        """
        hands = obs.diagnostics.hands
        if not self.posture.hinged or set(hands) != {"left", "right"}:
            return None
        gap = float(hands["left"][2] - hands["right"][2])
        if abs(gap) <= self.config.blocked_hand:
            self._blocked_since = None
            return None
        if self._blocked_since is None:
            self._blocked_since = obs.time
        if obs.time - self._blocked_since < self.config.blocked_time:
            return None
        side = "left" if gap > 0 else "right"
        return (
            f"the {side} hand came down on box {self.box}'s top "
            f"({abs(gap) * 100:.0f} cm above the other)"
        )

    def _track_box(self, obs: Observation) -> None:
        """Re-express the box in the base frame every tick.

        The pelvis moves back over the feet as the robot squats (~9 cm on the G1); the
        box's believed world position stays put, so the hands follow the box, not a
        frozen target.
        """
        if self.box in obs.boxes:
            centre, _ = obs.box_in_base(self.box)
            self.grasp = replace(self.grasp, centre=centre)

    @property
    def _raise_height(self) -> float:
        """How far the hands raise the squeezed box off its support (m)."""
        cfg = self.config
        return cfg.raise_height_floor if self.posture.hinged else cfg.raise_height

    # --- phases ---------------------------------------------------------------
    def _phase_perceive(self, obs: Observation) -> Directive:
        cfg = self.config
        box = obs.boxes.get(self.box)
        if box is None or box.age > cfg.fresh:
            if self._in_phase(obs) > cfg.perception_wait:
                seen = "never seen" if box is None else f"last seen {box.age:.1f} s ago"
                self.fail(f"box {self.box} not perceived ({seen})")
                return Directive(stand=True)
            # Low boxes are below the head camera's view from the standoff: after a
            # moment, pitch the torso (the camera is on it) to look down.
            look_down = self._in_phase(obs) > cfg.look_down_after
            return Directive(stand=True, base_pitch=cfg.look_down_pitch if look_down else None)
        grasp = box_grasp(obs, self.box)
        if abs(grasp.yaw) > cfg.max_yaw and self.approach is None:
            # Turned (knocked, or a stack at an angle): step round to face it square-on.
            self._start_approach(obs, grasp, self._standoff(obs, grasp, floor=False))
            return Directive(stand=True)
        if abs(grasp.yaw) > cfg.max_yaw:
            self.fail(
                f"box {self.box} is turned {math.degrees(grasp.yaw):.0f}° from square-on; "
                f"the hands take up to ±{math.degrees(cfg.max_yaw):.0f}°"
            )
            return Directive(stand=True)
        low, high = self.body.min_box_width, self.body.max_box_width
        if not low - cfg.width_slack <= grasp.width <= high + cfg.width_slack:
            self.fail(
                f"box {self.box} is {grasp.width * 100:.0f} cm wide; the hands take "
                f"{self.body.min_box_width * 100:.0f}-{self.body.max_box_width * 100:.0f} cm"
            )
            return Directive(stand=True)
        try:
            self.posture = posture_for(float(grasp.centre[2]), self._squat_body, grasp.height)
        except ReachError as error:
            self.fail(f"target unreachable: {error}")
            return Directive(stand=True)
        self.grasp = grasp
        hinged = self.posture.hinged
        self.palm_pitch = self.grip.palm_pitch if hinged else self.grip.palm_pitch_squat
        distance = self._standoff(obs, grasp, floor=self.posture.hinged)
        if self.posture.hinged and abs(grasp.yaw) > cfg.max_yaw_floor and self.approach is None:
            self._start_approach(obs, grasp, distance)
            return Directive(stand=True)
        # First step in to the standoff distance; after that approach (or a stack below
        # that holds the robot back), anything the hands reach will do.
        too_close = grasp.centre[0] < distance - cfg.forward_slack
        reach = self.posture.reach_from_standing() - cfg.reach_margin
        too_far = grasp.centre[0] > reach or (
            self.approach is None and grasp.centre[0] > distance + cfg.forward_tolerance
        )
        # Before a floor box is gripped in the hinge, it is first stepped square in front of.
        first_floor = self.posture.hinged and self.approach is None
        slack = cfg.lateral_slack_floor if first_floor else cfg.lateral_slack
        if abs(grasp.centre[1]) > slack or too_close or too_far:
            self._start_approach(obs, grasp, distance)
            return Directive(stand=True)
        self.start_z = float(grasp.centre[2])
        self._enter("lower", obs)
        return self._phase_lower(obs)

    @property
    def _squat_body(self) -> BodyGeometry:
        return replace(super()._squat_body, max_reach_pitch=self.config.low_reach_pitch)

    def _standoff(self, obs: Observation, grasp: BoxGrasp, floor: bool) -> float:
        """Pelvis-to-box distance to stand at: the stack's widest box keeps the knees off."""
        below = stack_depth(obs, tuple(obs.boxes[self.box].pos[:2]), exclude=self.box)
        return standoff_distance(max(grasp.depth, below), self.body, floor=floor)

    def _start_approach(self, obs: Observation, grasp: BoxGrasp, distance: float) -> None:
        if self.approach is not None:
            self.fail(f"box {self.box} still out of the hands' range after an approach")
            return
        box = obs.boxes[self.box]
        heading = obs.base_pose[2] + grasp.yaw
        target = (
            float(box.pos[0] - distance * math.cos(heading)),
            float(box.pos[1] - distance * math.sin(heading)),
            heading,
        )
        self.approach = GoTo(self.goto_config, self.body)
        self.approach.start(obs, GoToParams(target))
        self._enter("approach", obs)

    def _phase_lower(self, obs: Observation) -> Directive:
        cfg, posture, grasp = self.config, self.posture, self.grasp
        # Hands open beside the near half of the box first, so they never come down on it.
        near = grasp.centre[0] - grasp.depth / 4
        hands = hand_targets(grasp, posture, self.grip, -self.grip.hinge_open_margin, forward=near)
        if self._in_phase(obs) > cfg.lower_time:
            self._enter("reach", obs)
        return self._posture(obs, posture, hands)

    def _phase_reach(self, obs: Observation) -> Directive:
        cfg, posture, grasp = self.config, self.posture, self.grasp
        hands = hand_targets(grasp, posture, self.grip, -open_margin(self.grip, posture.hinged))
        if self._in_phase(obs) > cfg.reach_time:
            self._enter("squeeze", obs)
        return self._posture(obs, posture, hands)

    def _phase_squeeze(self, obs: Observation) -> Directive:
        cfg, posture, grasp = self.config, self.posture, self.grasp
        hands = hand_targets(grasp, posture, self.grip, self.grip.squeeze)
        if self._in_phase(obs) > cfg.squeeze_time:
            if self.loss.lost(obs, grasp.width) or hand_separation(obs) < grasp.width:
                self.fail(
                    f"hands closed on nothing: {hand_separation(obs) * 100:.0f} cm apart "
                    f"for a {grasp.width * 100:.0f} cm box"
                )
                return self.hold_directive(obs)
            self._enter("raise", obs)
        return self._posture(obs, posture, hands)

    def _phase_raise(self, obs: Observation) -> Directive:
        # Lift the box clear of its support before drawing it in: dragged across the box
        # below, it slips out of the squeeze.
        cfg, posture, grasp = self.config, self.posture, self.grasp
        if self.loss.lost(obs, grasp.width):
            self.fail("box slipped out of the hands while raising it")
            return self.hold_directive(obs)
        if self._in_phase(obs) > cfg.raise_time:
            self._enter("lift", obs)
        raised = replace(posture, hand_z=posture.hand_z + self._raise_height)
        return self._posture(
            obs, posture, hand_targets(grasp, raised, self.grip, self.grip.squeeze)
        )

    def _phase_lift(self, obs: Observation) -> Directive:
        cfg, grasp = self.config, self.grasp
        if self.loss.lost(obs, grasp.width):
            self.fail("box slipped out of the hands while lifting")
            return self.hold_directive(obs)
        if self._in_phase(obs) > cfg.lift_time:
            box = obs.boxes.get(self.box)
            risen = None if box is None else float(box.pos[2]) - self.start_z
            if risen is not None and box.age < 1.0 and risen < cfg.lift_check:
                self.fail(f"box did not come up with the hands (rose {risen * 100:.1f} cm)")
                return self.hold_directive(obs)
            if self._above_carry():
                self._start_walk_back(obs, cfg.back_out, cfg.back_out_keep)
                self._enter("back out", obs)
                return self._phase_back_out(obs)
            self.succeed(obs)
            return self.hold_directive(obs)
        # Stand up with the box where it is (first half), then draw it in (second half):
        # drawn in while still low, it swings out of the palms.
        t = self._in_phase(obs) / cfg.lift_time
        rise = smoothstep(min(1.0, t / 0.45))
        draw = min(1.0, max(0.0, (t - 0.5) / 0.4))
        start = self.posture
        carry = hold_hands(grasp.width, self.grip, self.palm_pitch)
        raised = replace(start, hand_z=start.hand_z + self._raise_height)
        grip_now = hand_targets(grasp, raised, self.grip, self.grip.squeeze)
        hands = {}
        for side in carry:
            (x0, y0, z0), (x1, y1, z1) = grip_now[side], carry[side]
            if z0 > z1:
                # Above the carry height: the hands keep their height in the world while
                # the pelvis rises under them.
                z = max(z0 - rise * (self.body.nominal_height - start.base_height), z1)
            else:
                # Below it (a floor box): the box comes up with the body, not ahead of it.
                z = z0 + rise * (z1 - z0)
            x = x0 + draw * (x1 - x0)
            inner = max(cfg.squeeze_reach, x1)
            if not start.hinged and x0 > inner:
                x = min(x, x0 + rise * (inner - x0))  # in with the rise, not after it
            hands[side] = (x, y0 + draw * (y1 - y0), z)
        self._lifted_hands = hands
        height = start.base_height + rise * (self.body.nominal_height - start.base_height)
        return Directive(
            stand=True,
            base_height=height,
            base_pitch=start.base_pitch * (1 - rise),
            hands=self.servo.command(obs, hands),
            palms=palms_for(hands, self.grip, self.palm_pitch),
        )

    def _above_carry(self) -> bool:
        """The lift left the hands so far above their carry height that letting the box
        down there would put it on the box it was lifted from."""
        if self._lifted_hands is None:
            return False
        carry = hold_hands(self.grasp.width, self.grip, self.palm_pitch)
        drop = min(self._lifted_hands[s][2] - carry[s][2] for s in carry)
        return drop > self.config.back_out_drop

    def _lifted(self, obs: Observation, hands: dict, **components) -> Directive:
        """The held box at ``hands`` (height-servoed), the palms as in the lift."""
        hands = self.servo.command(obs, hands)
        return Directive(
            hands=hands, palms=palms_for(hands, self.grip, self.palm_pitch), **components
        )

    def _phase_back_out(self, obs: Observation) -> Directive:
        cfg = self.config
        if self.loss.lost(obs, self.grasp.width):
            self.fail("box slipped out of the hands while backing away from the stack")
            return self.hold_directive(obs)
        if self._walked_back(obs, cfg.back_out, cfg.back_out_speed):
            self._enter("let down", obs)
            return self._lifted(obs, self._lifted_hands, stand=True)
        return self._lifted(
            obs, self._lifted_hands, velocity=(-cfg.back_out_speed, 0.0, 0.0), stand=False
        )

    def _phase_let_down(self, obs: Observation) -> Directive:
        cfg = self.config
        if self.loss.lost(obs, self.grasp.width):
            self.fail("box slipped out of the hands while letting it down")
            return self.hold_directive(obs)
        if self._in_phase(obs) > cfg.let_down_time:
            self.succeed(obs)
            return self.hold_directive(obs)
        share = smoothstep(self._in_phase(obs) / cfg.let_down_time)
        carry = hold_hands(self.grasp.width, self.grip, self.palm_pitch)
        hands = {
            side: tuple(a + share * (b - a) for a, b in zip(self._lifted_hands[side], carry[side]))
            for side in carry
        }
        return self._lifted(obs, hands, stand=True)
