"""The robot's planar pose estimate: odometry increments fused with tag-based pose fixes.

An extended Kalman filter on (x, y, yaw).  Odometry moves the estimate by a step
measured in the base frame and grows its covariance by the odometry's drift model;
a pose fix (the robot's pose as one tower tag shows it) pulls the estimate towards
the fix by the ratio of the two uncertainties.  A fix is noisy, so averaging many of
them while standing or walking slowly leaves a far smaller error than taking the
latest one as the truth (which is what :class:`ResetLocalizer` does, for comparison).

Example::

    f = PoseFilter((0.0, 0.0, 0.0))
    f.predict(step=(0.02, 0.0, 0.0), variance=(4e-6, 4e-6, 1e-6))
    f.correct(fix=(0.03, 0.01, 0.0), variance=(1e-4, 1e-4, 4e-4))
    x, y, yaw = f.pose
"""

from __future__ import annotations

import math

import numpy as np


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


class ResetLocalizer:
    """Dead reckoning that jumps to every pose fix (the fix's noise is kept whole)."""

    def __init__(self, pose: tuple[float, float, float]):
        self._pose = np.asarray(pose, dtype=float).copy()

    @property
    def pose(self) -> np.ndarray:
        """The estimate (x, y, yaw), a copy."""
        return self._pose.copy()

    def predict(self, step: np.ndarray, variance: np.ndarray) -> None:
        """Move by ``step`` (dx, dy, dyaw) given in the current estimate's base frame."""
        x, y, yaw = self._pose
        c, s = math.cos(yaw), math.sin(yaw)
        self._pose = np.array(
            [x + c * step[0] - s * step[1], y + s * step[0] + c * step[1], _wrap(yaw + step[2])]
        )

    def correct(self, fix: np.ndarray, variance: np.ndarray) -> None:
        """Replace the estimate by ``fix``."""
        self._pose = np.asarray(fix, dtype=float).copy()
        self._pose[2] = _wrap(self._pose[2])


class PoseFilter(ResetLocalizer):
    """Extended Kalman filter: odometry steps predict, pose fixes correct.

    ``variance`` arguments are per-axis variances: of the step's error in the base frame
    (predict) or of the fix's error in the world (correct).  The start pose is known to
    ``start_std`` (m, m, rad).
    """

    def __init__(self, pose: tuple[float, float, float], start_std: float = 1e-4):
        super().__init__(pose)
        self.covariance = np.eye(3) * start_std**2

    def predict(self, step: np.ndarray, variance: np.ndarray) -> None:
        yaw = self._pose[2]
        c, s = math.cos(yaw), math.sin(yaw)
        # d(new pose)/d(old pose): the step's world offset turns with the heading.
        jacobian = np.eye(3)
        jacobian[0, 2] = -s * step[0] - c * step[1]
        jacobian[1, 2] = c * step[0] - s * step[1]
        rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        super().predict(step, variance)
        self.covariance = (
            jacobian @ self.covariance @ jacobian.T
            + rotation @ np.diag(np.asarray(variance, dtype=float)) @ rotation.T
        )

    def correct(self, fix: np.ndarray, variance: np.ndarray) -> None:
        noise = np.diag(np.asarray(variance, dtype=float))
        innovation = np.asarray(fix, dtype=float) - self._pose
        innovation[2] = _wrap(innovation[2])
        gain = self.covariance @ np.linalg.inv(self.covariance + noise)
        self._pose = self._pose + gain @ innovation
        self._pose[2] = _wrap(self._pose[2])
        # Joseph form: stays symmetric and positive definite whatever the gain's rounding.
        keep = np.eye(3) - gain
        self.covariance = keep @ self.covariance @ keep.T + gain @ noise @ gain.T

    @property
    def std(self) -> np.ndarray:
        """Standard deviations of (x, y, yaw) the filter believes it has."""
        return np.sqrt(np.diag(self.covariance))
