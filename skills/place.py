"""Place: set the held box down upright at a location, on the floor or on a perceived box.

Phases: approach (a fine GoTo-with-box) if the target is beyond what the hands
can make up; lower the body and bring the box over the target with its bottom
clear of the support; descend until it rests; open the hands; draw them back
and up; stand; step straight back from the stack; then check with perception
that the box is where it was meant to go.  The box's yaw is turned to the
target's (mod 90°) by rotating the hands about the box's centre.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from skills.base import FINISH_SETTLED, SKILL_DT, Observation, wrap_quarter
from skills.body import G1_BODY, BodyGeometry
from skills.goto import CARRY_APPROACH_CONFIG, GoToConfig, GoToWithBox, GoToWithBoxParams
from skills.grip import (
    GripConfig,
    carry_directive,
    held_lift,
    held_palm_pitch,
    measured_hand_z,
    open_margin,
    squeeze_hands,
)
from skills.manipulation import ManipulationSkill
from skills.reach import Posture, ReachError, posture_for
from skills.stance import StancePoint
from skills.standoff import stack_depth, standoff_distance
from wbc.directive import Directive, DirectiveLimits

Pose = tuple[float, float, float]


PALM_PITCH_RANGE = DirectiveLimits().palm_pitch  # rad; what a directive's palms may ask


@dataclass(frozen=True)
class PlaceConfig:
    """Timings (s), clearances and tolerances (m, rad) of Place; defaults for the G1."""

    lateral_slack: float = 0.08  # m of sideways target offset the hands make up
    forward_slack: float = 0.06  # m closer than the standoff the hands make up
    floor_toe_clearance: float = 0.08  # m at least from the toes to a floor target's near face
    reach_margin: float = 0.02  # m short of the hands' reach the target must be
    clearance: float = 0.08  # m between the box's bottom and the support while moving over
    release_gap: float = 0.005  # m above the support at release
    contact_lag: float = 0.01  # m the hands lag their height target once the box rests
    # m the box may fall when the hands cannot go low enough (at 0.04, a box gripped 1 cm
    # below its centre needed 5 cm: Place gave up "below the hands' reach" eight replans
    # in a row, Hanoi DR seed 1019 at 057c112)
    max_drop: float = 0.08
    max_hands_ahead: float = 0.06  # m of the hands' lead on the held box's centre heeded
    # While the box comes down, the hands follow where it hangs in them, from fresh
    # detections (traced, skill bench floor-move and first-move: set down from where it
    # hung when lowering began, the box slid 1-2 cm forwards in the palms on the way
    # down and came to rest 1-5 cm beyond its target, never short of it).  The hands'
    # offset from the box's centre is low-passed over this many s ...
    track_time: float = 0.3
    track_range: float = 0.03  # ... and is drawn in at most this far from where it was planned
    withdraw: float = 0.20  # m the open hands draw back, straight and level
    # The held pair drifts sideways while the body comes down: both hands press at the
    # controller's force cap whatever the pair's position, so nothing holds it (traced,
    # Hanoi DR seeds 1045 and 1046 at 4d15f3f: onto a two-box stack, the hands' midpoint
    # went 10 cm past its target 8 cm to the side; the box came to rest 6-9 cm off b2's
    # centre and the G1 fell rising).  Onto a raised support, while the box comes down,
    # both targets move sideways together (the squeeze is unchanged) by a PI servo on the
    # pair's midpoint: m of offset per m of error, and per m·s ...
    centre_kp: float = 0.5
    centre_ki: float = 1.0
    centre_limit: float = 0.06  # m of offset at most (the squeeze is 7 cm deep)
    centre_band: float = 0.01  # m of error left alone
    # m a held box may hang ahead of the hand points in a Place onto a stack and still be
    # set down from where the hands are; the robot stands back by the rest
    max_box_ahead: float = 0.06
    # N the feet's total load may fall below its level at the start of lowering before the
    # box counts as resting: the support takes the box's weight (~20-30 N) and any push
    # (traced: a box that hung lower than seen met the floor while the body came down, the
    # hands pressed on, the feet lost 140 N and the G1 tipped over backwards)
    unload: float = 20.0
    # s the feet must stay unloaded so: a one-tick dip is no sign of a support (Hanoi
    # nominal seed 1022 at 60ebd19: a 60 N dip let go of b2 40 cm up; it came as the G1
    # began to fall, and holding on, at 1e536b6, did not keep it up)
    unload_time: float = 0.1
    load_window: float = 0.5  # s at the start of lowering over which the feet's load is taken
    # Onto a box, the cues of resting (the hands' lag, an unload under firm_unload) count
    # only once fresh detections have the held box's lowest corner this close (m) to the
    # support, on average over the last stack_rest_window of them.  Stacked boxes were let
    # go too high: the feet 23-25 N light with b1 (13 N) still 10 cm up as the body came
    # down (Hanoi nominal seed 1050 at e47153e); the hands lagging, or the descent's time
    # up, with the box 2.5-3.2 cm up (DR seed 1050).  Dropped, they landed 4-5 cm off.  The
    # corner as seen sits 0.7-0.9 cm below the true one (lowest_corner errs low): at 2 cm
    # the boxes were still let go 2.7-2.9 cm up (the same two episodes).
    stack_rest_gap: float = 0.01
    stack_rest_window: int = 5
    firm_unload: float = 100.0  # N; an unload this large is the box resting at any height
    # m the hands go on down past their plan, onto a box still seen above its support when
    # the descent's time is up, over at most extra_descent_time s
    extra_descent: float = 0.04
    extra_descent_time: float = 2.0
    # Onto a box, the hands' lag counts while the box is seen high once the hands have
    # stopped coming down: less than stall_drop (m) over the last stall_time (s).  The box
    # had met the hips (traced, Hanoi DR seed 1050 at aafdddc: the hip yaw links took 4-13 N
    # from 2.8 s into the descent; the hands went no lower and, pressed on for 3 s more,
    # the torso unbent from 0.50 to 0.12 rad and lifted the box 1 cm).
    # Only once they have come down stall_start (m) in the descent: at its start they have
    # not begun to (Hanoi nominal seed 1050 at 3dd996d: let go 0.32 s in, 8.6 cm up).
    stall_drop: float = 0.003
    stall_time: float = 0.3
    stall_start: float = 0.01
    resting_height: float = 0.01  # m; a box seen with its bottom this close is down
    lower_time: float = 3.5  # s to lower the body and bring the box over the target
    # A held box turns with the palms (traced, skill bench floor-move nominal seed 7: as
    # the palms' pitch rose 0.11 rad in the first 0.6 s of lowering, a large box gripped
    # near its top edge went from leaning 15° forwards to 22°, its bottom swung back into
    # the hips, the torso could pitch no further and the G1 fell).  From the lean seen,
    # the palms turn the box level: this much palm pitch per second per rad of lean ...
    level_gain: float = 1.5
    level_range: float = 0.5  # rad at most from the palm pitch the box was held at
    level_lean: float = math.radians(6.0)  # a box leaning more is levelled before lowering
    level_done: float = math.radians(3.0)  # ... until it leans less than this
    level_time: float = 2.0  # s at most spent levelling before lowering
    # m; Place squats no lower than this (the hands reach lower, pitched): squatting to
    # 0.52 m to set a box on a low stack, the rising knees hit the held box's bottom
    # (traced: 69 N on a knee link, Hanoi seed 1003) and the G1 fell over backwards;
    # at 0.60 and 0.63 the knees still pressed on the box and it fell rising, at 0.66 it
    # set the box down, stood up and stepped back
    squat_height: float = 0.66
    # m; the pelvis no higher than this in a floor hinge; the hands rise from the deep
    # hinge's instead.  A box that slid down in the hands on the way up from the floor
    # (26 cm below them) had the straight-legged G1 at 0.74 m, bent 88° over it; it
    # drifted forwards and fell stepping as the hands let go (Hanoi seed 1015, move 4).
    # At 0.70 m it set the box down and went on; squatting lower with less pitch (0.66 m,
    # 0.9 rad) brought the knees into the box (skill bench floor-move, DR seed 0).
    hinge_height_max: float = 0.70
    # rad; the floor hinge's torso pitch no more than this (the body's deepest is 1.6).  The
    # torso pitch the waist does not take, the pelvis does: with the box coming down, the
    # waist unbent to 0 and the pelvis went on to the fall monitor's 1.45 rad, the G1
    # standing balanced (traced, Hanoi seed 1015: torso 88 deg, pelvis 83 deg; at 51d8640
    # seeds 1013 and 1015 ended so).  At 1.40 the pelvis stays below 1.45 with the waist
    # straight.
    hinge_pitch_max: float = 1.40
    squat_time: float = 0.0  # s over which the pelvis goes down into a squat (0: the
    # controller's own ramp; a slower one is measured for Pickup only)
    # Share of the hip bend after which the pelvis is down in the floor hinge.  At Pickup's
    # 0.5, the legs bent while the torso still pitched, and a knee came up under a held box
    # hanging low (144 N, then the DCM ran forwards and the G1 fell: Hanoi DR seed 1054 at
    # e47153e); in step with the bend (1.0) it set the box down and went on.
    bend_lead: float = 1.0
    descend_time: float = 4.0  # s to set the box down
    release_time: float = 1.0  # s to open the hands
    withdraw_time: float = 2.0  # s to draw the open hands back
    rise_time: float = 2.5  # s to stand up
    # s at most waited after rise_time for the controller to say the robot has settled
    # before stepping back (traced, Hanoi DR seed 1017: rising from the floor hinge ended
    # in a capture step, the step back began in its swing and the G1 fell sideways)
    rise_settle_max: float = 5.0
    # m outside the box's faces the empty hands are held, forwards at chest height, while
    # standing up (traced: rising from the floor hinge with the arms let go, they swung
    # back and the G1 tipped over backwards; held forwards, it stood)
    rise_hands_open: float = 0.10
    step_back: float = 0.30  # m to step back from the stack
    step_back_speed: float = 0.10  # m/s
    step_back_keep: float = 0.10  # m kept between the heels and a stack behind
    verify_wait: float = 3.0  # s to wait for a fresh detection of the placed box
    fresh: float = 0.5  # s; older detections are not fresh
    # m; a placed box perceived further off than this failed.  The perceived error carries
    # the pose estimate's: over 20 + 20 Hanoi episodes (0523257, 70 Places) the placed
    # box was perceived 2.6 cm off its true position (median; 90th percentile 6 cm, most
    # 8.4 cm), and at 6 cm 9 of the 25 failed checks were of boxes truly within 6 cm, 20
    # within 10 cm (each failure a pickup again, which often fell).
    # Still inside the tower's footprint, the next box is set on it where it is seen.
    position_tolerance: float = 0.10
    height_tolerance: float = 0.05  # m
    timeout: float = 60.0


@dataclass(frozen=True)
class PlaceParams:
    box: str  # the held box
    location: Pose  # (x, y, yaw): the tower location, or the perceived pose of the box below
    onto: str | None = None  # the box to stack onto; None: on the floor
    support_height: float | None = None  # m; a known surface (a table) instead of the floor


class Place(ManipulationSkill):
    """Set ``params.box`` down at ``params.location``; ends standing clear of the stack."""

    name = "place"
    first_phase = "plan"
    # Its approaches walk to 3 cm with carry steps, which do not always get there (Hanoi
    # DR seeds 1020 and 1021: "stopped 5.5 cm from the target", a timeout 33 cm off);
    # the plan then measures again whether the hands reach.
    approach_must_arrive = False

    def __init__(
        self,
        config: PlaceConfig | None = None,
        grip: GripConfig | None = None,
        body: BodyGeometry = G1_BODY,
        goto: GoToConfig | None = None,
    ):
        super().__init__(config or PlaceConfig(), grip, body, goto or CARRY_APPROACH_CONFIG)
        self.params: PlaceParams | None = None
        self.size = np.full(3, 0.3)
        self.support = 0.0
        self.placed_error: tuple[float, float] | None = None  # (position m, yaw rad)
        self._sent: dict | None = None  # the hand targets sent on the last descend tick
        self.hands_ahead = 0.0  # m the hand points are ahead of the held box's centre
        self.planned_ahead = 0.0  # hands_ahead as planned, before tracking the box
        self.hands_distance = 0.0  # m ahead of the robot the hands are at the standoff
        self._load: list[float] = []  # the feet's total load early in the lowering (N)
        self._unloaded_since: float | None = None  # s; when the feet's load last fell low
        self._unload = 0.0  # N the feet's load is below its level early in the lowering
        self._gaps: list[tuple[float, float]] = []  # (detection time, seen gap m) onto a box
        self._extra = 0.0  # m the hands have gone on down past their plan (extra_descent)
        self._hand_heights: list[tuple[float, float]] = []  # (s, m) measured in the descent
        self._descent_top: float | None = None  # m; the measured hands as the descent began
        self.released = False  # the hands have let go of the box (read by the executor)
        self.held_pitch: float | None = None  # palm pitch the box was held at when Place began
        self.levelled = False  # the box has been levelled (once per Place)
        self.lift = 0.0  # m above the carry height the box was held when Place began
        self._centre_integral = 0.0  # m; the pair servo's integral (see centre_ki)
        self.release_at: tuple | None = None  # (hands' centre, yaw, hand height) at release
        # The target as lowering began, and the hands' centre at release, held to the feet
        # (see skills.stance); None: read through the believed base pose instead
        self._held_target: StancePoint | None = None
        self._held_release: StancePoint | None = None

    # --- bookkeeping ----------------------------------------------------------------
    def _start(self, obs: Observation, params: PlaceParams) -> None:
        self.params = params
        self._reset_load()
        self.released = False
        self.palm_pitch = held_palm_pitch(obs, self.grip)
        self.held_pitch = self.palm_pitch
        self.lift = held_lift(obs, self.grip, self.palm_pitch)
        self.levelled = False
        self._centre_integral = 0.0
        self.release_at = None
        self._held_target = self._held_release = None
        self._enter("plan", obs)

    @property
    def width(self) -> float:
        return float(self.size[1])

    def hold_directive(self, obs: Observation) -> Directive:
        if self.phase in ("plan", "approach", "level", "lower", "descend"):
            return carry_directive(self.width, self.grip, self.palm_pitch, self.lift, stand=True)
        return Directive(stand=True)

    def _step(self, obs: Observation) -> Directive:
        holding = self.phase in ("approach", "level", "lower", "descend")
        if holding and self.loss.lost(obs, self.width):
            self.fail(f"lost the box before setting it down (phase {self.phase})")
            return Directive(stand=True)
        if self.phase in ("level", "lower", "descend"):
            self._level_palms(obs)
        return self._run_phase(obs)

    # --- geometry -------------------------------------------------------------------
    def _target_now(self, obs: Observation) -> tuple[np.ndarray, float]:
        """The target in this tick's base frame: held to the feet once lowering began."""
        held = None if self._held_target is None else self._held_target.in_base(obs)
        return held if held is not None else self._target_in_base(obs)

    def _release_now(self, obs: Observation) -> tuple[np.ndarray, float, float]:
        """Where the hands let go (centre, yaw, hand height) in this tick's base frame."""
        centre, yaw, hand_z = self.release_at
        held = None if self._held_release is None else self._held_release.in_base(obs)
        return (centre, yaw, hand_z) if held is None else (*held, hand_z)

    def _target_in_base(self, obs: Observation) -> tuple[np.ndarray, float]:
        """The box's target centre (base frame, z above the floor) and yaw offset."""
        x, y, yaw = self.params.location
        centre = obs.to_base((x, y, self.support + self.size[2] / 2))
        # Square the box to the target: the nearest multiple of 90° to the yaw difference.
        return centre, wrap_quarter(yaw - obs.base_pose[2])

    def _hands(self, centre: np.ndarray, yaw: float, hand_z: float, inset: float) -> dict:
        """Hands on the box's side faces around ``centre`` (base frame), turned by ``yaw``."""
        reach = self.body.hand_reach if self.posture is None else self.posture.reach
        x = min(float(centre[0]), reach)
        base = squeeze_hands(self.width, 0.0, hand_z, inset)
        c, s = math.cos(yaw), math.sin(yaw)
        return {
            side: (x - s * hy, float(centre[1]) + c * hy, z) for side, (_, hy, z) in base.items()
        }

    # --- phases ---------------------------------------------------------------------
    def _phase_plan(self, obs: Observation) -> Directive:
        cfg, params = self.config, self.params
        held = obs.boxes.get(params.box)
        if held is not None:
            self.size = np.asarray(held.size, float)
        if params.onto is not None:
            under = obs.boxes.get(params.onto)
            if under is None:
                self.fail(f"box {params.onto} (to place onto) is not perceived")
                return self.hold_directive(obs)
            self.support = float(under.pos[2] + under.size[2] / 2)
        else:
            self.support = params.support_height or 0.0
        centre_height = self.support + self.size[2] / 2 + cfg.release_gap
        ahead, offset = self._grip_offsets(obs) or (0.0, None)
        try:
            if offset is None:
                self.posture = posture_for(centre_height, self._squat_body, float(self.size[2]))
            else:
                # The hands go where the box, as it hangs in them, rests on the support;
                # no lower than they reach (the box then drops the rest of the way).
                hands = centre_height + offset
                lowest = self.body.hinge_height + self.body.hinge_hand_low
                if hands < lowest and hands > lowest - cfg.max_drop:
                    hands = lowest
                self.posture = posture_for(hands, self._squat_body)
        except ReachError as error:
            self.fail(f"target unreachable: {error}")
            return self.hold_directive(obs)
        if self.posture.hinged:
            self.posture = full_hinge(
                self.posture, self.body, cfg.hinge_height_max, cfg.hinge_pitch_max
            )
        lean = self._held_lean(obs) or 0.0
        if offset is not None and self._levels():
            # The palms turn the box level about the hands, and its centre, ``offset``
            # below them, comes forwards by offset * sin(lean)
            turn = float(np.clip(lean, -cfg.level_range, cfg.level_range))
            ahead -= offset * math.sin(turn)
        if self._follows_box():
            # The hands go where the box, as it hangs in them, lands on the target: beyond
            # it by the box's lag (at most max_hands_ahead), short of it by the box's lead.
            # A box leading by more than forward_slack (gripped near its back face, as
            # mid-stack pickups leave it) has the robot stand back, hands at the standoff.
            self.hands_ahead = min(ahead, cfg.max_hands_ahead)
        else:
            # Onto a stack, as before: a lead of up to max_box_ahead is set down from where
            # the hands are, and the robot stands back by the rest (with the floor's rule
            # here, b2 came down 16 cm short of b3's centre, on its near edge, and tipped
            # over: Hanoi nominal seed 1020 at 60ebd19 and 1e536b6; it completed before)
            stand_back = max(0.0, -ahead - cfg.max_box_ahead)
            self.hands_ahead = float(np.clip(ahead, 0.0, cfg.max_hands_ahead)) - stand_back
        self.planned_ahead = self.hands_ahead
        centre, _ = self._target_in_base(obs)
        floor = self.posture.hinged
        depth = max(float(self.size[0]), stack_depth(obs, self.params.location[:2], params.box))
        distance = standoff_distance(depth, self.body, floor=floor, placing=True)
        self.hands_distance = distance
        # Where the hands go, not the box, must be in their range; the robot stands so
        # that they are at the standoff distance (traced, Hanoi seed 1011: a box 7 cm
        # behind the hands had them 6 cm beyond a target already at the hinge's reach, and
        # an approach to the box's standoff left it there, eight replans in a row).
        hands_x = centre[0] + self.hands_ahead
        too_close = hands_x < distance - cfg.forward_slack
        if floor and self.approach is None:
            # The knees come forwards as the hips bend: a box set down near the toes meets
            # them, however near the hands may work (traced, Hanoi DR seed 2057 at 15339b1:
            # the large box's target 0.36 m ahead, 5.5 cm beyond the toes, within the
            # slack; it came down on both knees and the G1 fell forwards).  The approach
            # aims at the standoff's full clearance.
            near_face = float(centre[0]) - depth / 2
            too_close |= near_face < self.body.toe_reach + cfg.floor_toe_clearance
        # After an approach, whatever the hands reach will do: it stops within its tolerance
        # of the standoff, which on the floor is that margin short of the reach (measured,
        # pickup-floor bench: 3 of 20 places gave up 0.5-1.8 cm beyond the margin).
        margin = 0.0 if self.approach is not None else cfg.reach_margin
        reach = self.posture.reach_from_standing() - margin
        too_far = hands_x > reach
        if abs(centre[1]) > cfg.lateral_slack or too_close or too_far:
            if self.approach is not None:
                self.fail(
                    "target still out of the hands' range after an approach (hands "
                    f"{hands_x:.2f} m ahead, range {distance - cfg.forward_slack:.2f}-"
                    f"{reach:.2f} m; {centre[1]:+.2f} m sideways, at most "
                    f"{cfg.lateral_slack:.2f})"
                )
                return self.hold_directive(obs)
            self._start_approach(obs, distance - self.hands_ahead)
            return self.hold_directive(obs)
        self._reset_load()
        if self._levels() and abs(lean) > cfg.level_lean and not self.levelled:
            self.levelled = True
            self._enter("level", obs)
            return self.hold_directive(obs)
        # From here the feet stay put: the target is held to them, not to the pelvis
        self._held_target = StancePoint.capture(obs, *self._target_in_base(obs))
        self._enter("lower", obs)
        return self._phase_lower(obs)

    def _levels(self) -> bool:
        """This Place levels the box: set down from a hip hinge, with the palms' pitch held.

        Only there does a leaning box swing into the body; levelling boxes set on a stack
        lost one of them in the palms (Hanoi nominal seed 1021, b2 onto b3)."""
        return self.posture is not None and self.posture.hinged and self.palm_pitch is not None

    def _level_palms(self, obs: Observation) -> None:
        """Turn the palms against the held box's lean, as far as ``level_range``."""
        lean = self._held_lean(obs)
        if lean is None or not self._levels():
            return
        cfg = self.config
        pitch = self.palm_pitch - cfg.level_gain * lean * SKILL_DT
        low, high = self.held_pitch - cfg.level_range, self.held_pitch + cfg.level_range
        # Never past the directive's range: a box held at 1.2 rad and leaning back asked
        # for 1.6035, and the invalid directive ended the episode (Hanoi DR seed 1022 at
        # 643c09b)
        valid_low, valid_high = PALM_PITCH_RANGE
        self.palm_pitch = float(np.clip(pitch, max(low, valid_low), min(high, valid_high)))

    def _phase_level(self, obs: Observation) -> Directive:
        lean = self._held_lean(obs)
        level = lean is not None and abs(lean) < self.config.level_done
        if level or self._in_phase(obs) > self.config.level_time:
            # Planned again: turned about the hands, the box's centre has moved under them
            # (a box hung 17 cm below the hands, levelled from 15° and set down as planned
            # before, came to rest 5.9 cm beyond its target)
            self._enter("plan", obs)
            return self._phase_plan(obs)
        return self.hold_directive(obs)

    def _grip_offsets(self, obs: Observation) -> tuple[float, float] | None:
        """How far ahead of and above the held box's centre the hands are (m), from a
        fresh detection (ahead < 0: the box is ahead of the hands).

        The box slides in the hands on the way up from a pickup (traced: up to 10 cm down,
        4 cm back); placing by where it was gripped would drive it into the support, and
        set it down short of the target, nearer the knees."""
        box = self._fresh_held(obs)
        hands = obs.diagnostics.hands
        if box is None or set(hands) != {"left", "right"}:
            return None
        centre, _ = obs.box_in_base(self.params.box)
        ahead = float(np.mean([hand[0] for hand in hands.values()]) - centre[0])
        above = obs.base_height + measured_hand_z(obs) - float(box.pos[2])
        return ahead, above

    def _for_hands(self, centre: np.ndarray) -> np.ndarray:
        """Where the hands' centre goes for the box's centre to be at ``centre``."""
        return replace_x(centre, float(centre[0]) + self.hands_ahead)

    def _centre_pair(self, obs: Observation, hands: dict) -> dict:
        """``hands`` moved sideways together so that the measured pair's midpoint comes to
        theirs (PI on the error beyond ``centre_band``; the gap between them is kept).

        Onto a raised support only.  In the floor hinge the pair did not move sideways:
        the offset grew to its limit, one hand pushed the box along the floor once it was
        down, and the G1 tipped over sideways (Hanoi nominal seed 1046 at 68fff72)."""
        cfg = self.config
        measured = obs.diagnostics.hands
        pair = set(measured) == {"left", "right"} and set(hands) == {"left", "right"}
        if not pair or self.posture is None or self.posture.hinged:
            return hands
        error = sideways_midpoint(hands) - sideways_midpoint(measured)
        error -= float(np.clip(error, -cfg.centre_band, cfg.centre_band))
        limit = cfg.centre_limit
        self._centre_integral = float(
            np.clip(self._centre_integral + cfg.centre_ki * error * SKILL_DT, -limit, limit)
        )
        offset = float(np.clip(cfg.centre_kp * error + self._centre_integral, -limit, limit))
        return shifted_sideways(hands, offset)

    def _seen_resting(self, obs: Observation) -> bool:
        """A fresh detection has the held box's bottom down on the support."""
        box = self._fresh_held(obs)
        if box is None:
            return False
        return float(box.pos[2] - box.size[2] / 2) < self.support + self.config.resting_height

    def _high_above_stack(self, obs: Observation) -> bool:
        """Onto a box: fresh detections have the held box's lowest corner more than
        ``stack_rest_gap`` above the support (mean of the last ``stack_rest_window``).

        False on the floor, and onto a box not seen lately: the other cues decide alone."""
        cfg = self.config
        if self.params.onto is None:
            return False
        box = self._fresh_held(obs)
        if box is not None:
            seen_at = obs.time - box.age
            if not self._gaps or seen_at > self._gaps[-1][0] + 1e-9:
                self._gaps.append((seen_at, lowest_corner(box) - self.support))
        self._gaps = [g for g in self._gaps if obs.time - g[0] <= cfg.fresh]
        self._gaps = self._gaps[-cfg.stack_rest_window :]
        if not self._gaps:
            return False
        return float(np.mean([gap for _, gap in self._gaps])) > cfg.stack_rest_gap

    def _rests(self, obs: Observation, lagging: bool) -> bool:
        """The box rests on its support: the hands lag (``lagging``) or the feet are
        unloaded, and onto a box, it is seen down on it or the unload is firm."""
        unloaded = self._support_took_load(obs)
        stalled = self._hands_stalled(obs)
        if not self._high_above_stack(obs):
            return lagging or unloaded
        return (lagging and stalled) or (unloaded and self._unload >= self.config.firm_unload)

    def _hands_stalled(self, obs: Observation) -> bool:
        """The measured hands, having come down ``stall_start`` in the descent, came down
        less than ``stall_drop`` over its last ``stall_time`` (held up: on a support, or on
        the body)."""
        cfg = self.config
        if self.phase != "descend" or set(obs.diagnostics.hands) != {"left", "right"}:
            return False
        now = measured_hand_z(obs)
        if self._descent_top is None:
            self._descent_top = now
        self._hand_heights.append((obs.time, now))
        since = obs.time - cfg.stall_time - 1e-9
        self._hand_heights = [h for h in self._hand_heights if h[0] >= since]
        first_time, first = self._hand_heights[0]
        if obs.time - first_time < cfg.stall_time - 1e-9:
            return False  # not yet watched for that long
        if self._descent_top - now < cfg.stall_start:
            return False  # not yet come down
        return first - now < cfg.stall_drop

    def _held_lean(self, obs: Observation) -> float | None:
        """The held box's lean along the heading (rad) from a fresh detection, else None."""
        box = self._fresh_held(obs)
        return None if box is None else box.lean_forward(obs.base_pose[2])

    def _fresh_held(self, obs: Observation):
        """The held box's detection if it is fresh, else None."""
        box = obs.boxes.get(self.params.box)
        return None if box is None or box.age > self.config.fresh else box

    def _reset_load(self) -> None:
        """Forget what the last lowering measured (the feet's load, the seen gaps, the extra
        descent): each is taken afresh in the next."""
        self._load = []
        self._unloaded_since = None
        self._unload = 0.0
        self._gaps = []
        self._extra = 0.0
        self._hand_heights = []
        self._descent_top = None

    def _support_took_load(self, obs: Observation) -> bool:
        """The feet carry less than they did early in the lowering: the box rests on something.

        Needs foot force sensors (``proprio.foot_force``); without them, never."""
        forces = obs.proprio.foot_force
        if not forces:
            return False
        total = float(sum(forces.values()))
        if self.phase == "lower" and self._in_phase(obs) < self.config.load_window:
            self._load.append(total)
            return False
        self._unload = float(np.mean(self._load)) - total if self._load else 0.0
        if not self._load or self._unload <= self.config.unload:
            self._unloaded_since = None
            return False
        if self._unloaded_since is None:
            self._unloaded_since = obs.time
        return obs.time - self._unloaded_since >= self.config.unload_time - 1e-9

    def _start_approach(self, obs: Observation, distance: float) -> None:
        x, y, _ = self.params.location
        heading = obs.base_pose[2] + self._target_in_base(obs)[1]
        target = (x - distance * math.cos(heading), y - distance * math.sin(heading), heading)
        self.approach = GoToWithBox(self.goto_config, self.grip, self.body)
        self.approach.start(
            obs, GoToWithBoxParams(target, self.params.box, self.width, float(self.size[0]))
        )
        self._enter("approach", obs)

    def _follows_box(self) -> bool:
        """The hands go, and follow, where the box hangs in them: on the floor (hip hinge)."""
        return self.posture is not None and self.posture.hinged

    def _track_box(self, obs: Observation) -> None:
        """Move ``hands_ahead`` towards the held box's offset from the hands, as seen now."""
        if not self._follows_box():
            return
        offsets = self._grip_offsets(obs)
        if offsets is None:
            return
        cfg = self.config
        # Drawn in only, never sent further out: the traced slide was forwards; the hands
        # were 3 cm beyond the plan for a box seen lagging when the G1 fell in the hinge
        # (Hanoi nominal seed 1022 at 643c09b; with this, it passed there)
        low = self.planned_ahead - cfg.track_range
        want = float(np.clip(offsets[0], low, self.planned_ahead))
        self.hands_ahead += (want - self.hands_ahead) * min(1.0, SKILL_DT / cfg.track_time)

    def _phase_lower(self, obs: Observation) -> Directive:
        cfg, posture = self.config, self.posture
        self._track_box(obs)
        centre, yaw = self._target_now(obs)
        centre = self._for_hands(centre)
        clear = posture.hand_z + cfg.clearance
        # The pelvis goes down; the box moves over the target with its bottom clear.
        hands = self._centre_pair(obs, self._hands(centre, yaw, clear, self.grip.squeeze))
        if self._rests(obs, lagging=False) or self._seen_resting(obs):
            # Already down (it hung lower than measured): let go here; pressing it into the
            # floor, the robot leaned on it and fell forwards when the hands opened.
            self._start_release(obs, centre, yaw)
        elif self._in_phase(obs) > cfg.lower_time:
            self._enter("descend", obs)
        return self._posture(obs, posture, hands)

    def _phase_descend(self, obs: Observation) -> Directive:
        cfg, posture = self.config, self.posture
        self._track_box(obs)
        centre, yaw = self._target_now(obs)
        centre = self._for_hands(centre)
        alpha = min(1.0, self._in_phase(obs) / (0.8 * cfg.descend_time))
        high = self._high_above_stack(obs)
        if alpha >= 1.0 and high:
            self._extra = min(
                cfg.extra_descent,
                self._extra + cfg.extra_descent / cfg.extra_descent_time * SKILL_DT,
            )
        hand_z = posture.hand_z + cfg.clearance * (1 - alpha) - cfg.release_gap - self._extra
        hands = self._centre_pair(obs, self._hands(centre, yaw, hand_z, self.grip.squeeze))
        sent = self.servo.command(obs, hands)
        # Resting on its support, the box holds the hands up: they lag the height they were
        # sent to (measured against what was sent, servo offset included, the lag shows at
        # once; against the bare target it took the sag out first, while the hands pressed
        # the box into the floor and lifted the robot).
        last = self._sent or sent
        lag = float(np.mean([obs.diagnostics.hands[s][2] - last[s][2] for s in sent]))
        self._sent = sent
        resting = self._rests(obs, lagging=alpha > 0.1 and lag > cfg.contact_lag)
        timed_out = self._in_phase(obs) > cfg.descend_time + (
            cfg.extra_descent_time if high else 0.0
        )
        if timed_out or resting:
            self._start_release(obs, centre, yaw)
        return self._posture(obs, posture, sent, servo=False)

    def _start_release(self, obs: Observation, centre: np.ndarray, yaw: float) -> None:
        """Let go where the box rests, and hold the body as it is now.

        The posture ramp may not have arrived when the box comes to rest (on a low
        stack, lowering put it down while the torso was still pitching into the hinge);
        ramping on with the hands open, the straight-legged G1 tipped forwards onto the
        stack (traced, Hanoi seed 1003)."""
        self._enter("release", obs)
        hands = obs.diagnostics.hands
        if set(hands) == {"left", "right"}:
            # Open about the box where the hands hold it, not where it was meant to be: one
            # hand opening about a target 10 cm to the side still pressed, and dragged
            # the released box 6 cm (Hanoi DR seed 1046 at 4d15f3f).
            centre = np.array(centre, dtype=float)
            centre[1] = sideways_midpoint(hands)
        self.release_at = (centre, yaw, measured_hand_z(obs))
        self._held_release = StancePoint.capture(obs, centre, yaw)
        diag = obs.diagnostics
        # No lower and no further bent over than the body is now.
        self.posture = dataclasses.replace(
            self.posture,
            base_height=max(self.posture.base_height, diag.base_height),
            base_pitch=min(self.posture.base_pitch, max(diag.torso_pitch, 0.0)),
        )

    def _phase_release(self, obs: Observation) -> Directive:
        cfg = self.config
        self.released = True
        centre, yaw, hand_z = self._release_now(obs)
        alpha = min(1.0, self._in_phase(obs) / (0.8 * cfg.release_time))
        margin = open_margin(self.grip, self.posture.hinged)
        inset = self.grip.squeeze + alpha * (-margin - self.grip.squeeze)
        if self._in_phase(obs) > cfg.release_time:
            self._enter("withdraw", obs)
        # No height servo once the hands let go: its offset was for holding the box up.
        return self._posture(
            obs, self.posture, self._hands(centre, yaw, hand_z, inset), servo=False
        )

    def _phase_withdraw(self, obs: Observation) -> Directive:
        cfg = self.config
        centre, yaw, hand_z = self._release_now(obs)
        alpha = min(1.0, self._in_phase(obs) / (0.8 * cfg.withdraw_time))
        # Straight back, level: the open hands slide off the box's sides without lifting it.
        # Hands drawn in for a box ahead of them end where they would have from the
        # standoff: drawn back the full length from nearer, the hips tilted on past the
        # hinge and the G1 went down (Hanoi seed 1017, move 1, at 9f301cc's parent).
        x = float(centre[0])
        end = min(max(x, self.hands_distance) - cfg.withdraw, x - cfg.withdraw / 2)
        back = replace_x(centre, x + alpha * (end - x))
        hands = self._hands(back, yaw, hand_z, -open_margin(self.grip, self.posture.hinged))
        if self._in_phase(obs) > cfg.withdraw_time:
            self._enter("rise", obs)
        return self._posture(obs, self.posture, hands, servo=False)

    def _phase_rise(self, obs: Observation) -> Directive:
        cfg = self.config
        settled = self.settledness.held(obs) >= FINISH_SETTLED
        risen = self._in_phase(obs) > cfg.rise_time
        if risen and (settled or self._in_phase(obs) > cfg.rise_time + cfg.rise_settle_max):
            # No further than keeps the heels off a stack behind (traced, Hanoi seed 1010:
            # the next tower's box, 0.9 m behind the one set on, was under the heels).
            self._start_walk_back(obs, cfg.step_back, cfg.step_back_keep)
            self._enter("step back", obs)
            return Directive(stand=True)
        return Directive(
            stand=True,
            base_height=self.body.nominal_height,
            base_pitch=0.0,
            hands=self._open_hands_forward(),
        )

    def _open_hands_forward(self) -> dict:
        """The empty hands forwards at chest height, outside the released box's faces.

        Centred on the box as it was let go, not on the pelvis: a box left 16 cm to the
        side had the rising right hand come down on it, push it off the stack and pull
        the G1 over (Hanoi DR seed 1046 at 4d15f3f)."""
        grip = self.grip
        hands = squeeze_hands(
            self.width, grip.carry_forward, grip.carry_height, -self.config.rise_hands_open
        )
        side = 0.0 if self.release_at is None else float(self.release_at[0][1])
        return shifted_sideways(hands, side)

    def _phase_step_back(self, obs: Observation) -> Directive:
        cfg = self.config
        if self._walked_back(obs, cfg.step_back, cfg.step_back_speed):
            self._enter("verify", obs)
            return Directive(stand=True)
        # The hands stay forwards: let down, the arms' weight moved back and the pelvis
        # forwards, and a knee swinging into the first step hit the box just set down
        # (traced, skill bench floor-move seed 1: 14-31 N, then a fall stepping back).
        return Directive(
            velocity=(-cfg.step_back_speed, 0.0, 0.0),
            stand=False,
            hands=self._open_hands_forward(),
        )

    def _phase_verify(self, obs: Observation) -> Directive:
        cfg, params = self.config, self.params
        box = obs.boxes.get(params.box)
        if box is None or box.age > cfg.fresh:
            if self._in_phase(obs) > cfg.verify_wait:
                self.fail(f"placed box {params.box} not seen after release")
            return Directive(stand=True)
        x, y, yaw = params.location
        error = math.hypot(box.pos[0] - x, box.pos[1] - y)
        height_error = abs(box.pos[2] - (self.support + self.size[2] / 2))
        yaw_error = abs(wrap_quarter(box.yaw - yaw))
        self.placed_error = (error, yaw_error)
        if error > cfg.position_tolerance or height_error > cfg.height_tolerance:
            self.fail(
                f"box {params.box} came to rest {error * 100:.0f} cm from the target and "
                f"{height_error * 100:.0f} cm off its height"
            )
        else:
            self.succeed(obs)
        return Directive(stand=True)


