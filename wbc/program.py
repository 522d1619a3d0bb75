"""Scripted directive programs: timed segments of directives, blended so they do not jump.

A :class:`DirectiveProgram` feeds a controller the directive stream a skill
would, for demos (``hanoi-tamp wbc demo``) and the WBC benchmark.  Programs
are built in (:data:`BUILTIN_PROGRAMS`) or read from YAML/JSON files::

    name: wave
    blend: 0.3                 # s; default blend into every segment
    segments:
      - {duration: 1.0}        # stand still (stand defaults to true)
      - {duration: 4.0, stand: false, velocity: [0.3, 0.0, 0.0]}
      - {duration: 2.0, base_height: 0.65, hands: {left: [0.3, 0.2, 0.1]}}

Blending, over the first ``blend`` seconds of a segment (clipped to its
duration, so every segment reaches its own values by its end):

- ``velocity`` goes linearly from the previous segment's effective velocity
  to this one's (inactive or ``stand: true`` counts as zero), so walking
  ramps up and down and the distance walked is exactly speed x duration;
- ``stand`` is false while either segment steps: a robot that stops keeps
  stepping while it decelerates, then brings its feet together;
- ``base_height``, ``base_pitch``, each arm joint and each hand blend when
  both segments set them; otherwise this segment's mask applies at once (a
  component switched on or off jumps, and smoothing that is the controller's
  job).  The blended directive therefore has a segment's own mask and values
  between two valid ones, so it is valid whenever the segments are.
"""

from __future__ import annotations

import bisect
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from wbc.directive import Directive, DirectiveLimits
from wbc.errors import DirectiveError, ProgramError

DEFAULT_BLEND = 0.3  # s
Vec3 = tuple[float, float, float]

# --- numbers of the built-in programs (sized for the Unitree G1) ------------
G1_NOMINAL_HEIGHT = 0.757  # m, pelvis height of the G1 standing pose (robot spec)
SQUAT_HEIGHT = 0.55  # m, the pickup task's lowest pelvis height
SQUAT_PITCH = 0.3  # rad, torso forward while squatting
CARRY_BOX_SIZE = 0.35  # m, edge of the carried box (the largest Hanoi box)
CARRY_BOX_MASS = 3.0  # kg, the heaviest Hanoi box
# Hand targets for holding a box in front of the G1 (pelvis frame).  The G1's
# shoulder-pitch joints sit at (0, +-0.10, 0.29) m from the pelvis and a hand
# point (palm centre) reaches at most ~0.45 m from them (measured on the MJCF).
# 0.32 m forward and 0.10 m above the pelvis is ~0.38 m from the shoulder
# (~85 % of full reach: the elbow stays bent, so the arm can still squeeze)
# and leaves the box's near face (0.32 - 0.175 m) ~6 cm ahead of the torso's
# front (0.08 m), clear of it while walking.
HAND_FORWARD = 0.32  # m
HAND_HEIGHT = 0.10  # m above the pelvis origin
# The hands close on the box this far inside its faces.  The hand point is 4.5 cm
# behind the palm surface of the G1's (solid) rubber hand, so the palm is driven
# ~2.7 cm into the box, as far as with the 0.04 m this was when only the wrists
# collided (2.3 cm behind their surface).  Measured on the carry course (5 seeds,
# nominal): 0.018 m walks 4.7 m on average before falling, 0.04 m 1.6 m.
SQUEEZE = 0.018  # m
GRASP_HEIGHT = 0.68  # m, pelvis height while the hands close on the box
PRE_GRASP_OPENING = 0.05  # m, hands this far outside the box faces before closing


def box_squeeze_hands(
    box_width: float, forward: float, height: float, squeeze: float = SQUEEZE
) -> dict[str, Vec3]:
    """Hand targets (base frame) that squeeze a box of ``box_width`` between the palms.

    The hands sit ``forward`` ahead of and ``height`` above the base origin, at
    +-(box_width / 2 - squeeze) sideways: ``squeeze`` > 0 presses inward, < 0
    leaves the hands open outside the box.

    Example::

        box_squeeze_hands(0.35, forward=0.32, height=0.10)
        # {'left': (0.32, 0.155, 0.1), 'right': (0.32, -0.155, 0.1)}
    """
    side = box_width / 2 - squeeze
    return {"left": (forward, side, height), "right": (forward, -side, height)}


