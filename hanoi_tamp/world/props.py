"""Props and open-floor instances for controller demos and benchmarks (not the Hanoi task).

:func:`pedestal_with_box_hook` adds a box resting on a pedestal, to be
squeezed and lifted without a floor pickup; :func:`far_towers_instance` moves
an instance's towers and boxes far away so the robot has open floor to walk on.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
from pydantic import ValidationError

from hanoi_tamp.config_files import describe_validation_error
from hanoi_tamp.errors import BadInputError
from hanoi_tamp.robots import DEFAULT_ROBOT, RobotSpec, load_robot
from hanoi_tamp.world.instance import BoxSpec, HanoiInstance, sample_instance
from hanoi_tamp.world.scene import STACK_GAP, _add_box, robot_body_and_joint_names

CARRY_BOX = "carry_box"
PEDESTAL = "carry_pedestal"
FAR_RADIUS = 40.0  # m; towers this far out leave a ~70 m wide empty floor around the start
PEDESTAL_FOOTPRINT = (0.20, 0.24)  # m; smaller than the box, so knees and shins stay clear


def pedestal_with_box_hook(
    x: float,
    y: float,
    top_height: float,
    box_size: tuple[float, float, float] = (0.35, 0.35, 0.35),
    box_mass: float = 3.0,
    friction: float = 0.6,
    yaw: float = 0.0,
) -> Callable[[mujoco.MjSpec], None]:
    """A scene hook adding a static pedestal at (x, y) and a free box ``carry_box`` on it.

    The pedestal is a box geom fixed to the world with its top at
    ``top_height``; the box, like the Hanoi boxes, has ``box_mass`` in total
    including a 0.3 kg point mass at its bottom-face centre, and condim 6.

    Example::

        hook = pedestal_with_box_hook(0.32, 0.0, top_height=0.605)
        backend = MujocoBackend(instance, spec_hook=hook)
    """
    if not top_height > 0:
        raise BadInputError(f"pedestal top_height must be > 0 m, got {top_height}")
    # BoxSpec checks the size, mass (>= the point mass) and friction, with clear messages.
    try:
        box = BoxSpec(
            name=CARRY_BOX, size=box_size, mass=box_mass, friction=friction, category="carry"
        )
    except ValidationError as error:
        raise BadInputError(f"carry box: {describe_validation_error(error)}") from None

    def hook(spec: mujoco.MjSpec) -> None:
        quat = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        pedestal = spec.worldbody.add_body(name=PEDESTAL, pos=[x, y, top_height / 2], quat=quat)
        pedestal.add_geom(
            name=PEDESTAL,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[PEDESTAL_FOOTPRINT[0] / 2, PEDESTAL_FOOTPRINT[1] / 2, top_height / 2],
            rgba=[0.55, 0.55, 0.58, 1],
        )
        centre = np.array([x, y, top_height + box.size[2] / 2 + STACK_GAP])
        _add_box(spec, box, centre, yaw, [0.85, 0.60, 0.20, 1])

    return hook


def pedestal_hook(
    x: float, y: float, top_height: float, footprint: tuple[float, float] = (0.30, 0.30)
) -> Callable[[mujoco.MjSpec], None]:
    """A scene hook adding a static pedestal (a table to place boxes on) at (x, y)."""
    if not top_height > 0:
        raise BadInputError(f"pedestal top_height must be > 0 m, got {top_height}")

    def hook(spec: mujoco.MjSpec) -> None:
        body = spec.worldbody.add_body(name=PEDESTAL, pos=[x, y, top_height / 2])
        body.add_geom(
            name=PEDESTAL,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[footprint[0] / 2, footprint[1] / 2, top_height / 2],
            rgba=[0.55, 0.55, 0.58, 1],
        )

    return hook


_NAMES: dict[str, tuple[list[str], list[str]]] = {}


def _randomized_names(robot: RobotSpec) -> tuple[list[str], list[str]]:
    # Compiling the MJCF for its names costs ~0.1 s; benchmarks sample many instances.
    key = str(robot.mjcf_path())
    if key not in _NAMES:
        _NAMES[key] = robot_body_and_joint_names(robot)
    return _NAMES[key]


def far_towers_instance(
    seed: int, dr: bool = False, robot: RobotSpec | str = DEFAULT_ROBOT, radius=FAR_RADIUS
) -> HanoiInstance:
    """The instance :func:`sample_instance` draws for ``seed``, towers and boxes ``radius`` away.

    Dynamics randomization (with ``dr``) is drawn exactly as for the Hanoi
    task, so the same seed gives the same robot dynamics in both.
    """
    spec = robot if isinstance(robot, RobotSpec) else load_robot(robot)
    bodies, joints = _randomized_names(spec) if dr else ((), ())
    sampled = sample_instance(seed, robot=spec.name, dr=dr, body_names=bodies, joint_names=joints)
    scale = radius / sampled.radius
    towers = [t.model_copy(update={"x": t.x * scale, "y": t.y * scale}) for t in sampled.towers]
    return sampled.model_copy(update={"radius": radius, "towers": towers})
