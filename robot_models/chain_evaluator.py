"""Pinocchio evaluation of one kinematic chain at one configuration (``chain`` has the batched
numpy kinematics of many): the tip pose, its Jacobian, or both from one pass, in the chain's
root frame.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from robot_models.arrays import Array
from robot_models.chain import KinematicChain
from robot_models.errors import ConfigurationError


class ChainEvaluator:
    """Pinocchio evaluation of one chain at one configuration, in the chain's root frame.

    Holds its own ``pin.Data``: one evaluator is not to be shared between threads.
    """

    def __init__(self, model: pin.Model, chain: KinematicChain, q_template: Array) -> None:
        self.model = model
        self.data = model.createData()
        self.chain = chain
        self._q = np.array(q_template, dtype=float)
        self._qi = chain.q_indices
        self._vi = chain.v_indices
        pin.framesForwardKinematics(model, self.data, self._q)
        # The root frame is fixed to the URDF root, so its world placement is constant.
        self._T_world_root = np.asarray(self.data.oMf[chain.root_frame_id].homogeneous).copy()
        self._R_root_world = self._T_world_root[:3, :3].T.copy()
        self._p_world_root = self._T_world_root[:3, 3].copy()
        # the chain's velocity columns: a slice where contiguous (every chain here), a view
        # instead of the index array's copy
        vi = self._vi
        contiguous = len(vi) > 0 and np.array_equal(vi, np.arange(vi[0], vi[0] + len(vi)))
        self._v_columns: slice | np.ndarray = (
            slice(int(vi[0]), int(vi[0]) + len(vi)) if contiguous else vi
        )

    def _set(self, q_chain: Array) -> None:
        q_chain = np.asarray(q_chain, dtype=float)
        if q_chain.shape != (self.chain.dof,):
            raise ConfigurationError(
                f"expected {self.chain.dof} joint positions, got shape {q_chain.shape}"
            )
        self._q[self._qi] = q_chain
        pin.forwardKinematics(self.model, self.data, self._q)
        pin.updateFramePlacement(self.model, self.data, self.chain.tip_frame_id)

    def pose(self, q_chain: Array) -> Array:
        """T_root_tip (4, 4) at the chain configuration."""
        self._set(q_chain)
        T_world_tip = np.asarray(self.data.oMf[self.chain.tip_frame_id].homogeneous)
        T = np.eye(4)
        T[:3, :3] = self._R_root_world @ T_world_tip[:3, :3]
        T[:3, 3] = self._R_root_world @ (T_world_tip[:3, 3] - self._T_world_root[:3, 3])
        return T

    def tip_and_jacobian(self, q_chain: Array) -> tuple[Array, Array]:
        """The tip position (3,) and the (3, dof) linear Jacobian, in the root frame, from
        one kinematics pass (``pose`` and ``jacobian`` take one each, and the Jacobian's
        own)."""
        q_chain = np.asarray(q_chain, dtype=float)
        if q_chain.shape != (self.chain.dof,):
            raise ConfigurationError(
                f"expected {self.chain.dof} joint positions, got shape {q_chain.shape}"
            )
        self._q[self._qi] = q_chain
        J = self._frame_jacobian()  # its kinematics pass places the joints
        p = pin.updateFramePlacement(self.model, self.data, self.chain.tip_frame_id).translation
        tip = self._R_root_world @ (p - self._p_world_root)
        return tip, self._R_root_world @ J[:3, self._v_columns]

    def _frame_jacobian(self) -> Array:
        """The tip frame's Jacobian (6, nv) at the model's configuration, world axes."""
        return np.asarray(
            pin.computeFrameJacobian(
                self.model,
                self.data,
                self._q,
                self.chain.tip_frame_id,
                pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
            )
        )

    def jacobian(self, q_chain: Array) -> Array:
        """(6, dof) Jacobian [linear; angular] of the tip frame's origin, in root axes."""
        self._set(q_chain)
        J = self._frame_jacobian()[:, self._vi]
        out = np.empty_like(J)
        out[:3] = self._R_root_world @ J[:3]
        out[3:] = self._R_root_world @ J[3:]
        return out