def full_hinge(
    posture: Posture, body: BodyGeometry, max_height: float, max_pitch: float = math.inf
) -> Posture:
    """The deepest hip hinge's torso (pitched no more than ``max_pitch``) and arms, the
    pelvis as high as puts the hands where ``posture`` does, up to ``max_height`` (higher
    hands then rise from the deep hinge's).

    A shallower hinge is mostly squat: its knees come forwards, and a held box coming
    down in front of them caught the thighs and pushed the G1 over (traced: 37-98 N on
    the hip links, then a fall forwards).  Fully hinged, with straighter legs, the knees
    stay back."""
    deep = posture_for(body.hinge_height + body.hinge_hand_low, body)
    hands = posture.base_height + posture.hand_z
    height = min(hands - deep.hand_z, body.nominal_height, max_height)
    pitch = min(deep.base_pitch, max_pitch)
    return dataclasses.replace(deep, base_height=height, base_pitch=pitch, hand_z=hands - height)


def lowest_corner(box) -> float:
    """Height (m) of a perceived box's lowest corner, from its centre, size and up axis.

    Tilted by t, its bottom corner lies (h/2)cos t + (d/2)sin t below the centre; d is
    taken as its longer horizontal edge, so the corner is never put too high."""
    uz = float(np.clip(box.up[2], -1.0, 1.0))
    half = np.asarray(box.size, float) / 2
    return float(box.pos[2] - half[2] * abs(uz) - max(half[0], half[1]) * math.sqrt(1 - uz * uz))


def sideways_midpoint(hands: dict) -> float:
    """The hands' midpoint sideways (base frame y, m)."""
    return float(np.mean([hand[1] for hand in hands.values()]))


def shifted_sideways(hands: dict, offset: float) -> dict:
    """Every hand target moved ``offset`` m sideways (base frame y); their gap is kept."""
    return {side: (x, y + offset, z) for side, (x, y, z) in hands.items()}


def replace_x(point: np.ndarray, x: float) -> np.ndarray:
    out = np.array(point, dtype=float)
    out[0] = x
    return out
