"""Object-aware routes on the floor: waypoints that keep a clearance from every known stack.

Stacks are discs (:class:`~skills.base.Obstacle`) inflated by the robot's
footprint and a clearance.  A straight walk that crosses no inflated disc is the
route; otherwise it is the cheapest path through points on rings round the stacks,
where walking inside an inflated disc costs by how deep and how long, each leg
costs a turn, and no leg comes within :data:`HARD_GAP` of a stack.  Humanoid Hanoi's
towers stand 0.9 m apart and more, less than two inflated radii of a carrying robot:
the cost, not a hard rule, decides how close to pass there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from skills.base import Obstacle

Point = tuple[float, float]
ENDPOINT_SLACK = 0.02  # m a segment may pass nearer a stack than its end inside the disc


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


def route_blocking(
    start: Point, waypoints: Sequence[Point], obstacles: Sequence[Obstacle], inflation: float
) -> Obstacle | None:
    """The first obstacle, leg by leg, whose inflated disc the route crosses (see
    :func:`first_blocking`), if any."""
    points = [start, *waypoints]
    for a, b in zip(points, points[1:], strict=False):
        if (blocker := first_blocking(a, b, obstacles, inflation)) is not None:
            return blocker
    return None


def plan_route(
    start: Point, goal: Point, obstacles: Sequence[Obstacle], inflation: float
) -> list[Point]:
    """Waypoints after ``start`` ending at ``goal`` that keep clear of every stack.

    A straight walk that crosses no inflated disc is taken as it is.  Otherwise the
    route is the cheapest path through a graph of points on rings round the stacks
    (:func:`route_graph`): each leg costs its length, what it spends inside inflated
    discs (:data:`DEFICIT_WEIGHT`) and a turn (:data:`TURN_COST`).  Where the towers
    stand closer than two inflated radii no route can keep the full clearance, and the
    cheapest one keeps as much as there is (traced, Hanoi DR seed 1012: carrying, the
    inflated discs of all three towers overlapped, the recursive detours of the old
    planner went back and forth between them and a knee hit the middle stack's box)."""
    if not obstacles or first_blocking(start, goal, obstacles, inflation) is None:
        return [goal]
    nodes = route_graph(start, goal, obstacles, inflation)
    costs = leg_costs(nodes, obstacles, inflation, floor_gaps(start, goal, obstacles))
    path = cheapest_path(costs)
    if path is None:  # hemmed in everywhere: walk straight and let the skill fail with a reason
        return [goal]
    waypoints = [(float(nodes[i][0]), float(nodes[i][1])) for i in path[1:-1]]
    return [*waypoints, goal]


# Route graph: nodes on rings round each stack, at these gaps beyond the inflated radius
# (m; the negative ones for towers too close for the full clearance) and this many angles.
RING_GAPS = (-0.20, -0.10, 0.03, 0.12, 0.25)
RING_ANGLES = 24
# Cost per metre walked a whole inflation inside a disc, in metres.  Route bench, 100
# layouts x 1800 walks (carrying): 20 gave 141 detours over 1 m (the longest 5.0 m, traced
# in Hanoi DR seed 1014 as a timed-out walk), 5 gave 61 (2.1 m) and still no route within
# 0.20 m of a stack.
DEFICIT_WEIGHT = 5.0
TURN_COST = 1.0  # m-equivalent of each leg: the turn in place at its start (about 5 s)
HARD_GAP = 0.25  # m from a stack's disc the pelvis never comes (knees and feet reach 0.2 m)
HARD_GAP_SLACK = 0.02  # m nearer than a route end is to its own stack, allowed on the way


def route_graph(
    start: Point, goal: Point, obstacles: Sequence[Obstacle], inflation: float
) -> np.ndarray:
    """Node positions (n, 2): the start, the goal, then ring points round every stack."""
    angles = np.arange(RING_ANGLES) * (2 * math.pi / RING_ANGLES)
    unit = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    rings = [
        np.array([o.x, o.y]) + (o.radius + inflation + gap) * unit
        for o in obstacles
        for gap in RING_GAPS
        if o.radius + inflation + gap > 0.0
    ]
    return np.vstack([np.array([start, goal], float), *rings])


def floor_gaps(start: Point, goal: Point, obstacles: Sequence[Obstacle]) -> np.ndarray:
    """Per stack, the nearest its disc's edge may be: :data:`HARD_GAP`, or less for a stack a
    route end stands nearer (the one the robot leaves or walks up to)."""
    ends = np.array([start, goal], float)
    centres = np.array([[o.x, o.y] for o in obstacles])
    radii = np.array([o.radius for o in obstacles])
    end_gaps = np.linalg.norm(ends[:, None, :] - centres[None], axis=2) - radii
    return np.minimum(HARD_GAP, end_gaps.min(axis=0) - HARD_GAP_SLACK)


def leg_costs(
    nodes: np.ndarray, obstacles: Sequence[Obstacle], inflation: float, floors: np.ndarray
) -> np.ndarray:
    """(n, n) cost of walking straight between each pair of nodes; inf where a leg comes
    nearer a stack than its floor gap.  Exact for discs: nearest approach and the integral
    of the depth inside each inflated disc, in closed form."""
    centres = np.array([[o.x, o.y] for o in obstacles])
    radii = np.array([o.radius for o in obstacles])
    delta = nodes[None, :, :] - nodes[:, None, :]  # leg i -> j
    lengths = np.linalg.norm(delta, axis=2)
    unit = delta / np.maximum(lengths, 1e-9)[..., None]
    to_centre = centres[None, None, :, :] - nodes[:, None, None, :]  # (n, n, m, 2)
    along = np.einsum("ijmk,ijk->ijm", to_centre, unit)
    miss = np.abs(to_centre[..., 0] * unit[..., None, 1] - to_centre[..., 1] * unit[..., None, 0])
    # Nearest approach of each leg to each centre.
    nearest_along = np.clip(along, 0.0, lengths[..., None])
    nearest = np.hypot(miss, along - nearest_along)
    blocked = (nearest - radii < floors).any(axis=-1)
    # Depth inside the inflated disc, integrated along the leg: the leg runs from
    # s = -along to s = length - along about the foot of the perpendicular.
    reach = radii + inflation
    half_chord = np.sqrt(np.clip(reach**2 - miss**2, 0.0, None))
    lo = np.maximum(-along, -half_chord)
    hi = np.minimum(lengths[..., None] - along, half_chord)
    inside = np.clip(hi - lo, 0.0, None)
    depth = reach * inside - (_distance_integral(hi, miss) - _distance_integral(lo, miss))
    depth = np.where(inside > 0.0, depth, 0.0).sum(axis=-1)
    costs = lengths + DEFICIT_WEIGHT * depth / inflation + TURN_COST
    costs[blocked] = np.inf
    np.fill_diagonal(costs, np.inf)
    return costs


def _distance_integral(s: np.ndarray, miss: np.ndarray) -> np.ndarray:
    """An antiderivative of sqrt(miss² + s²) in s."""
    root = np.sqrt(miss**2 + s**2)
    return 0.5 * (s * root + miss**2 * np.arcsinh(s / np.maximum(miss, 1e-9)))


def cheapest_path(costs: np.ndarray, source: int = 0, target: int = 1) -> list[int] | None:
    """Node indices of the cheapest path from ``source`` to ``target`` (Dijkstra), or None."""
    finite = np.where(np.isfinite(costs), costs, 0.0)
    _, previous = dijkstra(csr_matrix(finite), indices=source, return_predecessors=True)
    if previous[target] < 0:
        return None
    path = [target]
    while path[-1] != source:
        path.append(int(previous[path[-1]]))
    return path[::-1]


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
        if along <= 1e-9 or miss2 >= reach * reach:  # (a sideways step's along is ~1e-17)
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
    turn_inflation: float | None = None,
) -> tuple[float, float]:
    """The way out of the ``leaving`` stacks' discs inflated by ``inflation``: (angle
    relative to the heading, distance) that leaves them while keeping ``keep`` from every
    other stack.

    Backwards ways out come first (the most preferred of the shortest, within 5 cm).  When
    none is clear and ``turn_inflation`` is given, the way out is only as far as a turn in
    place needs (discs inflated by ``turn_inflation``), in any direction: beyond that the
    route planner takes the robot on.  Otherwise the longest clear step."""
    x, y, yaw = pose
    # Free travel counts the stacks being left too: a way out that approaches one of them
    # (backing at an angle towards a stack behind that is also being left) is no way out.
    everything = list({id(o): o for o in [*obstacles, *leaving]}.values())

    def ways_out(angles: Sequence[float], grow: float) -> list[tuple[float, float, float]]:
        options = []
        for rel in angles:
            angle = yaw + rel
            needed = max(
                (exit_distance((x, y), angle, o, o.radius + grow) for o in leaving),
                default=0.0,
            )
            options.append((rel, needed, free_travel((x, y), angle, everything, keep, needed)))
        return options

    def preferred_clear(options: list[tuple[float, float, float]]) -> tuple[float, float] | None:
        clear = [(rel, needed) for rel, needed, free in options if free >= needed - 1e-9]
        if not clear:
            return None
        shortest = min(needed for _, needed in clear)
        return next((rel, needed) for rel, needed in clear if needed <= shortest + 0.05)

    backwards = [rel for rel in ESCAPE_ANGLES if abs(rel) > 0.5 * math.pi + 1e-9]
    options = ways_out(ESCAPE_ANGLES, inflation)
    chosen = preferred_clear([o for o in options if o[0] in backwards])
    if chosen is None and turn_inflation is not None:
        chosen = preferred_clear(ways_out(ESCAPE_ANGLES, min(turn_inflation, inflation)))
    if chosen is None:
        chosen = preferred_clear(options)
    if chosen is not None:
        return chosen
    rel, _, free = max(options, key=lambda option: option[2])
    return rel, free
