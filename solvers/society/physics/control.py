"""The fingers' controller: per finger, joint torques tau = J' K (x_t - x) about a target
x_t in the palm frame (the packet's x_cmd once the squeeze is on), plus a weak joint posture
term in the null space of J (fingers with more joints than the 3 the point controls), on
top of MuJoCo's gravity compensation of every hand body and the joints' passive damping.

x is the finger's contact point: the fingertip-sphere centre plus the palm-frame offset
from the planned centre to the planned contact (so x = contact at the planned joints, and
K (x_cmd - x) is the packet's force there).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robot_models.arrays import Array
from solvers.society.physics.scene import FingerHandle, Scene

POSTURE_GAIN = 0.05  # [N m / rad] null-space pull toward the reference joints
HOLD_GAIN = 0.5  # [N m / rad] joint PD of the fingers without a contact site


@dataclass(frozen=True)
class FingerPlan:
    """One finger's packet and the protocol's points for it, all in the palm frame [m]."""

    name: str
    contact: Array  # the planned contact site
    offset: Array  # planned contact - planned fingertip centre
    stiffness: Array  # K (3, 3) [N/m]
    x_cmd: Array  # K (x_cmd - contact) = commanded force
    preshape: Array  # the contact point of the open hand (pre-grasp)
    q_pre: Array  # joints of the pre-grasp
    q_ref: Array  # joints of the plan (null-space posture once closing)
    force: Array | None  # the commanded force [N]; None: stiffness only


def contact_point(scene: Scene, h: FingerHandle, plan: FingerPlan, T_world_palm: Array) -> Array:
    """The finger's contact point x in the palm frame."""
    R, p = T_world_palm[:3, :3], T_world_palm[:3, 3]
    centre = R.T @ (scene.data.site_xpos[h.site] - p)
    return np.asarray(centre + plan.offset)


class FingerController:
    """Writes each finger's torques into ``qfrc_applied`` from its palm-frame target."""

    def __init__(
        self, scene: Scene, plans: dict[str, FingerPlan], holds: dict[str, Array] | None = None
    ) -> None:
        self.scene = scene
        self.plans = plans
        self.holds = holds or {}  # idle finger -> joints it keeps
        self._jac = np.zeros((3, scene.model.nv))

    def apply(
        self, T_world_palm: Array, targets: dict[str, Array], posture: dict[str, Array]
    ) -> None:
        m, d = self.scene.model, self.scene.data
        R, p = T_world_palm[:3, :3], T_world_palm[:3, 3]
        for name, plan in self.plans.items():
            h = self.scene.fingers[name]
            mujoco.mj_jacSite(m, d, self._jac, None, h.site)
            J = self._jac[:, h.dofs]  # world-frame Jacobian of the contact point
            x = d.site_xpos[h.site] + R @ plan.offset
            e = R @ targets[name] + p - x  # x_t - x, world frame
            tau = J.T @ (R @ (plan.stiffness @ (R.T @ e)))
            if J.shape[1] > 3:  # (I - J' (J J')^-1 J) acting on the posture torque
                t0 = POSTURE_GAIN * (posture[name] - d.qpos[h.qpos])
                tau += t0 - J.T @ np.linalg.solve(J @ J.T, J @ t0)
            d.qfrc_applied[h.dofs] = tau
        for name, q_ref in self.holds.items():
            h = self.scene.fingers[name]
            d.qfrc_applied[h.dofs] = HOLD_GAIN * (q_ref - d.qpos[h.qpos])
