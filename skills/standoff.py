"""Where the robot stands to pick or place at a tower: shared by the skills and the executor.

The robot faces one of the four side faces of the stack (the one whose
normal points closest to the robot, unless another stack crowds its
standoff), its pelvis ``standoff_distance`` from the
stack's centre: the toes stay ``TOE_CLEARANCE`` short of the widest box, and
the hands reach the box's centre line from there.  A box on the floor is
reached with a hip hinge that moves the pelvis back behind the feet, so
there the toes come closer (``FLOOR_TOE_CLEARANCE``).
"""

from __future__ import annotations

import math

from skills.base import Observation, wrap_angle
from skills.body import G1_BODY, BodyGeometry

TOE_CLEARANCE = (
    0.08  # m between the toes and the stack's nearest face (fine steps overshoot a few cm)
)
FLOOR_TOE_CLEARANCE = 0.05  # m, for a floor box (the hinge leaves the knees behind the toes)
# m, for setting a box down on the floor: a held box comes down in front of the thighs
# while the hips bend, and at 0.05 m it caught them and pushed the G1 over forwards
PLACE_FLOOR_TOE_CLEARANCE = 0.12
# m further back the walk to a floor box ends than Pickup stands: Pickup steps in the
# rest with the box in close view.  Walking straight to the pickup standoff, the fine
# steps at its end pushed the box in 6 of 6 traced Hanoi falls (0.5-5 cm, 2-16°): the
# toes are 5 cm from it there, within the arrival tolerance and the far view's error
FLOOR_ARRIVAL_MARGIN = 0.07
PLACE_REACH_MARGIN = 0.02  # m a floor standoff for placing stays short of the hinge's reach
APPROACH_RUN = 0.45  # m of straight walk onto the standoff, facing the stack
# m from a standoff's pelvis to another stack's disc below which that face is crowded:
# the robot's footprint (0.30 m) and GoTo's clearance (0.15 m) from stacks
CROWDED_GAP = 0.45

Disc = tuple[float, float, float]
"""Another stack seen from above: centre x, y and radius (m)."""


def standoff_distance(
    box_depth: float, body: BodyGeometry = G1_BODY, floor: bool = False, placing: bool = False
) -> float:
    """Pelvis-to-stack-centre distance for a stack whose widest box is ``box_depth`` deep;
    ``floor``: the hands work at the floor (the stack is one box or none); ``placing``: to
    set a box down there (on the floor the box needs more room than the knees)."""
    low, high = body.hand_forward
    if floor:
        clearance = PLACE_FLOOR_TOE_CLEARANCE if placing else FLOOR_TOE_CLEARANCE
    else:
        clearance = TOE_CLEARANCE
    if floor and placing:
        # Set down from the hinge, which reaches further: the largest boxes get their full
        # clearance too (capped at 0.40 m, the large box's face was 10 cm from the toes,
        # less after a short arrival, and it came down on the knees: Hanoi DR seeds 2039
        # and 2057 at 15339b1)
        high = max(high, body.hinge_reach - body.hinge_shift - PLACE_REACH_MARGIN)
    return min(max(box_depth / 2 + body.toe_reach + clearance, low), high)


Footprint = tuple[float, float, float, float, float]
"""A box standing in a stack, seen from above: centre x, y (m), yaw (rad), edges x, y (m)."""


def stack_extent(footprints, xy: tuple[float, float], heading: float) -> float:
    """Depth of the box centred at ``xy`` whose near face is the stack's nearest face.

    Approached along ``heading``, each footprint is projected onto it (turned boxes reach
    further), and one standing off-centre towards the robot counts as that much deeper on
    each side: the knees must clear the face that sticks out, not the one the hands hold
    (traced, Hanoi seed 1015: a bottom box set down 12 cm short of its tower put the walk's
    target, taken from the tower, with the toes at its face; a knee hit it and the G1 fell).
    0.0 when there are no footprints.
    """
    c, s = math.cos(heading), math.sin(heading)
    depth = 0.0
    for x, y, yaw, size_x, size_y in footprints:
        rel = yaw - heading
        projected = abs(math.cos(rel)) * size_x + abs(math.sin(rel)) * size_y
        ahead = c * (x - xy[0]) + s * (y - xy[1])  # how far beyond xy the box's centre is
        depth = max(depth, projected - 2.0 * ahead)
    return float(depth)


