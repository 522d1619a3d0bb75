"""What flows between the robot and the controller: proprioception in, joint targets out.

Plain dataclasses (they are built every control tick); arrays are in the
robot spec's actuated-joint order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Proprioception:
    """What the robot senses of itself, as a real robot would (no base position, no velocity).

    ``imu_quat`` is the IMU's orientation in the world (w, x, y, z), as an IMU's
    attitude filter reports it; ``gyro`` and ``accel`` are in the IMU frame.
    ``foot_force`` is the normal contact force under each foot (N), from foot
    force sensors, or None where the robot has none.
    """

    time: float
    q: np.ndarray
    qd: np.ndarray
    imu_quat: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    foot_force: dict[str, float] | None = None


@dataclass
class JointTargets:
    """PD set-points for every actuated joint, tracked at the physics rate.

    torque = kp * (q - q_measured) + kd * (qd - qd_measured) + tau_ff with the
    robot spec's gains, clipped to the joint's torque limit.
    """

    q: np.ndarray
    qd: np.ndarray | None = None
    tau_ff: np.ndarray | None = None

    @classmethod
    def hold(cls, q: np.ndarray) -> JointTargets:
        """Hold the joints at ``q`` with zero velocity and no feed-forward."""
        return cls(np.array(q, dtype=float))
