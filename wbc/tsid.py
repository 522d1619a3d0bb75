"""Task-space inverse dynamics as one small QP per tick.

Unknowns: generalized accelerations and the contact forces at the corners
of each stance foot.  Hard constraints: the floating-base rows of the
equations of motion, stance feet not accelerating, friction pyramids with
unilateral normal forces, joint torque limits.  Soft: weighted task
accelerations.  Joint torques follow from the actuated rows.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import qpsolvers

FRICTION = 0.5  # conservative against the floor's 1.0 and the DR's ×0.8
MIN_NORMAL_FORCE = 1.0  # N per corner of a stance foot
CONTACT_DAMPING = 20.0  # 1/s: stance feet are asked to decelerate, not just not accelerate


@dataclass
class Task:
    """Ask for ``jacobian @ qdd ≈ acceleration`` with a weight (higher wins)."""

    name: str
    jacobian: np.ndarray  # k×nv
    acceleration: np.ndarray  # k
    weight: float


@dataclass
class Contact:
    """A stance foot: its 6-D Jacobian, velocity, and the Jacobians of its corner points."""

    name: str
    frame_jacobian: np.ndarray  # 6×nv
    frame_velocity: np.ndarray  # 6
    corner_jacobians: list[np.ndarray]  # each 3×nv
    yaw: float = 0.0  # rad, the sole's heading: its friction pyramid is aligned with it


@dataclass
class Solution:
    qdd: np.ndarray
    tau: np.ndarray
    forces: np.ndarray  # per corner, 3 each, in contact order
    status: str
    solve_ms: float


def solve(
    M: np.ndarray,
    bias: np.ndarray,
    actuated: np.ndarray,
    tasks: list[Task],
    contacts: list[Contact],
    torque_limits: np.ndarray,
    regularization: float = 1e-4,
    contact_damping: float = CONTACT_DAMPING,
    torque_lower: np.ndarray | None = None,
) -> Solution | None:
    """Solve the TSID QP; None when the solver finds no solution.

    Joint torques stay within ``[torque_lower, torque_limits]`` (``torque_lower``
    defaults to ``-torque_limits``)."""
    started = time.perf_counter()
    nv = M.shape[0]
    corners = [jac for c in contacts for jac in c.corner_jacobians]
    nf = 3 * len(corners)
    n = nv + nf
    Jc = np.vstack(corners) if corners else np.zeros((0, nv))  # nf×nv

    P = np.zeros((n, n))
    q = np.zeros(n)
    for task in tasks:
        JtW = task.jacobian.T * task.weight
        P[:nv, :nv] += JtW @ task.jacobian
        q[:nv] -= JtW @ task.acceleration
    P[:nv, :nv] += regularization * np.eye(nv)
    P[nv:, nv:] += 1e-5 * np.eye(nf)

    # Floating-base dynamics: M_u qdd + h_u = Jc_u^T f   (no actuation on the base).
    unactuated = np.setdiff1d(np.arange(nv), actuated)
    A_rows = [np.hstack([M[unactuated], -Jc[:, unactuated].T])]
    b_rows = [-bias[unactuated]]
    for contact in contacts:
        A_rows.append(np.hstack([contact.frame_jacobian, np.zeros((6, nf))]))
        b_rows.append(-contact_damping * contact.frame_velocity)
    A = np.vstack(A_rows)
    b = np.concatenate(b_rows)

    G_rows, h_rows = [], []
    # Friction pyramid per corner, in the sole's own axes: |f_fwd|, |f_side| <= mu fz;
    # fz >= f_min.  (World-aligned pyramids let a foot turned ~45° be asked for
    # sqrt(2) more tangential force: measured, the G1 then fell within 5-10 s of
    # walking at any heading other than 0 or 90°.)
    corner_yaws = [c.yaw for c in contacts for _ in c.corner_jacobians]
    for k, yaw in enumerate(corner_yaws):
        cy, sy = np.cos(yaw), np.sin(yaw)
        pyramid = np.array(
            [
                [cy, sy, -FRICTION],
                [-cy, -sy, -FRICTION],
                [-sy, cy, -FRICTION],
                [sy, -cy, -FRICTION],
                [0, 0, -1],
            ]
        )
        block = np.zeros((5, n))
        block[:, nv + 3 * k : nv + 3 * k + 3] = pyramid
        G_rows.append(block)
        h_rows.append(np.array([0, 0, 0, 0, -MIN_NORMAL_FORCE]))
    # Torque limits: tau = M_a qdd + h_a - Jc_a^T f.
    tau_map = np.hstack([M[actuated], -Jc[:, actuated].T])
    G_rows += [tau_map, -tau_map]
    lower = -torque_limits if torque_lower is None else torque_lower
    h_rows += [torque_limits - bias[actuated], bias[actuated] - lower]
    G = np.vstack(G_rows)
    h = np.concatenate(h_rows)

    x = qpsolvers.solve_qp(P, q, G, h, A, b, solver="daqp")
    ms = (time.perf_counter() - started) * 1000
    if x is None or not np.all(np.isfinite(x)):
        return None
    qdd, forces = x[:nv], x[nv:]
    tau = tau_map @ x + bias[actuated]
    return Solution(qdd, tau, forces, "solved", ms)
