"""A serial kinematic chain between two frames of a Pinocchio model, found from the URDF tree.

Besides naming the chain's joints, it holds each joint's placement and motion axis so that
forward kinematics and Jacobians of many configurations can be computed at once in numpy
(the workspace model samples hundreds of thousands). Single configurations go through
Pinocchio itself (``chain_evaluator``); tests check that both agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from robot_models.arrays import Array
from robot_models.errors import ConfigurationError, SpecError
from robot_models.urdf import frame_id

MAX_REVOLUTE = 4 * np.pi  # [rad] the largest |limit| of a revolute joint
MAX_PRISMATIC = 1.0  # [m] the largest |limit| of a prismatic joint
MIN_RANGE = 1e-6  # [rad or m] upper - lower at least this: a joint must move


def _checked_joint(name: str, S: Array, lower: float, upper: float) -> tuple[bool, Array]:
    """(revolute, unit axis) of a 1-dof joint from its motion subspace S (6,) [linear;
    angular]; SpecError for a zero or non-finite axis, or limits that are not finite,
    within the sane range and apart by MIN_RANGE."""
    lin, ang = S[:3], S[3:]
    if not np.all(np.isfinite(S)) or max(np.linalg.norm(lin), np.linalg.norm(ang)) < 0.5:
        raise SpecError(f"joint {name!r} has a zero or non-finite axis")
    revolute = bool(np.linalg.norm(ang) > 0.5)
    most = MAX_REVOLUTE if revolute else MAX_PRISMATIC
    unit = "rad" if revolute else "m"
    if not (np.isfinite(lower) and np.isfinite(upper)) or max(abs(lower), abs(upper)) > most:
        raise SpecError(
            f"joint {name!r} needs finite limits within +-{most:.4g} {unit}, "
            f"got [{lower:g}, {upper:g}]"
        )
    if upper - lower < MIN_RANGE:
        raise SpecError(
            f"joint {name!r} cannot move: its limits [{lower:g}, {upper:g}] are equal or inverted"
        )
    axis = ang if revolute else lin
    return revolute, axis / np.linalg.norm(axis)


@dataclass(frozen=True)
class ChainJoint:
    """One 1-dof joint of a chain: placement in its parent at q = 0, unit axis, kind."""

    name: str
    joint_id: int
    q_index: int
    v_index: int
    placement: Array  # (4, 4) T_parent_joint at q = 0
    axis: Array  # (3,) unit axis in the joint frame
    revolute: bool
    lower: float
    upper: float


class KinematicChain:
    """The movable joints between ``root_frame`` and ``tip_frame``, root first."""

    def __init__(self, model: pin.Model, root_frame: str, tip_frame: str) -> None:
        self.root_frame = root_frame
        self.tip_frame = tip_frame
        self.root_frame_id = frame_id(model, root_frame)
        self.tip_frame_id = frame_id(model, tip_frame)
        root_joint = model.frames[self.root_frame_id].parentJoint
        path: list[int] = []
        j = model.frames[self.tip_frame_id].parentJoint
        while j != root_joint:
            if j == 0:
                raise SpecError(
                    f"frame {root_frame!r} is not an ancestor of {tip_frame!r} in the URDF tree"
                )
            path.append(j)
            j = model.parents[j]
        path.reverse()
        if not path:
            raise SpecError(f"no movable joint between {root_frame!r} and {tip_frame!r}")
        joints = []
        for jid in path:
            jm = model.joints[jid]
            if jm.nq != 1 or jm.nv != 1:
                raise SpecError(
                    f"joint {model.names[jid]!r} is not a 1-dof revolute or prismatic joint "
                    "(a continuous joint has no limits: make it revolute, with limits)"
                )
            jd = jm.createData()
            jm.calc(jd, np.zeros(1))
            lower = float(model.lowerPositionLimit[jm.idx_q])
            upper = float(model.upperPositionLimit[jm.idx_q])
            with np.errstate(invalid="ignore"):
                S = np.asarray(jd.S, dtype=float).reshape(6)
            revolute, axis = _checked_joint(model.names[jid], S, lower, upper)
            M = model.jointPlacements[jid]
            joints.append(
                ChainJoint(
                    name=model.names[jid],
                    joint_id=jid,
                    q_index=jm.idx_q,
                    v_index=jm.idx_v,
                    placement=np.asarray(M.homogeneous, dtype=float).copy(),
                    axis=axis,
                    revolute=revolute,
                    lower=lower,
                    upper=upper,
                )
            )
        self.joints: tuple[ChainJoint, ...] = tuple(joints)
        # T_rootjoint_rootframe and T_tipjoint_tipframe (frame placements in their joints).
        self._F_root = np.asarray(model.frames[self.root_frame_id].placement.homogeneous).copy()
        self._F_tip = np.asarray(model.frames[self.tip_frame_id].placement.homogeneous).copy()
        # The first chain joint's parent is root_joint (fixed URDF joints are folded into
        # placements), so its placement is expressed in root_joint's frame.
        self._T_rootframe_rootjoint = np.linalg.inv(self._F_root)
        # Per revolute joint its axis's cross-product matrix K and K @ K (``_rodrigues``).
        self._rodrigues_terms = [_cross_matrix(j.axis) if j.revolute else None for j in self.joints]

    @property
    def reach(self) -> float:
        """An upper bound [m] of the tip frame's distance from the root frame's origin at any
        joint values: the lengths of the placements between them added (a rotation keeps a
        length; a prismatic joint adds its largest travel)."""
        lengths = [float(np.linalg.norm(self._T_rootframe_rootjoint[:3, 3]))]
        for j in self.joints:
            lengths.append(float(np.linalg.norm(j.placement[:3, 3])))
            if not j.revolute:
                lengths.append(max(abs(j.lower), abs(j.upper)))
        lengths.append(float(np.linalg.norm(self._F_tip[:3, 3])))
        return sum(lengths)

    @property
    def dof(self) -> int:
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def q_indices(self) -> NDArray[np.intp]:
        return np.array([j.q_index for j in self.joints], dtype=np.intp)

    @property
    def v_indices(self) -> NDArray[np.intp]:
        return np.array([j.v_index for j in self.joints], dtype=np.intp)

    @property
    def lower(self) -> Array:
        return np.array([j.lower for j in self.joints])

    @property
    def upper(self) -> Array:
        return np.array([j.upper for j in self.joints])

    def batch_kinematics(self, Q: Array) -> tuple[Array, Array, Array]:
        """Tip pose and Jacobian of N configurations at once, in the root frame.

        Q: (N, dof) joint positions [rad or m].
        Returns p (N, 3) tip positions [m], R (N, 3, 3) tip orientations, and
        J (N, 6, dof): rows [linear velocity of the tip point; angular velocity], both in
        root-frame coordinates.
        """
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if Q.shape[1] != self.dof:
            raise ConfigurationError(f"Q must have {self.dof} columns, got shape {Q.shape}")
        N = Q.shape[0]
        T0 = self._T_rootframe_rootjoint
        R = np.broadcast_to(T0[:3, :3], (N, 3, 3)).copy()
        p = np.broadcast_to(T0[:3, 3], (N, 3)).copy()
        origins = np.empty((self.dof, N, 3))
        axes = np.empty((self.dof, N, 3))
        for k, jt in enumerate(self.joints):
            M = jt.placement
            p = p + R @ M[:3, 3]
            R = R @ M[:3, :3]
            a = R @ jt.axis  # (N, 3) axis in the root frame
            origins[k] = p
            axes[k] = a
            q = Q[:, k]
            terms = self._rodrigues_terms[k]
            if terms is not None:
                R = R @ _rodrigues(*terms, q)
            else:
                p = p + a * q[:, None]
        p_tip = p + R @ self._F_tip[:3, 3]
        R_tip = R @ self._F_tip[:3, :3]
        # Every joint's column at once: a revolute joint's linear part is a x (p_tip - o), a
        # prismatic joint's its axis (and no angular part).
        revolute = np.array([jt.revolute for jt in self.joints])
        linear = _cross_rows(axes.reshape(-1, 3), (p_tip - origins).reshape(-1, 3))
        linear = np.where(revolute[:, None, None], linear.reshape(axes.shape), axes)
        J = np.zeros((N, 6, self.dof))
        J[:, :3, :] = linear.transpose(1, 2, 0)
        J[:, 3:, :] = np.where(revolute[:, None, None], axes, 0.0).transpose(1, 2, 0)
        return p_tip, R_tip, J

    def batch_tips(self, Q: Array) -> Array:
        """Tip positions (N, 3) of N configurations (N, dof), root frame: ``batch_kinematics``
        without the orientations' last step and the Jacobians."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if Q.shape[1] != self.dof:
            raise ConfigurationError(f"Q must have {self.dof} columns, got shape {Q.shape}")
        N = Q.shape[0]
        T0 = self._T_rootframe_rootjoint
        R = np.broadcast_to(T0[:3, :3], (N, 3, 3))
        p = np.broadcast_to(T0[:3, 3], (N, 3))
        for k, jt in enumerate(self.joints):
            M = jt.placement
            p = p + R @ M[:3, 3]
            R = R @ M[:3, :3]
            terms = self._rodrigues_terms[k]
            if terms is not None:
                R = R @ _rodrigues(*terms, Q[:, k])
            else:
                p = p + (R @ jt.axis) * Q[:, k, None]
        return np.asarray(p + R @ self._F_tip[:3, 3])


def _cross_rows(a: Array, b: Array) -> Array:
    """Row-wise a x b of (N, 3) arrays: np.cross's own products and differences, without
    its argument handling (most of its cost on a few rows)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _cross_matrix(axis: Array) -> tuple[Array, Array]:
    """K = [axis]x and K @ K, the fixed terms of ``_rodrigues``."""
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return K, K @ K


def _rodrigues(K: Array, KK: Array, angles: Array) -> Array:
    """(N, 3, 3) rotations about one fixed unit axis (K its cross-product matrix, KK = K @ K)
    by N angles."""
    s = np.sin(angles)[:, None, None]
    c = np.cos(angles)[:, None, None]
    return np.asarray(_EYE3 + s * K + (1.0 - c) * KK)


_EYE3 = np.eye(3)
_EYE3.setflags(write=False)
