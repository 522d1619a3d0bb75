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
from functools import lru_cache

import daqp
import numpy as np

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
    unactuated: np.ndarray | None = None,
) -> Solution | None:
    """Solve the TSID QP; None when the solver finds no solution.

    Joint torques stay within ``[torque_lower, torque_limits]`` (``torque_lower``
    defaults to ``-torque_limits``).  ``unactuated``: the DoFs without actuators (the
    floating base), if the caller keeps them."""
    started = time.perf_counter()
    nv = M.shape[0]
    corners = [jac for c in contacts for jac in c.corner_jacobians]
    nc = len(corners)
    nf = 3 * nc
    n = nv + nf
    na = len(actuated)
    if unactuated is None:
        unactuated = np.setdiff1d(np.arange(nv), actuated)
    nu = len(unactuated)
    layout = _layout(nv, nc, na, nu, len(contacts))
    Jc = np.vstack(corners) if corners else np.zeros((0, nv))  # nf×nv

    P = np.zeros((n, n))
    q = np.zeros(n)
    for task in tasks:
        JtW = task.jacobian.T * task.weight
        P[:nv, :nv] += JtW @ task.jacobian
        q[:nv] -= JtW @ task.acceleration
    P[layout.qdd_diagonal] += regularization
    P[layout.force_diagonal] += 1e-5

    # Inequalities first, then equalities: the stacked form DAQP takes (``sense`` marks
    # the equality rows), filled in place rather than stacked from blocks each tick.
    C = np.zeros((layout.rows, n))
    upper_bound = np.zeros(layout.rows)
    # Friction pyramid per corner, in the sole's own axes: |f_fwd|, |f_side| <= mu fz;
    # fz >= f_min.  (World-aligned pyramids let a foot turned ~45° be asked for
    # sqrt(2) more tangential force: measured, the G1 then fell within 5-10 s of
    # walking at any heading other than 0 or 90°.)
    yaws = np.array([c.yaw for c in contacts for _ in c.corner_jacobians])
    cy, sy = np.cos(yaws), np.sin(yaws)
    C[layout.pyramid_rows, layout.pyramid_cols] = np.column_stack(
        [cy, sy, -cy, -sy, -sy, cy, sy, -cy] + [np.full(nc, -FRICTION)] * 4 + [-np.ones(nc)]
    ).ravel()
    upper_bound[layout.normal_rows] = -MIN_NORMAL_FORCE
    # Torque limits: tau = M_a qdd + h_a - Jc_a^T f.
    k = 5 * nc
    tau_map = np.hstack([M[actuated], -Jc[:, actuated].T])
    C[k : k + na] = tau_map
    C[k + na : k + 2 * na] = -tau_map
    lower = -torque_limits if torque_lower is None else torque_lower
    upper_bound[k : k + na] = torque_limits - bias[actuated]
    upper_bound[k + na : k + 2 * na] = bias[actuated] - lower
    # Floating-base dynamics: M_u qdd + h_u = Jc_u^T f   (no actuation on the base).
    k = layout.inequalities
    C[k : k + nu, :nv] = M[unactuated]
    C[k : k + nu, nv:] = -Jc[:, unactuated].T
    upper_bound[k : k + nu] = -bias[unactuated]
    k += nu
    for contact in contacts:
        C[k : k + 6, :nv] = contact.frame_jacobian
        upper_bound[k : k + 6] = -contact_damping * contact.frame_velocity
        k += 6

    x, _, exitflag, _ = daqp.solve(
        P, q, C, upper_bound, layout.lower_bound.copy(), layout.sense.copy()
    )
    ms = (time.perf_counter() - started) * 1000
    if exitflag <= 0 or x is None or not np.isfinite(x).all():
        return None
    qdd, forces = x[:nv], x[nv:]
    tau = tau_map @ x + bias[actuated]
    return Solution(qdd, tau, forces, "solved", ms)


@dataclass(frozen=True)
class _Layout:
    """Where things sit in the QP of a given size: the same from tick to tick, so kept."""

    rows: int  # constraint rows, inequalities first
    inequalities: int
    qdd_diagonal: tuple[np.ndarray, np.ndarray]
    force_diagonal: tuple[np.ndarray, np.ndarray]
    pyramid_rows: np.ndarray  # 13 entries per corner, in the order solve() fills them
    pyramid_cols: np.ndarray
    normal_rows: np.ndarray  # each corner's f_z >= f_min row
    lower_bound: np.ndarray  # copied for each solve: the solver is handed writable arrays
    sense: np.ndarray  # DAQP's row kinds: 0 inequality, 5 equality


@lru_cache(maxsize=32)
def _layout(nv: int, corners: int, actuated: int, unactuated: int, contacts: int) -> _Layout:
    inequalities = 5 * corners + 2 * actuated
    rows = inequalities + unactuated + 6 * contacts
    forces = nv + np.arange(3 * corners)
    # Per corner: (row within its 5, force axis) of cy, sy, -cy, -sy, -sy, cy, sy, -cy,
    # then -mu on f_z in rows 0-3 and -1 on f_z in row 4.
    entries = [(0, 0), (0, 1), (1, 0), (1, 1), (2, 0), (2, 1), (3, 0), (3, 1)]
    entries += [(0, 2), (1, 2), (2, 2), (3, 2), (4, 2)]
    k = np.arange(corners)[:, None]
    pyramid_rows = (5 * k + np.array([r for r, _ in entries])).ravel()
    pyramid_cols = (nv + 3 * k + np.array([c for _, c in entries])).ravel()
    sense = np.zeros(rows, dtype=np.intc)
    sense[inequalities:] = 5
    lower_bound = np.full(rows, -1e30)
    return _Layout(
        rows=rows,
        inequalities=inequalities,
        qdd_diagonal=(np.arange(nv), np.arange(nv)),
        force_diagonal=(forces, forces),
        pyramid_rows=pyramid_rows,
        pyramid_cols=pyramid_cols,
        normal_rows=5 * np.arange(corners) + 4,
        lower_bound=lower_bound,
        sense=sense,
    )
