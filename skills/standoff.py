"""Where the robot stands to pick or place at a tower: shared by the skills and the executor.

The robot faces one of the four side faces of the stack (the one whose
normal points closest to the robot), its pelvis ``standoff_distance`` from the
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
APPROACH_RUN = 0.45  # m of straight walk onto the standoff, facing the stack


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
    return min(max(box_depth / 2 + body.toe_reach + clearance, low), high)


def stack_depth(
    obs: Observation, xy: tuple[float, float], exclude: str | None = None, radius: float = 0.2
) -> float:
    """Depth along the robot's heading of the deepest perceived box standing at ``xy``.

    The stack's widest box, not the one handled, decides how close the knees may come:
    a box's footprint, turned by its yaw relative to the heading, projected onto the heading.
    ``exclude`` is the box being handled (or held); 0.0 when no other box is there.
    """
    depth = 0.0
    for name, box in obs.boxes.items():
        if name == exclude or math.dist(box.pos[:2], xy) > radius:
            continue
        rel = box.yaw - obs.base_pose[2]
        depth = max(depth, abs(math.cos(rel)) * box.size[0] + abs(math.sin(rel)) * box.size[1])
    return float(depth)


def approach_yaw(
    tower_xy: tuple[float, float], tower_yaw: float, robot_xy: tuple[float, float]
) -> float:
    """Heading that faces the stack square-on from the side nearest the robot."""
    bearing = math.atan2(tower_xy[1] - robot_xy[1], tower_xy[0] - robot_xy[0])
    faces = [wrap_angle(tower_yaw + k * math.pi / 2) for k in range(4)]
    return min(faces, key=lambda face: abs(wrap_angle(face - bearing)))


def standoff_pose(
    tower_xy: tuple[float, float],
    tower_yaw: float,
    box_size: float | tuple[float, float, float],
    robot_xy: tuple[float, float],
    body: BodyGeometry = G1_BODY,
    floor: bool = False,
    placing: bool = False,
) -> tuple[float, float, float]:
    """Where to stand (x, y, yaw) to pick from or place on the stack at ``tower_xy``.

    ``box_size`` is the widest box of the stack (its depth towards the robot is
    what matters; a scalar means a cube), ``tower_yaw`` the stack's (or box's)
    yaw, ``robot_xy`` where the robot is now (it approaches from that side);
    ``floor``: the box to pick or place is on the floor (to pick it, the robot stops
    :data:`FLOOR_ARRIVAL_MARGIN` short); ``placing``: it is set down.

    Example::

        standoff_pose((2.0, 0.0), 0.0, 0.35, robot_xy=(0.0, 0.0))
        # (1.635, 0.0, 0.0): 0.365 m in front of the stack, facing it
    """
    yaw = approach_yaw(tower_xy, tower_yaw, robot_xy)
    depth = box_size if isinstance(box_size, int | float) else max(box_size[0], box_size[1])
    distance = standoff_distance(float(depth), body, floor, placing)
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
