"""The controller's own model of the robot: kinematics, dynamics and contact geometry.

A separate MuJoCo model of the robot alone (no floor, no boxes, nominal
masses): the controller knows only what a real robot's software would know.
Written against the robot spec (duck-typed: ``joint_names``, ``mjcf_path()``,
``base_body``, ``torso_body``, ``imu_site``, ``feet``, ``hands``, ``standing_q``),
so ``wbc`` does not import ``hanoi_tamp``.
"""

from __future__ import annotations

import mujoco
import numpy as np

SIDES = ("left", "right")


class RobotModel:
    """Forward kinematics and dynamics at an estimated state, in the controller's frame."""

    SOLE_MARGIN = 1.0  # share of the sole's half-length/width the controller may use

    def __init__(self, spec):
        self.spec = spec
        self.model = mujoco.MjModel.from_xml_path(str(spec.mjcf_path()))
        self.model.opt.gravity[:] = (0, 0, -9.81)
        self.data = mujoco.MjData(self.model)
        m = self.model

        def body(name: str) -> int:
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)

        joints = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in spec.joint_names]
        self.qpos_adr = m.jnt_qposadr[joints].copy()
        self.dof_adr = m.jnt_dofadr[joints].copy()
        self.nv = m.nv
        self.nj = len(joints)
        self.base = body(spec.base_body)
        self.torso = body(spec.torso_body)
        self.imu_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, spec.imu_site)
        self.foot = {side: body(spec.feet[side].body) for side in SIDES}
        self.sole_offset = {side: np.array(spec.feet[side].offset) for side in SIDES}
        self.hand = {side: body(spec.hands[side].body) for side in SIDES}
        self.hand_offset = {side: np.array(spec.hands[side].offset) for side in SIDES}
        self.mass = float(m.body_subtreemass[self.base])
        self.joint_range = m.jnt_range[joints].copy()
        self.sole_points = {side: self._sole_points(self.foot[side]) for side in SIDES}
        # Scratch buffers reused every tick.
        self._jacp = np.zeros((3, self.nv))
        self._jacr = np.zeros((3, self.nv))
        self.M = np.zeros((self.nv, self.nv))

    def _sole_points(self, foot_body: int) -> np.ndarray:
        """Corners of the foot's contact rectangle in the foot body frame (4×3)."""
        m = self.model
        lows = []
        for g in range(m.ngeom):
            if m.geom_bodyid[g] != foot_body or not (m.geom_contype[g] or m.geom_conaffinity[g]):
                continue
            pos, size = m.geom_pos[g], m.geom_size[g]
            if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
                lows.append(pos - [0, 0, size[0]])
            elif m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE:
                rot = np.zeros(9)
                mujoco.mju_quat2Mat(rot, m.geom_quat[g])
                axis = rot.reshape(3, 3)[:, 2] * size[1]
                for end in (pos + axis, pos - axis):
                    lows.append(end - [0, 0, size[0]])
        if not lows:
            raise ValueError(f"foot body {m.body(foot_body).name} has no sphere/capsule contacts")
        lows = np.array(lows)
        z = lows[:, 2].min()
        x0, x1 = lows[:, 0].min(), lows[:, 0].max()
        y0, y1 = lows[:, 1].min(), lows[:, 1].max()
        # The controller may press only inside a margin of the real sole: a centre of
        # pressure on the very edge tips the foot at the slightest model error.
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        hx, hy = (x1 - x0) / 2 * self.SOLE_MARGIN, (y1 - y0) / 2 * self.SOLE_MARGIN
        return np.array(
            [
                [cx - hx, cy - hy, z],
                [cx - hx, cy + hy, z],
                [cx + hx, cy - hy, z],
                [cx + hx, cy + hy, z],
            ]
        )

    # --- state ------------------------------------------------------------
    def set_state(self, base_pos, base_quat, base_vel_world, base_omega_local, q, qd) -> None:
        """Load an estimated full state into the controller's own model (not the simulation)."""
        d = self.data
        d.qpos[0:3] = base_pos
        d.qpos[3:7] = base_quat
        d.qpos[self.qpos_adr] = q
        d.qvel[0:3] = base_vel_world
        d.qvel[3:6] = base_omega_local
        d.qvel[self.dof_adr] = qd
        mujoco.mj_forward(self.model, d)
        mujoco.mj_fullM(self.model, d, self.M)

    def kinematics(self, base_pos, base_quat, q) -> None:
        """Positions only (cheaper), for estimation."""
        d = self.data
        d.qpos[0:3] = base_pos
        d.qpos[3:7] = base_quat
        d.qpos[self.qpos_adr] = q
        mujoco.mj_kinematics(self.model, d)

    # --- frames -----------------------------------------------------------
    def point(self, body: int, offset: np.ndarray) -> np.ndarray:
        return self.data.xpos[body] + self.data.xmat[body].reshape(3, 3) @ offset

    def rotation(self, body: int) -> np.ndarray:
        return self.data.xmat[body].reshape(3, 3).copy()

    def jacobian(self, body: int, offset: np.ndarray | None = None) -> np.ndarray:
        """6×nv [linear; angular] Jacobian of a point on a body (world frame)."""
        point = self.data.xpos[body] if offset is None else self.point(body, offset)
        mujoco.mj_jac(self.model, self.data, self._jacp, self._jacr, point, body)
        return np.vstack([self._jacp, self._jacr])

    def sole(self, side: str) -> np.ndarray:
        return self.point(self.foot[side], self.sole_offset[side])

    def hand_point(self, side: str) -> np.ndarray:
        return self.point(self.hand[side], self.hand_offset[side])

    def com(self) -> np.ndarray:
        return self.data.subtree_com[self.base].copy()

    def com_jacobian(self) -> np.ndarray:
        mujoco.mj_jacSubtreeCom(self.model, self.data, self._jacp, self.base)
        return self._jacp.copy()

    @property
    def bias(self) -> np.ndarray:
        return self.data.qfrc_bias.copy()
