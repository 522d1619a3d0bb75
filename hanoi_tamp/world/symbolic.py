"""The planner's symbolic state read off a percept: which box stands where, on what.

Rules (:func:`symbolic_state_from_percept`):

* A box belongs to the nearest tower whose xy lies within ``tower_radius`` of the box centre.
  In a tower, the box on the floor closest to the tower point is the bottom; then, by height,
  each box whose bottom face is within ``support_tol`` of the top face of the stack so far
  goes on top.  Heights use the box's world-z extent, so a box lying on its side still fits.
* Every other box is *loose*.  A loose box on the floor (bottom face within ``support_tol`` of
  z = 0) becomes a pseudo-tower ``spot-<box>`` the planner can pick it up from; a loose box
  resting on the top of such a spot (xy within ``tower_radius``) stacks there.  A loose box
  that rests on nothing (falling, wedged, far above a stack) is *unplaced*.
* ``support_tol`` (8 cm, a quarter of a box's height) is wide because tag noise at 2.5-4 m
  reaches 1.5-2 cm per axis on each of two boxes; 5 cm rejected ~3 % of sound stacks at 2.5 m.
* The held box (the executor knows what it grasped) is never in a tower.
* Boxes never seen are *unseen*.  Unseen and unplaced boxes are left out of the state only
  when the caller allows it; otherwise :class:`PerceptionError` is raised.
* ``boxes`` is ordered by footprint (the larger of the x/y edges), smallest first; footprints
  within ``size_tie_tol`` count as equal and the name decides (natural order, b2 < b10), so
  millimetre size noise cannot reorder the benchmark's ``b1..bN``.
* ``robot_at`` is the nearest tower or spot within ``robot_at_radius`` of the believed base,
  else ``"origin"`` (then the only entry of ``other_locations``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import cmp_to_key

import numpy as np

from hanoi_tamp.errors import HanoiTampError
from hanoi_tamp.planning.state import ROBOT_START, SymbolicState
from hanoi_tamp.world.perception import (
    BoxBelief,
    Percept,
    footprint_yaw,
    quat_to_mat,
)

SPOT_PREFIX = "spot-"


class PerceptionError(HanoiTampError):
    """What is perceived does not make a complete symbolic state (boxes unseen or unplaced)."""


@dataclass
class PerceivedState:
    """A symbolic state plus what perception could not place in it.

    ``spots`` gives the believed ``(x, y, yaw)`` of the bottom box of every ``spot-`` location,
    for the executor to walk to.
    """

    state: SymbolicState
    unseen: list[str] = field(default_factory=list)
    unplaced: list[str] = field(default_factory=list)
    spots: dict[str, tuple[float, float, float]] = field(default_factory=dict)


def natural_key(name: str) -> list:
    """Sort key that orders ``b2`` before ``b10``."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", name)]


def _z_extent(box: BoxBelief) -> tuple[float, float]:
    """Bottom and top of the box's world-aligned bounding box."""
    half = 0.5 * float(np.abs(quat_to_mat(box.quat)[2]) @ box.size)
    return float(box.pos[2]) - half, float(box.pos[2]) + half


def _size_order(boxes: list[BoxBelief], tie_tol: float) -> list[str]:
    def footprint(box: BoxBelief) -> float:
        return float(max(box.size[0], box.size[1]))

    def compare(a: BoxBelief, b: BoxBelief) -> int:
        diff = footprint(a) - footprint(b)
        if abs(diff) > tie_tol:
            return -1 if diff < 0 else 1
        ka, kb = natural_key(a.name), natural_key(b.name)
        return (ka > kb) - (ka < kb)

    ordered = sorted(boxes, key=lambda b: (footprint(b), natural_key(b.name)))
    return [b.name for b in sorted(ordered, key=cmp_to_key(compare))]


