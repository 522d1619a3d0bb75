"""What Pickup and Place share: named phases, the grip and body, a posture directive, approaches.

A manipulation skill runs as a sequence of named phases, each handled by a
``_phase_<name>`` method; ``_enter`` switches phase and ``_in_phase`` says for
how long the current one has run.  When the target is out of the hands'
range, the skill steps round with an internal GoTo (its ``approach``) and then
re-enters its planning phase.
"""

from __future__ import annotations

import dataclasses
import math

from skills.base import Observation, Skill
from skills.body import BodyGeometry
from skills.goto import GoTo, GoToConfig
from skills.grip import GripConfig, LossDetector, palms_for
from skills.reach import HandServo, Posture
from skills.routing import free_travel
from wbc.directive import Directive


class ManipulationSkill(Skill):
    """Base of Pickup and Place (see the module docstring)."""

    first_phase = "plan"
    # False: an approach that stops short of its tolerance is not a failure; the planning
    # phase measures again and decides whether the target is within the hands' range.
    approach_must_arrive = True

    def __init__(
        self,
        config,
        grip: GripConfig | None,
        body: BodyGeometry,
        goto: GoToConfig,
    ):
        super().__init__()
        self.config = config
        self.grip = grip or GripConfig()
        self.body = body
        self.goto_config = goto
        self.phase = self.first_phase
        self.since = 0.0
        self.posture: Posture | None = None
        self.approach: GoTo | None = None
        self.loss = LossDetector(self.grip)
        self.servo = HandServo()
        self.palm_pitch = self.grip.palm_pitch  # the pitch this skill holds the palms at
        self._back_from: tuple[float, float] = (0.0, 0.0)  # where the walk back began
        self._back_length = 0.0  # m; the walk back, shortened by a stack behind

    def _enter(self, phase: str, obs: Observation) -> None:
        self.phase, self.since = phase, obs.time

    @property
    def phase_label(self) -> str:
        if self.phase == "approach" and self.approach is not None:
            return f"approach ({self.approach.phase_label})"
        return self.phase

    @property
    def _squat_body(self) -> BodyGeometry:
        """The body with the skill's squat limit (its config's ``squat_height``)."""
        low = max(self.body.min_height, self.config.squat_height)
        return dataclasses.replace(self.body, min_height=low)

    def _in_phase(self, obs: Observation) -> float:
        return obs.time - self.since

    def _start_walk_back(self, obs: Observation, length: float, keep: float) -> None:
        """Begin walking straight back ``length`` m, shortened to keep the heels ``keep`` m
        off any stack behind (read by :meth:`_walked_back`)."""
        x, y, yaw = obs.base_pose
        self._back_from = (x, y)
        self._back_length = free_travel(
            (x, y), yaw + math.pi, obs.obstacles, self.body.heel_reach + keep, length
        )

    def _walked_back(self, obs: Observation, length: float, speed: float) -> bool:
        """The walk back has gone its way, or run three times as long as ``length`` m at
        ``speed`` m/s takes (the phase's clock)."""
        moved = math.dist(obs.base_pose[:2], self._back_from)
        return moved >= self._back_length or self._in_phase(obs) > 3 * length / speed

    def _run_phase(self, obs: Observation) -> Directive:
        if self.elapsed(obs) > self.config.timeout:
            self.fail(f"timeout after {self.config.timeout:.0f} s in phase {self.phase}")
            return self.hold_directive(obs)
        return getattr(self, f"_phase_{self.phase.replace(' ', '_')}")(obs)

    def _phase_approach(self, obs: Observation) -> Directive:
        directive = self.approach.step(obs)
        outcome = self.approach.status
        if outcome.done:
            if outcome.status.value == "failure" and self.approach_must_arrive:
                self.fail(f"approach failed: {outcome.reason}")
            else:
                self._enter(self.first_phase, obs)
        return directive

    def _posture(
        self, obs: Observation, posture: Posture, hands: dict, servo: bool = True
    ) -> Directive:
        """Stand at ``posture``, hands at ``hands`` (height-servoed unless ``servo`` is off)."""
        if servo:
            hands = self.servo.command(obs, hands)
        height = posture.base_height
        # Lowering, the pelvis goes down over a set time: in a hinge, arriving when the hips
        # have bent the config's bend_lead share of the way (lowering it first is a squat,
        # and its knees push a box on the floor away; bending first tips it backwards), in
        # a squat over the config's squat_time.
        if posture.hinged:
            ramp = self.config.bend_lead * bend_time(posture)
        else:
            ramp = self.config.squat_time
        if self.phase == "lower" and ramp > 0.0:
            share = min(1.0, self._in_phase(obs) / ramp)
            height = self.body.nominal_height + share * (height - self.body.nominal_height)
        return Directive(
            stand=True,
            base_height=height,
            base_pitch=posture.base_pitch,
            hands=hands,
            palms=palms_for(hands, self.grip, self.palm_pitch),
        )


BEND_RATE = 0.6  # rad/s the controller pitches the torso at (WBCConfig.pitch_rate)


def bend_time(posture: Posture) -> float:
    """Seconds the controller takes to pitch the torso into ``posture``."""
    return posture.base_pitch / BEND_RATE