# --- the program ------------------------------------------------------------
@dataclass(frozen=True)
class Segment:
    """One timed directive of a program; fields left ``None``/empty are inactive."""

    duration: float  # s
    velocity: Vec3 | None = None  # (vx, vy, yaw rate), base frame
    stand: bool = True
    base_height: float | None = None
    base_pitch: float | None = None
    arm_joints: Mapping[str, float] = field(default_factory=dict)
    hands: Mapping[str, Vec3] = field(default_factory=dict)
    blend: float | None = None  # s to blend into this segment; None: the program's
    label: str = ""

    def directive(self) -> Directive:
        return Directive(
            velocity=None if self.velocity is None else tuple(self.velocity),
            stand=self.stand,
            base_height=self.base_height,
            base_pitch=self.base_pitch,
            arm_joints=dict(self.arm_joints),
            hands={side: tuple(p) for side, p in self.hands.items()},
        )

    def effective_velocity(self) -> Vec3:
        """What the robot is asked to move at: zero if inactive or standing."""
        if self.velocity is None or self.stand:
            return (0.0, 0.0, 0.0)
        return tuple(self.velocity)


@dataclass(frozen=True)
class Pedestal:
    """A box on a pedestal in front of the robot's start, for programs that pick one up."""

    forward: float  # m, box centre ahead of the robot's start
    top_height: float  # m, pedestal top above the floor
    box_size: Vec3 = (CARRY_BOX_SIZE,) * 3
    box_mass: float = CARRY_BOX_MASS
    friction: float = 0.6


def _lerp(a: float, b: float, alpha: float) -> float:
    return a + (b - a) * alpha


def _lerp3(a: Sequence[float], b: Sequence[float], alpha: float) -> Vec3:
    return tuple(_lerp(x, y, alpha) for x, y in zip(a, b))


