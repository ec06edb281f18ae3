"""Inverse kinematics of the simulated UR5: damped least squares on the tool site's Jacobian.

The tool points straight down with a fixed yaw (``DOWN``: tool x = world x, tool z = world −z),
so the six joints are fixed by the tool position alone. Each solve works on a scratch `MjData`
(the live simulation is never touched): the position error (clipped to 10 cm a step, so a far
target does not fling the arm through a singular pose) and the orientation error
½ Σᵢ rᵢ × dᵢ (columns of the current and the desired tool frame) drive
Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e with λ = 0.01.
"""

from __future__ import annotations

import mujoco as mj
import numpy as np

__all__ = ["ARM_JOINTS", "DOWN", "Q_SEED", "DlsIK"]

DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])  # tool frame, world
Q_SEED = np.array([0.0, -1.2, 1.8, -2.2, -1.5708, -1.5708])  # elbow up, wrist down
ARM_JOINTS = tuple(f"j{i}" for i in range(1, 7))  # the built-in arm's joints (`scene`)
DAMPING = 1e-4  # λ²


class DlsIK:
    """Position IK of the "tcp" site with the tool pointing down.

    Args:
        model: the world's model (the six arm joints, site "tcp").
        joints: the arm joints' names, base to flange (the built-in arm's "j1".."j6").
        seed: (6,) the joint angles solves start from when no better seed is known (`start`,
            `UR5TableEnv.reachable`): elbow up, tool down.
        limited: keep each step inside the joints' ranges (an arm model's limited joints;
            the built-in arm's ±2π ranges are never reached, so it leaves them free).
    """

    def __init__(
        self,
        model: mj.MjModel,
        joints: tuple[str, ...] = ARM_JOINTS,
        seed: np.ndarray = Q_SEED,
        limited: bool = False,
    ) -> None:
        self.model = model
        self.data = mj.MjData(model)
        self.joints = tuple(joints)
        self.seed = np.array(seed, dtype=np.float64)
        self.arm_q = np.array([model.joint(j).qposadr[0] for j in self.joints])
        self.arm_v = np.array([model.joint(j).dofadr[0] for j in self.joints])
        ids = [model.joint(j).id for j in self.joints]
        ranges = model.jnt_range[ids]  # (6, 2)
        free = ~(model.jnt_limited[ids].astype(bool) & limited)
        self._lo = np.where(free, -np.inf, ranges[:, 0])
        self._hi = np.where(free, np.inf, ranges[:, 1])
        self.site = model.site("tcp").id
        self._jp = np.zeros((3, model.nv))
        self._jr = np.zeros((3, model.nv))

    def solve(
        self, target: np.ndarray, seed: np.ndarray, iters: int = 40
    ) -> tuple[np.ndarray, float]:
        """Joint angles (6,) putting the tcp at ``target`` (3,), and the position residual (m).

        Starts from ``seed`` (6,); stops below 10 µm and 1e-4 rad or after ``iters`` steps.
        """
        m, d = self.model, self.data
        q = np.array(seed, dtype=np.float64)
        err = np.inf
        for _ in range(iters):
            d.qpos[self.arm_q] = q
            mj.mj_kinematics(m, d)
            mj.mj_comPos(m, d)
            ep = target - d.site_xpos[self.site]
            rot = d.site_xmat[self.site].reshape(3, 3)
            er = 0.5 * np.cross(rot.T, DOWN.T).sum(axis=0)
            err = float(np.linalg.norm(ep))
            if err < 1e-5 and np.linalg.norm(er) < 1e-4:
                break
            mj.mj_jacSite(m, d, self._jp, self._jr, self.site)
            jac = np.vstack([self._jp, self._jr])[:, self.arm_v]
            e = np.concatenate([np.clip(ep, -0.1, 0.1), er])
            q = q + jac.T @ np.linalg.solve(jac @ jac.T + DAMPING * np.eye(6), e)
            q = np.clip(q, self._lo, self._hi)  # unlimited joints: no change
        return q, err

    def fk(self, q: np.ndarray) -> np.ndarray:
        """The tcp position (3,) at joint angles ``q`` (6,)."""
        self.data.qpos[self.arm_q] = q
        mj.mj_kinematics(self.model, self.data)
        return self.data.site_xpos[self.site].copy()

    def tool_rotation(self) -> np.ndarray:
        """(3, 3) tool frame of the last `solve` or `fk`."""
        return self.data.site_xmat[self.site].reshape(3, 3).copy()