def stack_depth(
    obs: Observation, xy: tuple[float, float], exclude: str | None = None, radius: float = 0.2
) -> float:
    """:func:`stack_extent` along the robot's heading of the perceived boxes standing at ``xy``.

    The stack's widest (or most protruding) box, not the one handled, decides how close
    the knees may come.  ``exclude`` is the box being handled (or held); 0.0 when no other
    box is there.
    """
    footprints = [
        (box.pos[0], box.pos[1], box.yaw, box.size[0], box.size[1])
        for name, box in obs.boxes.items()
        if name != exclude and math.dist(box.pos[:2], xy) <= radius
    ]
    return stack_extent(footprints, xy, obs.base_pose[2])


def approach_yaw(
    tower_xy: tuple[float, float],
    tower_yaw: float,
    robot_xy: tuple[float, float],
    others: tuple[Disc, ...] = (),
    distance: float = 0.45,
) -> float:
    """Heading that faces the stack square-on from the side nearest the robot, among the
    faces whose standoff (``distance`` from the stack) is not crowded by another stack.

    ``others`` are the other stacks' discs.  A face whose standoff comes within
    :data:`CROWDED_GAP` of one is taken only when every face is crowded (then the one
    with the most room).  Traced, Hanoi seed 1012 (nominal and DR, at b087536 and
    9bb38ef): towers 0.94 m apart, the faces nearest the robot put both standoffs in the
    gap between them, 0.34 m from the other stack's disc; turning there, a wrist hit the
    other stack and the G1 fell.
    """
    bearing = math.atan2(tower_xy[1] - robot_xy[1], tower_xy[0] - robot_xy[0])
    faces = [wrap_angle(tower_yaw + k * math.pi / 2) for k in range(4)]

    def room(face: float) -> float:
        x = tower_xy[0] - distance * math.cos(face)
        y = tower_xy[1] - distance * math.sin(face)
        return min((math.dist((x, y), (ox, oy)) - r for ox, oy, r in others), default=math.inf)

    roomy = [face for face in faces if room(face) >= CROWDED_GAP]
    if not roomy:
        return max(faces, key=room)
    return min(roomy, key=lambda face: abs(wrap_angle(face - bearing)))


def standoff_pose(
    tower_xy: tuple[float, float],
    tower_yaw: float,
    box_size: float | tuple[float, float, float],
    robot_xy: tuple[float, float],
    body: BodyGeometry = G1_BODY,
    floor: bool = False,
    placing: bool = False,
    stack: tuple[Footprint, ...] = (),
    others: tuple[Disc, ...] = (),
) -> tuple[float, float, float]:
    """Where to stand (x, y, yaw) to pick from or place on the stack at ``tower_xy``.

    ``box_size`` is the widest box of the stack (its depth towards the robot is
    what matters; a scalar means a cube), ``tower_yaw`` the stack's (or box's)
    yaw, ``robot_xy`` where the robot is now (it approaches from that side);
    ``floor``: the box to pick or place is on the floor (to pick it, the robot stops
    :data:`FLOOR_ARRIVAL_MARGIN` short); ``placing``: it is set down; ``stack``: the
    boxes standing there as perceived, so one that sticks out towards the robot is
    kept clear of (:func:`stack_extent`); ``others``: the other stacks, whose room decides
    which face to stand at (:func:`approach_yaw`).

    Example::

        standoff_pose((2.0, 0.0), 0.0, 0.35, robot_xy=(0.0, 0.0))
        # (1.635, 0.0, 0.0): 0.365 m in front of the stack, facing it
    """
    depth = box_size if isinstance(box_size, int | float) else max(box_size[0], box_size[1])
    rough = standoff_distance(float(depth), body, floor, placing)
    yaw = approach_yaw(tower_xy, tower_yaw, robot_xy, others, rough)
    depth = max(float(depth), stack_extent(stack, tower_xy, yaw))
    distance = standoff_distance(depth, body, floor, placing)
    if floor and not placing:
        distance += FLOOR_ARRIVAL_MARGIN
    return (
        tower_xy[0] - distance * math.cos(yaw),
        tower_xy[1] - distance * math.sin(yaw),
        yaw,
    )


def approach_point(pose: tuple[float, float, float], run: float = APPROACH_RUN):
    """The point ``run`` behind a standoff pose, from which the robot walks straight in."""
    x, y, yaw = pose
    return (x - run * math.cos(yaw), y - run * math.sin(yaw))
