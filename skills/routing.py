"""Object-aware routes on the floor: waypoints that keep a clearance from every known stack.

Stacks are discs (:class:`~skills.base.Obstacle`) inflated by the robot's
footprint and a clearance.  A straight segment that crosses an inflated disc
gets a detour waypoint beside the disc, on the side the segment passes; this is
repeated on the new segments up to a small depth.  The towers of Humanoid Hanoi
stand at least 0.9 m apart, so one or two detours are all a route ever needs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from skills.base import Obstacle

Point = tuple[float, float]
DETOUR_MARGIN = 0.10  # m beyond the inflated radius, so the detour point itself is clear
ENDPOINT_SLACK = 0.02  # m a segment may pass nearer a stack than its end inside the disc
DETOUR_RINGS = 4  # rings of candidate detour points around a blocking stack
DETOUR_RING_STEP = 0.15  # m between them
MAX_DEPTH = 3


def segment_distance(a: Point, b: Point, c: Point) -> tuple[float, np.ndarray]:
    """Distance from ``c`` to the segment ``a``-``b`` and the closest point on it."""
    a_, b_, c_ = np.asarray(a, float), np.asarray(b, float), np.asarray(c, float)
    ab = b_ - a_
    length2 = float(ab @ ab)
    t = 0.0 if length2 < 1e-12 else float(np.clip((c_ - a_) @ ab / length2, 0.0, 1.0))
    closest = a_ + t * ab
    return float(np.linalg.norm(c_ - closest)), closest


def first_blocking(
    a: Point, b: Point, obstacles: Sequence[Obstacle], inflation: float
) -> Obstacle | None:
    """The obstacle nearest ``a`` whose inflated disc the segment crosses, if any.

    A disc that holds an end of the segment is being left (or approached): it blocks
    only if the segment passes nearer its centre than that end is (traced, Hanoi: two
    towers 0.96 m apart, the standoff at one inside the other's disc, and the straight
    walk to it went through the other stack)."""

    def blocks(o: Obstacle) -> bool:
        reach = o.radius + inflation
        centre = (o.x, o.y)
        nearest, _ = segment_distance(a, b, centre)
        if nearest >= reach:
            return False
        inside = [math.dist(end, centre) for end in (a, b) if math.dist(end, centre) <= reach]
        return not inside or nearest < min(inside) - ENDPOINT_SLACK

    return min(
        (o for o in obstacles if blocks(o)), key=lambda o: math.dist(a, (o.x, o.y)), default=None
    )


def plan_route(
    start: Point, goal: Point, obstacles: Sequence[Obstacle], inflation: float, depth: int = 0
) -> list[Point]:
    """Waypoints after ``start`` ending at ``goal`` that clear every inflated disc."""
    blocker = first_blocking(start, goal, obstacles, inflation)
    if blocker is None or depth >= MAX_DEPTH:
        return [goal]
    via = detour(start, goal, blocker, obstacles, inflation)
    return plan_route(start, via, obstacles, inflation, depth + 1) + plan_route(
        via, goal, obstacles, inflation, depth + 1
    )


def detour(
    start: Point, goal: Point, blocker: Obstacle, obstacles: Sequence[Obstacle], inflation: float
) -> Point:
    """The shortest way point around ``blocker`` from which both legs are clear.

    Candidates lie on rings around the blocker, every 10°; a start just outside the
    inflated disc needs a point well beyond it (a chord between two points on the disc's
    rim cuts through it: traced, Hanoi, a G1 0.72 m from a stack walked into it)."""
    for ring in range(DETOUR_RINGS):
        radius = blocker.radius + inflation + DETOUR_MARGIN + ring * DETOUR_RING_STEP
        ring_points = [
            (
                blocker.x + radius * math.cos(k * math.pi / 18),
                blocker.y + radius * math.sin(k * math.pi / 18),
            )
            for k in range(36)
        ]
        clear = [
            via
            for via in ring_points
            if not first_blocking(start, via, obstacles, inflation)
            and not first_blocking(via, goal, obstacles, inflation)
        ]
        if clear:
            return min(clear, key=lambda via: math.dist(start, via) + math.dist(via, goal))
    # Nothing clear (stacks packed close): pass the blocker on the side the segment is on.
    centre = np.array([blocker.x, blocker.y])
    _, closest = segment_distance(start, goal, (blocker.x, blocker.y))
    away = closest - centre
    if np.linalg.norm(away) < 1e-6:  # the segment runs through the centre: pass on its left
        direction = np.asarray(goal, float) - np.asarray(start, float)
        away = np.array([-direction[1], direction[0]])
    away /= np.linalg.norm(away)
    point = centre + away * (blocker.radius + inflation + DETOUR_MARGIN)
    return (float(point[0]), float(point[1]))


def route_clearance(
    start: Point, waypoints: Sequence[Point], obstacles: Sequence[Obstacle]
) -> float:
    """Smallest gap (m) between the route's segments and any obstacle disc's edge."""
    points = [start, *waypoints]
    gaps = [
        segment_distance(a, b, (o.x, o.y))[0] - o.radius
        for a, b in zip(points, points[1:])
        for o in obstacles
    ]
    return min(gaps, default=math.inf)


def _ray_to_disc(start: Point, direction: float, obstacle: Obstacle) -> tuple[float, float]:
    """Along a ray from ``start`` at the world angle ``direction``: how far ahead the
    obstacle's centre lies, and the squared distance by which the ray misses it."""
    to_centre = np.array([obstacle.x - start[0], obstacle.y - start[1]])
    along = float(to_centre @ np.array([math.cos(direction), math.sin(direction)]))
    return along, float(to_centre @ to_centre) - along * along


