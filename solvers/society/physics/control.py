"""The fingers' controller: per finger, joint torques tau = J' (K (x_t - x) - D v) about a
target x_t in the palm frame (the packet's x_cmd once the squeeze is on), on top of MuJoCo's
gravity compensation of every hand body and the joints' passive damping. D = sum_i d_i e_i
e_i' damps the finger's share of the object's mass at a ratio along each stiffness
direction: ``damping_ratio`` (critical by default) while the fingers close, and
``hold_damping_ratio`` once the squeeze is on (``FingerController.set_damping``). A
stiffness alone rings under a step push, and its overshoot would nearly double the force
increments the grip was sized for; damped for the object's share alone the grasp still
overshoots, because the fingers' own inertia at the fingertip (13-150 g on the Allegro and
Utah/MIT fingers, against a share of 25-165 g on the grasp suite) and the object's coupled
rotations are not in that share (docs/physics.md).

K (x_t - x) is built in MuJoCo itself, so the physics runs without Python in its loop: K is
symmetric positive definite, K = sum_i k_i e_i e_i' over its eigenvectors e_i; per finger a
site on the palm holds the frame (e_1, e_2, e_3), and three actuators with a site
transmission from that reference site to the fingertip site apply k_i (ctrl_i - e_i'x)
along e_i (MuJoCo's own J' for the moment arms), less d_i times the velocity along e_i.
ctrl_i = e_i' x_t.

x is the finger's contact point: the fingertip-sphere centre plus a palm-frame offset (the
fingertip radius along the inward normal: the point that touches). A finger with more joints
than the 3 the point controls also gets a weak posture torque toward the planned joints in
the null space of J (updated between control steps); fingers without a contact site keep
their planned joints with joint position actuators.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robot_models.arrays import Array, IntArray
from solvers.society.physics.objects import quaternion_wxyz

POSTURE_GAIN = 0.05  # [N m / rad] null-space pull toward the reference joints
HOLD_GAIN = 0.5  # [N m / rad] joint position actuators of the fingers without a site
REF_SITE = "{}_stiffness_frame"
TIP_SITE = "{}_tip_site"
ACTUATOR = "{}_k{}"  # finger, stiffness direction 0-2


@dataclass(frozen=True)
class FingerPlan:
    """One finger's packet and the protocol's points for it, all in the palm frame [m]."""

    name: str
    contact: Array  # the planned contact site
    offset: Array  # contact point - fingertip centre (the tip radius along -n)
    stiffness: Array  # K (3, 3) [N/m]
    x_cmd: Array  # K (x_cmd - contact) = commanded force
    preshape: Array  # the contact point of the open hand (pre-grasp)
    q_pre: Array  # joints of the pre-grasp
    q_ref: Array  # joints of the plan (null-space posture once closing)
    force: Array | None  # the commanded force [N]; None: stiffness only


def _eigenframe(K: Array) -> tuple[Array, Array]:
    """Stiffnesses k_i and a right-handed frame E = [e_1 e_2 e_3] with K = E diag(k) E'."""
    k, E = np.linalg.eigh(0.5 * (K + K.T))
    if np.linalg.det(E) < 0:
        E[:, 2] = -E[:, 2]
    if not np.all(k > 0):
        raise ValueError("a packet's stiffness must be positive definite")
    return k, E


def damping(k: Array, mass: float, fingers: int, ratio: float) -> Array:
    """d_i = 2 ratio sqrt(k_i m / fingers) [N s/m]: each finger's share of the object's
    mass critically damped (ratio 1) along each stiffness direction."""
    share = max(float(mass), 1e-6) / max(int(fingers), 1)
    return np.asarray(2.0 * float(ratio) * np.sqrt(np.asarray(k, float) * share))