class DirectiveProgram:
    """A timed sequence of directive segments with linear blends between them.

    Example::

        program = DirectiveProgram(
            [Segment(1.0), Segment(3.0, velocity=(0.3, 0.0, 0.0), stand=False), Segment(1.0)]
        )
        program.duration              # 5.0
        program.directive_at(2.0)     # walking at 0.3 m/s
    """

    def __init__(
        self,
        segments: Sequence[Segment],
        blend: float = DEFAULT_BLEND,
        name: str = "program",
        description: str = "",
        pedestal: Pedestal | None = None,
    ):
        if not segments:
            raise ProgramError(f"program {name!r} has no segments; give at least one")
        if not blend >= 0:
            raise ProgramError(f"program {name!r}: blend must be >= 0 s, got {blend}")
        for i, segment in enumerate(segments):
            if not segment.duration > 0:
                raise ProgramError(
                    f"program {name!r}: segment {i}: duration must be > 0 s, got {segment.duration}"
                )
        self.segments = list(segments)
        self.blend = blend
        self.name = name
        self.description = description
        self.pedestal = pedestal
        self.starts = [0.0]
        for segment in self.segments:
            self.starts.append(self.starts[-1] + segment.duration)
        self._blends = [
            min(self.blend if s.blend is None else s.blend, s.duration) for s in self.segments
        ]
        self._own = [s.directive() for s in self.segments]

    @property
    def duration(self) -> float:
        return self.starts[-1]

    def segment_index(self, t: float) -> int:
        """The segment running at time ``t`` (the first before 0, the last after the end)."""
        i = bisect.bisect_right(self.starts, t) - 1
        return min(max(i, 0), len(self.segments) - 1)

    def directive_at(self, t: float) -> Directive:
        """The directive at program time ``t`` (s); after the end the last one holds."""
        i = self.segment_index(t)
        into = t - self.starts[i]
        blend = self._blends[i]
        if i == 0 or blend <= 0 or into >= blend:
            return _copy(self._own[i])
        return self._blended(self.segments[i - 1], self.segments[i], into / blend)

    @staticmethod
    def _blended(prev: Segment, seg: Segment, alpha: float) -> Directive:
        velocity = None
        if prev.velocity is not None or seg.velocity is not None:
            velocity = _lerp3(prev.effective_velocity(), seg.effective_velocity(), alpha)

        def scalar(a: float | None, b: float | None) -> float | None:
            return b if a is None or b is None else _lerp(a, b, alpha)

        return Directive(
            velocity=velocity,
            stand=prev.stand and seg.stand,
            base_height=scalar(prev.base_height, seg.base_height),
            base_pitch=scalar(prev.base_pitch, seg.base_pitch),
            arm_joints={
                joint: value
                if joint not in prev.arm_joints
                else _lerp(prev.arm_joints[joint], value, alpha)
                for joint, value in seg.arm_joints.items()
            },
            hands={
                side: tuple(p) if side not in prev.hands else _lerp3(prev.hands[side], p, alpha)
                for side, p in seg.hands.items()
            },
        )

    def validate(self, limits: DirectiveLimits) -> DirectiveProgram:
        """ProgramError naming the segment whose directive (or blend into it) is invalid."""
        for i, segment in enumerate(self.segments):
            where = f"program {self.name!r}: segment {i}" + (
                f" ({segment.label})" if segment.label else ""
            )
            try:
                self._own[i].validate(limits)
                # Mid-blend: the zero velocity a stop blends through must be valid too.
                self.directive_at(self.starts[i] + self._blends[i] / 2).validate(limits)
            except DirectiveError as error:
                raise ProgramError(f"{where}: {error}") from None
        return self

    def describe(self) -> str:
        text = f"{self.name}: {len(self.segments)} segments, {self.duration:.1f} s"
        return f"{text} — {self.description}" if self.description else text

    # --- files ----------------------------------------------------------
    @classmethod
    def load(cls, path: Path | str) -> DirectiveProgram:
        """Read a YAML or JSON program; one-line ProgramError naming file and field."""
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as error:
            raise ProgramError(f"cannot read program file {path}: {error.strerror}") from None
        try:
            data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
        except (json.JSONDecodeError, yaml.YAMLError) as error:
            kind = "JSON" if path.suffix == ".json" else "YAML"
            raise ProgramError(
                f"{path}: not valid {kind}: {' '.join(str(error).split())}"
            ) from None
        try:
            model = ProgramFile.model_validate(data)
        except ValidationError as error:
            raise ProgramError(f"{path}: {_first_error(error)}") from None
        return model.to_program(default_name=path.stem)


def _copy(directive: Directive) -> Directive:
    # Callers may mutate what they get (dict fields); the cached one must stay intact.
    return replace(directive, arm_joints=dict(directive.arm_joints), hands=dict(directive.hands))


# --- file form ----------------------------------------------------------------
class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class SegmentFile(_Strict):
    """One segment in a program file."""

    duration: float = Field(gt=0, description="s")
    velocity: Vec3 | None = Field(None, description="(vx m/s, vy m/s, yaw rate rad/s)")
    stand: bool = True
    base_height: float | None = None
    base_pitch: float | None = None
    arm_joints: dict[str, float] = Field(default_factory=dict)
    hands: dict[Literal["left", "right"], Vec3] = Field(default_factory=dict)
    blend: float | None = Field(None, ge=0)
    label: str = ""


class PedestalFile(_Strict):
    forward: float = Field(gt=0)
    top_height: float = Field(gt=0)
    box_size: Vec3 = (CARRY_BOX_SIZE,) * 3
    box_mass: float = Field(CARRY_BOX_MASS, gt=0)
    friction: float = Field(0.6, ge=0)