def symbolic_state_from_percept(
    percept: Percept,
    holding: str | None = None,
    tower_radius: float = 0.30,
    robot_at_radius: float = 1.2,
    allow_unseen: bool = False,
    *,
    allow_unplaced: bool = False,
    support_tol: float = 0.08,
    size_tie_tol: float = 0.01,
    stacked_radius: float = 0.45,
) -> PerceivedState:
    """The symbolic state the planner starts from, given what the robot believes.

    ``holding`` names the box in the robot's hands (excluded from every tower).  Raises
    :class:`PerceptionError` for unseen boxes unless ``allow_unseen``, and for unplaced ones
    unless ``allow_unplaced``; allowed ones are left out of the state and listed.  A box
    beyond ``tower_radius`` of a tower whose bottom is level with the top of the tower's
    stack, within ``stacked_radius`` of its top box, rests on it: remembered from afar
    through a drifted heading, a box is off by more than a tower's radius (traced, Hanoi
    seed 1013: 0.1 rad of heading error put a stack's middle box, seen 2.4 m away, 0.33 m
    off its tower; the episode, all seven moves made, ended there as unplaced).
    """
    known = list(dict.fromkeys([*percept.known_boxes, *percept.boxes]))
    if holding is not None and holding not in known:
        known.append(holding)
    unseen = sorted((b for b in known if b not in percept.boxes), key=natural_key)
    if unseen and not allow_unseen:
        raise PerceptionError(
            f"boxes {unseen} have never been seen; look toward them and perceive again, "
            "or pass allow_unseen=True to plan without them"
        )
    held = holding if holding in percept.boxes else None
    free = {n: b for n, b in percept.boxes.items() if n != held}
    extent = {n: _z_extent(b) for n, b in free.items()}

    tower_names = sorted(percept.towers, key=natural_key)
    tower_xy = {t: np.array([percept.towers[t].x, percept.towers[t].y]) for t in tower_names}

    def xy_distance(box: str, xy: np.ndarray) -> float:
        return float(np.linalg.norm(free[box].pos[:2] - xy))

    candidates: dict[str, list[str]] = {t: [] for t in tower_names}
    loose: list[str] = []
    for name in sorted(free, key=natural_key):
        dist = {t: xy_distance(name, xy) for t, xy in tower_xy.items()}
        nearest = min(dist, key=dist.__getitem__, default=None)
        if nearest is not None and dist[nearest] <= tower_radius:
            candidates[nearest].append(name)
        else:
            loose.append(name)

    towers: dict[str, list[str]] = {t: [] for t in tower_names}
    for tower, names in candidates.items():
        on_floor = [n for n in names if extent[n][0] <= support_tol]
        stack: list[str] = []
        top = 0.0
        if on_floor:
            bottom = min(on_floor, key=lambda n: (xy_distance(n, tower_xy[tower]), natural_key(n)))
            stack.append(bottom)
            top = extent[bottom][1]
            loose.extend(n for n in on_floor if n != bottom)
        for name in sorted((n for n in names if n not in on_floor), key=lambda n: extent[n][0]):
            if stack and abs(extent[name][0] - top) <= support_tol:
                stack.append(name)
                top = extent[name][1]
            else:
                loose.append(name)
        towers[tower] = stack

    spot_stacks: dict[str, list[str]] = {}
    unplaced: list[str] = []
    for name in sorted(loose, key=lambda n: (extent[n][0], natural_key(n))):
        if extent[name][0] <= support_tol:
            spot_stacks[SPOT_PREFIX + name] = [name]
            continue
        resting = [
            spot
            for spot, stack in spot_stacks.items()
            if xy_distance(name, free[stack[-1]].pos[:2]) <= tower_radius
            and abs(extent[name][0] - extent[stack[-1]][1]) <= support_tol
        ]
        on_tower = [
            tower
            for tower, stack in towers.items()
            if stack
            and xy_distance(name, free[stack[-1]].pos[:2]) <= stacked_radius
            and abs(extent[name][0] - extent[stack[-1]][1]) <= support_tol
        ]
        if resting:
            spot = min(resting, key=lambda s: xy_distance(name, free[spot_stacks[s][-1]].pos[:2]))
            spot_stacks[spot].append(name)
        elif on_tower:
            tower = min(on_tower, key=lambda t: xy_distance(name, free[towers[t][-1]].pos[:2]))
            towers[tower].append(name)
        else:
            unplaced.append(name)
    unplaced.sort(key=natural_key)
    if unplaced and not allow_unplaced:
        raise PerceptionError(
            f"boxes {unplaced} rest neither on the floor nor on a stack (falling or wedged?); "
            "perceive again once they settle, or pass allow_unplaced=True"
        )

    spots: dict[str, tuple[float, float, float]] = {}
    for spot in sorted(spot_stacks, key=natural_key):
        towers[spot] = spot_stacks[spot]
        base_box = free[spot_stacks[spot][0]]
        spots[spot] = (float(base_box.pos[0]), float(base_box.pos[1]), footprint_yaw(base_box.quat))

    location_xy = dict(tower_xy)
    location_xy.update({s: np.array(p[:2]) for s, p in spots.items()})
    base_xy = np.asarray(percept.base_pos[:2], dtype=float)
    robot_dist = {loc: float(np.linalg.norm(xy - base_xy)) for loc, xy in location_xy.items()}
    robot_at = min(robot_dist, key=robot_dist.__getitem__, default=None)
    if robot_at is None or robot_dist[robot_at] > robot_at_radius:
        robot_at = ROBOT_START

    placed = [percept.boxes[n] for stack in towers.values() for n in stack]
    if held is not None:
        placed.append(percept.boxes[held])
    state = SymbolicState(
        boxes=_size_order(placed, size_tie_tol),
        towers=towers,
        robot_at=robot_at,
        holding=held,
        other_locations=[ROBOT_START] if robot_at == ROBOT_START else [],
    )
    return PerceivedState(state=state, unseen=unseen, unplaced=unplaced, spots=spots)
