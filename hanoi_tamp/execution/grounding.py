"""Grounding: a ground action plus what is perceived → which skill to run, with which parameters.

:func:`ground` is the whole mapping, a pure function of the action, the
perceived :class:`~hanoi_tamp.execution.world.WorldView` and the plan's next
action; the skill classes themselves come from a :data:`SkillSet` (kind →
:class:`SkillSpec`), so tests and dry runs can pass stand-in skills.

==============================  ==================  ====================================
action                          skill kind          parameters
==============================  ==================  ====================================
``locomotion(from, to)``        ``goto``            ``target``: standoff pose at ``to``;
                                                    ``anchor``: the top box there, if seen
  … while holding a box         ``goto_with_box``   ``target``, ``anchor``, ``box``, its
                                                    width/depth
``pickup(box, loc)``            ``pickup``          ``box``
``unstack(box, under, loc)``    ``pickup``          ``box``
``putdown(box, loc)``           ``place``           ``box``, ``location`` (the tower)
``stack(box, under, loc)``      ``place``           ``box``, ``location`` (``under``'s pose),
                                                    ``onto=under``
==============================  ==================  ====================================
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from hanoi_tamp.execution.errors import GroundingError, SkillsUnavailableError
from hanoi_tamp.execution.world import Pose2D, WorldView
from hanoi_tamp.planning import GroundAction

DEFAULT_BOX_SIZE = (0.30, 0.30, 0.30)  # m; stands in for a stack whose boxes are not perceived

Standoff = Callable[
    [tuple[float, float], float, tuple[float, float, float], tuple[float, float]], Pose2D
]
"""``standoff(tower_xy, tower_yaw, box_size, robot_xy, floor=False, placing=False, stack=(),
others=()) -> (x, y, yaw)``; ``floor``: the box picked or placed there is on the floor;
``placing``: one is set down there; ``stack``: the perceived footprints ``(x, y, yaw, size_x,
size_y)`` of the boxes standing there; ``others``: the other stacks' discs ``(x, y, radius)``."""


@dataclass(frozen=True)
class SkillCall:
    """A grounded action: the skill kind, its parameters, and what it does to the grip."""

    kind: str
    params: dict[str, Any]
    action: GroundAction
    grasps: str | None = None
    """The box the robot holds after success (Pickup)."""
    releases: str | None = None
    """The box the robot lets go of on success (Place)."""


@dataclass(frozen=True)
class SkillSpec:
    """How to make one kind of skill: a factory for the skill and one for its parameters."""

    make: Callable[[], Any]
    params: Callable[..., Any] = field(default=dict)


SkillSet = dict[str, SkillSpec]
SKILL_KINDS = ("goto", "goto_with_box", "pickup", "place")


def simple_standoff(
    tower_xy: tuple[float, float],
    tower_yaw: float,
    box_size: tuple[float, float, float],
    robot_xy: tuple[float, float],
    floor: bool = False,
    placing: bool = False,
    stack: tuple = (),
    others: tuple = (),
) -> Pose2D:
    """Stand ``0.25 m + half the box depth`` from the stack, facing it from the robot's side.

    For the symbolic stand-in world, whose boxes stand exactly on each other (``stack`` is
    not needed); the physics path uses ``skills.standoff.standoff_pose``.
    """
    dx, dy = tower_xy[0] - robot_xy[0], tower_xy[1] - robot_xy[1]
    yaw = math.atan2(dy, dx) if math.hypot(dx, dy) > 1e-6 else tower_yaw
    distance = 0.25 + max(box_size[0], box_size[1]) / 2
    return (tower_xy[0] - distance * math.cos(yaw), tower_xy[1] - distance * math.sin(yaw), yaw)


def _box_size(view: WorldView, box: str) -> tuple[float, float, float]:
    seen = view.boxes.get(box)
    return tuple(seen.size) if seen is not None else DEFAULT_BOX_SIZE


def _widest(view: WorldView, boxes: list[str]) -> tuple[float, float, float]:
    sizes = [_box_size(view, b) for b in boxes]
    return max(sizes, key=lambda s: max(s[0], s[1]), default=DEFAULT_BOX_SIZE)


def _next_manipulation(plan_rest: list[GroundAction]) -> GroundAction | None:
    return next((a for a in plan_rest if a.name != "locomotion"), None)


def goto_target(
    to: str, view: WorldView, next_actions: list[GroundAction], standoff: Standoff
) -> Pose2D:
    """Where to walk for ``locomotion(_, to)``: the standoff pose at a stack, else the place."""
    if to not in view.locations:
        raise GroundingError(f"no perceived pose for location {to}")
    x, y, yaw = view.locations[to]
    if to not in view.state.towers:
        return (x, y, yaw)
    stack = list(view.state.towers[to])
    # The stack as seen, not the tower's spot on the map, is what the robot walks up to: a
    # box set down off its mark (by up to the Place tolerance and more) moves the standoff.
    standing = [view.boxes[b] for b in stack if b in view.boxes and b != view.state.holding]
    if standing:
        top = standing[-1]
        x, y, yaw = top.pos[0], top.pos[1], top.yaw
    footprints = tuple((b.pos[0], b.pos[1], b.yaw, b.size[0], b.size[1]) for b in standing)
    following = _next_manipulation(next_actions)
    placing = following is not None and following.args[-1] == to and following.args[0] not in stack
    if placing:
        stack.append(following.args[0])  # the box about to be set down there
    if view.state.holding and view.state.holding not in stack:
        stack.append(view.state.holding)
    # One box there (the one picked up, or the one set down): the hands work at the floor.
    floor = len(stack) == 1
    robot_xy = view.robot_pose[:2]
    widest = _widest(view, stack)
    others = _other_stacks(to, view)
    pose = standoff(
        (x, y), yaw, widest, robot_xy, floor=floor, placing=placing, stack=footprints, others=others
    )
    return tuple(pose)