class ProgramFile(_Strict):
    """A program file: name, default blend, optional pedestal prop, segments."""

    name: str | None = None
    description: str = ""
    blend: float = Field(DEFAULT_BLEND, ge=0)
    pedestal: PedestalFile | None = None
    segments: list[SegmentFile] = Field(min_length=1)

    def to_program(self, default_name: str) -> DirectiveProgram:
        return DirectiveProgram(
            [Segment(**s.model_dump()) for s in self.segments],
            blend=self.blend,
            name=self.name or default_name,
            description=self.description,
            pedestal=None if self.pedestal is None else Pedestal(**self.pedestal.model_dump()),
        )


def _first_error(error: ValidationError) -> str:
    """The first validation error as ``field.path: message (got value)``, on one line."""
    first = error.errors()[0]
    where = ".".join(str(part) for part in first["loc"]) or "top level"
    message = first["msg"].removeprefix("Value error, ")
    text = f"{where}: {message}"
    if first["type"] not in ("missing", "value_error"):
        text += f" (got {first['input']!r:.60})"
    return " ".join(text.split())


# --- built-in programs ------------------------------------------------------------
def _walk_square(nominal_height: float) -> DirectiveProgram:
    speed, turn = 0.3, 0.6  # m/s, rad/s
    side = [
        Segment(1.0 / speed, velocity=(speed, 0.0, 0.0), stand=False, label="forward 1 m"),
        Segment((math.pi / 2) / turn, velocity=(0.0, 0.0, turn), stand=False, label="turn 90°"),
    ]
    return DirectiveProgram(
        [Segment(1.0, label="stand"), *side * 4, Segment(2.0, label="stand")],
        name="walk-square",
        description="walk a 1 m square: forward 1 m and turn 90° in place, four times",
    )


def squat_segments(
    nominal_height: float,
    repeats: int,
    hands: Mapping[str, Vec3],
    depth: float = SQUAT_HEIGHT,
    pitch: float = SQUAT_PITCH,
    hold: float = 1.0,
) -> list[Segment]:
    """Squat to ``depth`` with the torso pitched and the hands forward, and rise, ``repeats`` x."""
    # Lowering 0.2 m takes 2 s of blend (~0.1 m/s): a squat, not a drop.
    down = Segment(
        2.0 + hold, base_height=depth, base_pitch=pitch, hands=hands, blend=2.0, label="squat"
    )
    up = Segment(
        2.0 + hold, base_height=nominal_height, base_pitch=0.0, hands=hands, blend=2.0, label="rise"
    )
    return [down, up] * repeats


def _squat_rise(nominal_height: float) -> DirectiveProgram:
    # Hands forward as if about to take a 0.26 m (the smallest) box, reachable with
    # bent elbows whether the pitch is taken in the hips or in the waist.
    hands = box_squeeze_hands(0.26, forward=0.30, height=0.05, squeeze=0.0)
    standing = Segment(1.5, base_height=nominal_height, base_pitch=0.0, label="stand")
    return DirectiveProgram(
        [standing, *squat_segments(nominal_height, 2, hands), standing],
        name="squat-rise",
        description=f"squat to {SQUAT_HEIGHT} m with the torso pitched {SQUAT_PITCH} rad "
        "and the hands forward, rise; twice",
    )


def carry_pedestal() -> Pedestal:
    """The pedestal the carry programs pick the box from: box mid-height at the grasping hands."""
    return Pedestal(
        forward=HAND_FORWARD, top_height=GRASP_HEIGHT + HAND_HEIGHT - CARRY_BOX_SIZE / 2
    )


def grasp_segments(nominal_height: float) -> list[Segment]:
    """Crouch to the box on the pedestal, open hands beside it, squeeze, stand up (lift)."""
    open_hands = box_squeeze_hands(
        CARRY_BOX_SIZE, HAND_FORWARD, HAND_HEIGHT, squeeze=-PRE_GRASP_OPENING
    )
    held = box_squeeze_hands(CARRY_BOX_SIZE, HAND_FORWARD, HAND_HEIGHT)
    return [
        Segment(1.0, base_height=nominal_height, label="stand"),
        Segment(2.5, base_height=GRASP_HEIGHT, hands=open_hands, blend=2.0, label="reach"),
        Segment(1.5, base_height=GRASP_HEIGHT, hands=held, blend=1.0, label="squeeze"),
        Segment(3.0, base_height=nominal_height, hands=held, blend=2.5, label="lift"),
    ]


