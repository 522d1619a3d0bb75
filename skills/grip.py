"""Holding a box between the hands: where the hands go, and telling when the box is gone.

The G1's hand point is the centre of its paddle, ``palm_offset`` behind the
palm surface.  Hands commanded ``squeeze`` inside the box's faces are stopped
by the box, so while it is held the measured hand separation stays about
``width + 2 palm_offset``; once the box is gone the hands close to
``width - 2 squeeze``.  The separation the encoders measure tells the two apart
without any force sensing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skills.base import Observation
from wbc.directive import Directive


@dataclass(frozen=True)
class GripConfig:
    """Hand placement (m) for holding a box; defaults for the G1."""

    squeeze: float = 0.07
    """hand points commanded this far inside the box's faces.  The controller's hand force
    (2500 N/m towards the target, at most 80 N) then presses mostly sideways, into the
    faces, even when a heavy box pulls the hands below their height targets (skill
    benchmark carry-floor, seeds 0-7: boxes lost in the carry 2 nominal + 2 DR at
    0.048 m, 0 + 0 at 0.07 m; pickup-floor and its Place back unchanged)."""
    open_margin: float = 0.06
    """hands this far outside the faces while reaching around a box."""
    hinge_open_margin: float = 0.11
    """the same in a hip hinge, and for any box on the way down to it: the arms come from
    above the box, and wider the elbows and wrists clear its top edges (at 0.06 m a wrist
    caught a stack's top box and pushed it off)."""
    palm_offset: float = 0.045
    """hand point behind the palm surface (G1 rubber hand: its mesh reaches 0.045 m
    inwards of the hand point and 0.022 m outwards)."""
    carry_forward: float = 0.40
    """hand distance ahead of the pelvis while carrying a box taken standing or squatting
    (drawn in closer, a box taken from a stack swung out of the palms in the measured
    runs)."""
    carry_forward_hinge: float = 0.47
    """the same for a box taken with a hip hinge (off the floor).  The arms do not reach
    it with a heavy box: it stops the hands near 0.41 m and the hand force pulls forwards.
    At 0.40 m a 2.9 kg box came up tilted 30° between the palms and the elbows, which
    rest on its top edges, and slipped out within 30 s of carrying (skill benchmark
    carry-floor-heavy, seeds 0-7: lost 6 + 6 of 8 + 8 at 0.40 m, 0 + 1 at 0.47 m).  In Hanoi
    such boxes, now kept, fell more often when set down on the floor: see
    docs/benchmark.md.  At this stretch (~0.40 m reached) the forearms run 0.165 m either
    side of the mid-line, on a large box's side faces, and pinch it instead of the palms;
    holding such boxes closer (0.36 m, the elbows bent out to 0.20 m) halved their tilt in
    the carry but set them down worse (docs/skills.md, "A floor box on the elbows")."""
    carry_height: float = 0.20
    """hand height above the pelvis while carrying (measured on stack-top pickups, truth
    and skill agreeing: 0.20 m 18/20 nominal and 7/10 with DR, 0.12 m 13/20 and 4/10;
    lower, the box tilted in the grip and rested on the box below)."""
    carry_height_hinge: float = 0.20
    """the same for a box taken with a hip hinge (off the floor).  Lower hands keep a large
    box on the palms, not between the elbows, but measured worse in Hanoi: carried at
    0.10 a box met the top box of a two-box stack as the robot arrived to set it down
    there, and only risen to 0.10 during the lift it did no better (seeds 1020-1029: see
    docs/skills.md, "A floor box on the elbows")."""
    palm_pitch: float | None = 1.2
    """rad the hands' long axes point below horizontal whenever they reach for, hold or set
    down a box taken with a hip hinge (a box on the floor; the controller's ``palms``;
    ``None`` leaves their orientation free).  Held the same from the hip hinge to the
    carry, the palms stay flat on the box's side faces and the box keeps its level between
    them (measured after 8 floor pickups: tilt 2-24° at 1.2 rad, 7-40° at 0.9, 33-73°
    free; at 0.6 the forearms, not the palms, held the box)."""
    palm_pitch_squat: float | None = 0.6
    """the same for a box taken standing or squatting (on a stack or a support): the hand
    then points along the arm, which reaches furthest that way (traced on Hanoi seed
    1000: at 1.2 rad the hands stopped 5 cm short of the stack's top box's centre, held
    it behind its centre and it turned 44° in the carry; at 0.6 they reached it and it
    turned 13°)."""
    lost_debounce: float = 0.2
    """s the hands must stay closed before the box counts as lost."""
    lift_slack: float = 0.05
    """m the measured hands may be above their carry height and still count as carrying
    there (a skill taking over a box held higher keeps it up)."""
    tall_stack_margin: float = 0.10
    """m a carried box's bottom is kept above the top of a stack it is walked up to (4-box
    Hanoi seed 2's last move: at 0.05 the box arrived 3 cm clear, a few cm more tilted or
    sagging than planned, nudged the stack's top box through the final fine steps, and
    the G1 fell; at 0.10 the episode completed)."""
    min_lift: float = 0.05
    """m below which such a lift is not made, so that only a box that would pass less than
    ``tall_stack_margin - min_lift`` (5 cm) above the stack is raised.  At 0.08 (2 cm):
    Hanoi DR seed 2015 (at 0da44fb) carried b1 to the stack b2 on b3 planned 2.3 cm above
    it; held 1 cm lower than planned it passed 1.3 cm above b2 (0.54 kg), and the arrival's
    fine steps pushed b2 20 cm over b3's edge, where it tipped off as b1 was set down.  In
    Hanoi with three boxes, 89 Places onto a stack (seeds 1020-1039) had arrived 3.5 cm or
    more above it at the carry height."""


def squeeze_hands(width: float, forward: float, height: float, inset: float) -> dict:
    """Hand targets ``inset`` inside (> 0) or outside (< 0) faces ``width`` apart."""
    side = width / 2 - inset
    return {"left": (forward, side, height), "right": (forward, -side, height)}


def open_margin(grip: GripConfig, hinged: bool) -> float:
    """How far outside the box's faces the open hands go."""
    return grip.hinge_open_margin if hinged else grip.open_margin


def palms_for(
    hands: dict, grip: GripConfig, pitch: float | None = None
) -> tuple[float, float] | None:
    """The directive's palm orientation for both-hand targets: ``pitch`` (by default the
    grip's), the palms facing each other along the line between the targets (a turned
    box's faces)."""
    pitch = grip.palm_pitch if pitch is None else pitch
    if grip.palm_pitch is None or pitch is None or set(hands) != {"left", "right"}:
        return None
    dx, dy = np.asarray(hands["left"][:2], float) - np.asarray(hands["right"][:2], float)
    return (pitch, float(np.arctan2(-dx, dy)))


def held_palm_pitch(obs: Observation, grip: GripConfig) -> float | None:
    """The palm pitch a box in the hands was taken with: of the grip's two, the one nearer
    the hands' measured pitch (a held box turns with the palms, so skills that take over
    a held box keep its pitch)."""
    choices = [p for p in (grip.palm_pitch, grip.palm_pitch_squat) if p is not None]
    measured = obs.diagnostics.palm_pitch
    if not choices or set(measured) != {"left", "right"}:
        return grip.palm_pitch
    mean = float(np.mean(list(measured.values())))
    return min(choices, key=lambda p: abs(p - mean))


def carry_directive(
    width: float, grip: GripConfig, pitch: float | None = None, lift: float = 0.0, **components
) -> Directive:
    """Standing or walking (``components``) with a box ``width`` wide held for carrying,
    the palms at ``pitch`` (by default the grip's), ``lift`` m above the carry height."""
    hands = hold_hands(width, grip, pitch, lift)
    return Directive(hands=hands, palms=palms_for(hands, grip, pitch), **components)


def taken_hinged(grip: GripConfig, pitch: float | None = None) -> bool:
    """A box held at palm ``pitch`` (by default the grip's) was taken with a hip hinge."""
    return grip.palm_pitch is not None and pitch in (None, grip.palm_pitch)


def carry_forward(grip: GripConfig, pitch: float | None = None) -> float:
    """How far ahead of the pelvis the hands carry a box held at palm ``pitch`` (by default
    the grip's, the hip hinge's)."""
    return grip.carry_forward_hinge if taken_hinged(grip, pitch) else grip.carry_forward


def carry_height(grip: GripConfig, pitch: float | None = None) -> float:
    """How high above the pelvis the hands carry a box held at palm ``pitch``."""
    return grip.carry_height_hinge if taken_hinged(grip, pitch) else grip.carry_height


def hold_hands(
    width: float, grip: GripConfig, pitch: float | None = None, lift: float = 0.0
) -> dict:
    """The carrying hand targets for a box ``width`` wide held at palm ``pitch``, ``lift``
    m above the carry height."""
    height = carry_height(grip, pitch) + lift
    return squeeze_hands(width, carry_forward(grip, pitch), height, grip.squeeze)


def measured_hand_z(obs: Observation) -> float:
    """Mean measured height of the hands above the pelvis (m)."""
    return float(np.mean([hand[2] for hand in obs.diagnostics.hands.values()]))


def held_lift(obs: Observation, grip: GripConfig, pitch: float | None = None) -> float:
    """How far (m) above their carry height the hands hold a box now: more than the sag
    of a heavy box's hands below it (a box carried over a tall stack stays up there)."""
    if set(obs.diagnostics.hands) != {"left", "right"}:
        return 0.0
    return max(0.0, measured_hand_z(obs) - carry_height(grip, pitch) - grip.lift_slack)


def hand_separation(obs: Observation) -> float:
    """Measured distance between the hand points along the base's y axis (m)."""
    hands = obs.diagnostics.hands
    if "left" not in hands or "right" not in hands:
        return float("nan")
    return float(np.asarray(hands["left"])[1] - np.asarray(hands["right"])[1])


def hands_closed_on(obs: Observation, width: float, grip: GripConfig) -> bool:
    """The hands are closer together than a box ``width`` wide between the palms allows.

    The threshold is halfway between 'held' (width + 2 palm_offset) and 'gone'
    (width - 2 squeeze).
    """
    return hand_separation(obs) < width + grip.palm_offset - grip.squeeze


class LossDetector:
    """Debounced: the hands closed on nothing for ``grip.lost_debounce`` seconds."""

    def __init__(self, grip: GripConfig):
        self.grip = grip
        self.closed_since: float | None = None

    def lost(self, obs: Observation, width: float) -> bool:
        if hands_closed_on(obs, width, self.grip):
            if self.closed_since is None:
                self.closed_since = obs.time
            return obs.time - self.closed_since >= self.grip.lost_debounce
        self.closed_since = None
        return False
