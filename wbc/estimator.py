"""Base state from proprioception alone: IMU attitude plus leg odometry on the stance feet.

The controller's world frame starts under the robot with its heading; the
base position follows from keeping each stance foot where it touched down,
and the base velocity from that foot having zero velocity.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from wbc.robot_model import SIDES, RobotModel
from wbc.signals import Proprioception


def mat_to_quat(rot: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.flatten())
    return quat


def yaw_of(rot: np.ndarray) -> float:
    return float(np.arctan2(rot[1, 0], rot[0, 0]))


@dataclass
class BaseState:
    pos: np.ndarray  # base origin, controller world frame
    quat: np.ndarray
    rot: np.ndarray
    vel: np.ndarray  # linear, world
    omega_local: np.ndarray  # angular, base frame (MuJoCo free-joint convention)


class BaseEstimator:
    """Attitude from the IMU, position and velocity from the feet in contact."""

    def __init__(self, robot: RobotModel, velocity_filter: float = 0.6):
        self.robot = robot
        self.alpha = velocity_filter  # weight of the new velocity sample (low-pass)
        self.anchors: dict[str, np.ndarray] = {}
        self.state: BaseState | None = None

    def _attitude(self, proprio: Proprioception, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Base rotation such that the IMU site has the measured world orientation."""
        robot = self.robot
        robot.kinematics(np.zeros(3), np.array([1.0, 0, 0, 0]), q)
        site_in_base = robot.data.site_xmat[robot.imu_site].reshape(3, 3)
        imu = np.zeros(9)
        mujoco.mju_quat2Mat(imu, proprio.imu_quat)
        rot = imu.reshape(3, 3) @ site_in_base.T
        # Base angular velocity ≈ the IMU's (exact when the IMU is on the base body).
        omega_world = imu.reshape(3, 3) @ proprio.gyro
        return rot, rot.T @ omega_world

    def reset(self, proprio: Proprioception) -> BaseState:
        """Both feet on the floor; the frame origin below the base, x along its heading."""
        rot, omega = self._attitude(proprio, proprio.q)
        quat = mat_to_quat(rot)
        self.robot.kinematics(np.zeros(3), quat, proprio.q)
        lowest = min(self.robot.sole(side)[2] for side in SIDES)
        pos = np.array([0.0, 0.0, -lowest])
        self.robot.kinematics(pos, quat, proprio.q)
        self.anchors = {}
        for side in SIDES:
            anchor = self.robot.sole(side)
            anchor[2] = 0.0
            self.anchors[side] = anchor
        self.state = BaseState(pos, quat, rot, np.zeros(3), omega)
        return self.state

    def touchdown(self, side: str, sole_world: np.ndarray) -> None:
        """A foot landed: remember where (on the floor plane)."""
        anchor = sole_world.copy()
        anchor[2] = 0.0
        self.anchors[side] = anchor

    def lift(self, side: str) -> None:
        self.anchors.pop(side, None)

    def update(self, proprio: Proprioception, stance: tuple[str, ...]) -> BaseState:
        """Estimate the base from the feet in ``stance`` (those kept fixed on the floor)."""
        robot = self.robot
        rot, omega_local = self._attitude(proprio, proprio.q)
        quat = mat_to_quat(rot)
        feet = [s for s in stance if s in self.anchors] or list(self.anchors)
        robot.kinematics(np.zeros(3), quat, proprio.q)
        offsets = [self.anchors[s] - robot.sole(s) for s in feet]
        pos = np.mean(offsets, axis=0)
        # Velocity: the stance sole does not move, so v_base = -(J_w ω + J_q qd) at that point.
        robot.kinematics(pos, quat, proprio.q)
        velocities = []
        for side in feet:
            jac = robot.jacobian(robot.foot[side], robot.sole_offset[side])[:3]
            moving = jac[:, 3:6] @ omega_local + jac[:, robot.dof_adr] @ proprio.qd
            velocities.append(-moving)
        vel = np.mean(velocities, axis=0)
        if self.state is not None:
            vel = self.alpha * vel + (1 - self.alpha) * self.state.vel
        self.state = BaseState(pos, quat, rot, vel, omega_local)
        return self.state