def carry_walk(
    distance: float, speed: float, nominal_height: float, yaw_rate: float = 0.0, label: str = ""
) -> Segment:
    """A walking segment with the box held, covering ``distance`` m at ``speed`` m/s."""
    return Segment(
        abs(distance / speed),
        velocity=(speed, 0.0, yaw_rate),
        stand=False,
        base_height=nominal_height,
        hands=box_squeeze_hands(CARRY_BOX_SIZE, HAND_FORWARD, HAND_HEIGHT),
        label=label,
    )


def carry_turn(angle: float, rate: float, nominal_height: float, label: str = "") -> Segment:
    """Turn ``angle`` rad in place at ``rate`` rad/s with the box held."""
    return Segment(
        abs(angle / rate),
        velocity=(0.0, 0.0, math.copysign(rate, angle)),
        stand=False,
        base_height=nominal_height,
        hands=box_squeeze_hands(CARRY_BOX_SIZE, HAND_FORWARD, HAND_HEIGHT),
        label=label,
    )


def carry_stand(duration: float, nominal_height: float) -> Segment:
    return Segment(
        duration,
        base_height=nominal_height,
        hands=box_squeeze_hands(CARRY_BOX_SIZE, HAND_FORWARD, HAND_HEIGHT),
        label="stand holding",
    )


def _carry_box(nominal_height: float) -> DirectiveProgram:
    h = nominal_height
    return DirectiveProgram(
        [
            *grasp_segments(h),
            carry_walk(-0.5, -0.2, h, label="back 0.5 m"),
            carry_turn(math.pi / 2, 0.5, h, label="turn 90°"),
            carry_walk(1.0, 0.25, h, label="forward 1 m"),
            carry_stand(2.0, h),
        ],
        name="carry-box",
        description="squeeze the 0.35 m, 3 kg box on the pedestal, lift it by standing up, "
        "walk back 0.5 m, turn 90°, walk 1 m",
        pedestal=carry_pedestal(),
    )


def _stand(nominal_height: float) -> DirectiveProgram:
    return DirectiveProgram([Segment(60.0, label="stand")], name="stand", description="60 s still")


def _step_in_place(nominal_height: float) -> DirectiveProgram:
    return DirectiveProgram(
        [Segment(10.0, velocity=(0.0, 0.0, 0.0), stand=False, label="step in place")],
        name="step-in-place",
        description="step in place for 10 s",
    )


BUILTIN_PROGRAMS: dict[str, Callable[[float], DirectiveProgram]] = {
    "walk-square": _walk_square,
    "squat-rise": _squat_rise,
    "carry-box": _carry_box,
    "stand": _stand,
    "step-in-place": _step_in_place,
}


def builtin_program(name: str, nominal_height: float = G1_NOMINAL_HEIGHT) -> DirectiveProgram:
    """A built-in program; ``nominal_height`` is the robot's standing pelvis height."""
    if name not in BUILTIN_PROGRAMS:
        raise ProgramError(f"unknown program {name!r}; built-in: {', '.join(BUILTIN_PROGRAMS)}")
    return BUILTIN_PROGRAMS[name](nominal_height)


def load_program(name_or_path: str | Path, nominal_height: float = G1_NOMINAL_HEIGHT):
    """A built-in program by name, or a YAML/JSON program file."""
    text = str(name_or_path)
    if text in BUILTIN_PROGRAMS:
        return builtin_program(text, nominal_height)
    path = Path(text)
    if not path.is_file():
        raise ProgramError(
            f"unknown program {text!r}: not a built-in ({', '.join(BUILTIN_PROGRAMS)}) "
            "and no such file"
        )
    return DirectiveProgram.load(path)
