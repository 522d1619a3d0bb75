"""A stand-in controller for tests of the harness (programs, CLI, benchmarks), never for skills.

:class:`HoldPoseController` validates each directive like a real controller
and then holds the standing pose, so a harness can be run end to end in a
fraction of a second without the real controller.
"""

from __future__ import annotations

import mujoco

from wbc.controller import Diagnostics, WholeBodyController
from wbc.directive import Directive, DirectiveLimits
from wbc.signals import JointTargets, Proprioception


def arm_limits(robot_spec) -> DirectiveLimits:
    """Default directive ranges plus the robot's arm joints with their MJCF ranges."""
    model = mujoco.MjModel.from_xml_path(str(robot_spec.mjcf_path()))
    ranges, sides = {}, {}
    for index in robot_spec.joint_indices("arms"):
        joint = robot_spec.joints[index]
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint.name)
        low, high = model.jnt_range[jid] if model.jnt_limited[jid] else (-3.14, 3.14)
        ranges[joint.name] = (float(low), float(high))
        sides[joint.name] = joint.side
    return DirectiveLimits(arm_joints=ranges, arm_side=sides)


class HoldPoseController(WholeBodyController):
    """Holds ``robot_spec.standing_q``; directives are validated, then ignored.

    Example::

        controller = HoldPoseController(load_robot("g1"))
        targets = controller.step(proprio, Directive(stand=True))  # the standing pose
    """

    def __init__(self, robot_spec, control_dt: float = 0.01):
        self.control_dt = control_dt
        self._limits = arm_limits(robot_spec)
        self._q = robot_spec.standing_q.copy()
        self._diagnostics = Diagnostics(qp_status="hold")

    @property
    def limits(self) -> DirectiveLimits:
        return self._limits

    def reset(self, proprio: Proprioception) -> JointTargets:
        self._diagnostics = Diagnostics(time=proprio.time, qp_status="hold")
        return JointTargets.hold(self._q)

    def step(self, proprio: Proprioception, directive: Directive) -> JointTargets:
        directive.validate(self._limits)
        self._diagnostics = Diagnostics(time=proprio.time, qp_status="hold")
        return JointTargets.hold(self._q)

    @property
    def diagnostics(self) -> Diagnostics:
        return self._diagnostics