def free_travel(
    start: Point, direction: float, obstacles: Sequence[Obstacle], keep: float, limit: float
) -> float:
    """How far (m, at most ``limit``) the robot can move from ``start`` along the world
    angle ``direction`` before coming within ``keep`` of an obstacle disc's edge.

    Discs the motion does not approach are ignored; one already closer than ``keep``
    that the motion approaches allows no travel at all."""
    free = limit
    for o in obstacles:
        along, miss2 = _ray_to_disc(start, direction, o)
        reach = o.radius + keep
        if along <= 0.0 or miss2 >= reach * reach:
            continue
        free = min(free, max(0.0, along - math.sqrt(reach * reach - miss2)))
    return free


def exit_distance(start: Point, direction: float, obstacle: Obstacle, radius: float) -> float:
    """How far along the world angle ``direction`` ``start`` is from leaving the disc of
    ``radius`` about ``obstacle`` (0 if outside it)."""
    if math.dist(start, (obstacle.x, obstacle.y)) >= radius:
        return 0.0
    along, miss2 = _ray_to_disc(start, direction, obstacle)
    return along + math.sqrt(radius * radius - miss2)


# Directions to step out of a stack's disc in, relative to the heading, most preferred
# first: straight back, then back at an angle, then sideways (no turning near a stack).
ESCAPE_ANGLES = (math.pi, 0.75 * math.pi, -0.75 * math.pi, 0.5 * math.pi, -0.5 * math.pi)


def escape(
    pose: tuple[float, float, float],
    leaving: Sequence[Obstacle],
    obstacles: Sequence[Obstacle],
    inflation: float,
    keep: float,
) -> tuple[float, float]:
    """The way out of the ``leaving`` stacks' discs inflated by ``inflation``: (angle
    relative to the heading, distance) that leaves them while keeping ``keep`` from every
    other stack; the most preferred of the shortest ways out (within 5 cm), else the
    longest clear step."""
    x, y, yaw = pose
    others = [o for o in obstacles if o not in leaving]
    options = []
    for rel in ESCAPE_ANGLES:
        angle = yaw + rel
        needed = max(
            (exit_distance((x, y), angle, o, o.radius + inflation) for o in leaving),
            default=0.0,
        )
        options.append((rel, needed, free_travel((x, y), angle, others, keep, needed)))
    clear = [(rel, needed) for rel, needed, free in options if free >= needed - 1e-9]
    if clear:
        shortest = min(needed for _, needed in clear)
        return next((rel, needed) for rel, needed in clear if needed <= shortest + 0.05)
    rel, _, free = max(options, key=lambda option: option[2])
    return rel, free