def _other_stacks(to: str, view: WorldView) -> tuple[tuple[float, float, float], ...]:
    """A disc ``(x, y, radius)`` round each perceived stack other than the one at ``to``."""
    discs = []
    for location, stack in view.state.towers.items():
        seen = [view.boxes[b] for b in stack if b in view.boxes and b != view.state.holding]
        if location == to or not seen:
            continue
        cx = sum(b.pos[0] for b in seen) / len(seen)
        cy = sum(b.pos[1] for b in seen) / len(seen)
        radius = max(math.dist((cx, cy), b.pos[:2]) + 0.5 * math.hypot(*b.size[:2]) for b in seen)
        discs.append((cx, cy, radius))
    return tuple(discs)


def goto_anchor(to: str, view: WorldView) -> str | None:
    """The perceived box a walk to ``to`` is tied to: the top of the stack there (not held)."""
    stack = [b for b in view.state.towers.get(to, []) if b != view.state.holding]
    return stack[-1] if stack and stack[-1] in view.boxes else None


def _carry_extent(view: WorldView, box: str) -> tuple[float, float]:
    """(width between the hands, depth along the heading) of a held box."""
    size = _box_size(view, box)
    seen = view.boxes.get(box)
    relative = (seen.yaw - view.robot_pose[2]) if seen is not None else 0.0
    if abs(math.cos(relative)) >= abs(math.sin(relative)):
        return float(size[1]), float(size[0])
    return float(size[0]), float(size[1])


def ground(
    action: GroundAction,
    view: WorldView,
    next_actions: list[GroundAction] | None = None,
    standoff: Standoff = simple_standoff,
) -> SkillCall:
    """The skill call for ``action`` given what is perceived (see the module's table)."""
    next_actions = next_actions or []
    name, args = action.name, action.args
    if name == "locomotion":
        target = tuple(round(v, 4) for v in goto_target(args[1], view, next_actions, standoff))
        anchor = goto_anchor(args[1], view)
        held = view.state.holding
        if held is None:
            return SkillCall("goto", {"target": target, "anchor": anchor}, action)
        width, depth = _carry_extent(view, held)
        params = {"target": target, "anchor": anchor, "box": held}
        params |= {"box_width": width, "box_depth": depth}
        return SkillCall("goto_with_box", params, action)
    if name in ("pickup", "unstack"):
        if args[0] not in view.boxes:
            raise GroundingError(f"box {args[0]} has not been perceived")
        return SkillCall("pickup", {"box": args[0]}, action, grasps=args[0])
    if name == "putdown":
        loc = args[1]
        if loc not in view.locations:
            raise GroundingError(f"no perceived pose for location {loc}")
        location = tuple(round(v, 4) for v in view.locations[loc])
        return SkillCall(
            "place", {"box": args[0], "location": location, "onto": None}, action, releases=args[0]
        )
    if name == "stack":
        under = view.boxes.get(args[1])
        if under is None:
            raise GroundingError(f"box {args[1]} (to stack onto) has not been perceived")
        location = (round(under.pos[0], 4), round(under.pos[1], 4), round(under.yaw, 4))
        params = {"box": args[0], "location": location, "onto": args[1]}
        return SkillCall("place", params, action, releases=args[0])
    raise GroundingError(f"no skill grounds action {name!r}")


def physics_skills() -> SkillSet:
    """The skill library's GoTo, GoToWithBox, Pickup and Place (imported only when asked for)."""
    try:
        from skills.goto import GoTo, GoToParams, GoToWithBox, GoToWithBoxParams
        from skills.pickup import Pickup, PickupParams
        from skills.place import Place, PlaceParams
    except ImportError as error:
        raise SkillsUnavailableError(
            f"the physical skills are not available ({error}); "
            "use --world symbolic for a dry run without physics"
        ) from None
    return {
        "goto": SkillSpec(GoTo, GoToParams),
        "goto_with_box": SkillSpec(GoToWithBox, GoToWithBoxParams),
        "pickup": SkillSpec(Pickup, PickupParams),
        "place": SkillSpec(Place, PlaceParams),
    }


def physics_standoff() -> Standoff:
    """``skills.standoff.standoff_pose``, imported only when asked for."""
    try:
        from skills.standoff import standoff_pose
    except ImportError as error:
        raise SkillsUnavailableError(f"skills.standoff is not available ({error})") from None
    return standoff_pose