def add_actuators(
    spec: mujoco.MjSpec,
    palm: mujoco.MjsBody,
    plans: list[FingerPlan],
    holds: dict[str, tuple[str, ...]],
    mass: float = 0.0,
    damping_ratio: float = 0.0,
) -> None:
    """The impedance actuators of every planned finger (reference sites on ``palm``, at the
    palm frame's origin): k_i (ctrl_i - e_i'x) - d_i e_i'v along each eigenvector of K, with
    ``damping`` for the object's ``mass``; and position actuators for the joints of the
    ``holds`` fingers."""
    for p in plans:
        k, E = _eigenframe(np.asarray(p.stiffness, float))
        d = damping(k, mass, len(plans), damping_ratio)
        palm.add_site(name=REF_SITE.format(p.name), pos=[0, 0, 0], quat=quaternion_wxyz(E))
        for i in range(3):
            gear = [0.0] * 6
            gear[i] = 1.0
            a = spec.add_actuator(
                name=ACTUATOR.format(p.name, i),
                trntype=mujoco.mjtTrn.mjTRN_SITE,
                target=TIP_SITE.format(p.name),
                refsite=REF_SITE.format(p.name),
                gear=gear,
            )
            a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            a.gainprm = [float(k[i])] + [0.0] * 9
            a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            a.biasprm = [0.0, -float(k[i]), -float(d[i])] + [0.0] * 7
    for name, joints in holds.items():
        for j in joints:
            a = spec.add_actuator(
                name=f"{name}_{j}_hold", trntype=mujoco.mjtTrn.mjTRN_JOINT, target=j
            )
            a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            a.gainprm = [HOLD_GAIN] + [0.0] * 9
            a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            a.biasprm = [0.0, -HOLD_GAIN] + [0.0] * 8


class FingerController:
    """Sets each finger's actuator controls from its palm-frame target, and the posture
    torques in ``qfrc_applied``."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        fingers: dict[str, tuple[IntArray, IntArray, int]],  # name -> (dofs, qpos, site)
        plans: dict[str, FingerPlan],
        holds: dict[str, Array] | None = None,
    ) -> None:
        self.m, self.d, self.fingers, self.plans = model, data, fingers, plans
        self._jac = np.zeros((3, model.nv))
        self._adr: dict[str, int] = {}
        self._k: dict[str, Array] = {}
        self._E: dict[str, Array] = {}
        for name, p in plans.items():
            self._adr[name] = int(model.actuator(ACTUATOR.format(name, 0)).id)
            self._k[name], self._E[name] = _eigenframe(np.asarray(p.stiffness, float))
        for name, q in (holds or {}).items():
            for adr, value in zip(fingers[name][1], q, strict=True):
                jid = int(np.flatnonzero(model.jnt_qposadr == adr)[0])
                data.ctrl[int(model.actuator(f"{name}_{model.joint(jid).name}_hold").id)] = value

    def set_damping(self, mass: float, ratio: float) -> None:
        """Each finger's d_i (``damping``) at ``ratio`` for the object's ``mass``, written
        into its stiffness actuators' velocity terms (the model's, from the next step on)."""
        for name in self.plans:
            d = damping(self._k[name], mass, len(self.plans), ratio)
            a = self._adr[name]
            self.m.actuator_biasprm[a : a + 3, 2] = -d

    def apply(self, targets: dict[str, Array], posture: dict[str, Array]) -> None:
        d = self.d
        for name, plan in self.plans.items():
            a = self._adr[name]
            d.ctrl[a : a + 3] = self._E[name].T @ (targets[name] - plan.offset)
            dofs, qpos, site = self.fingers[name]
            if len(dofs) > 3:  # (I - J' (J J')^-1 J) acting on the posture torque
                mujoco.mj_jacSite(self.m, d, self._jac, None, site)
                J = self._jac[:, dofs]
                t0 = POSTURE_GAIN * (posture[name] - d.qpos[qpos])
                A = J @ J.T + 1e-10 * np.eye(3)  # damped: a straight finger is singular
                d.qfrc_applied[dofs] = t0 - J.T @ np.linalg.solve(A, J @ t0)
