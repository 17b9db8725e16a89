"""An arm loaded from a URDF and its spec: the chain from its base frame to its flange."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from robot_models.chain import KinematicChain
from robot_models.chain_evaluator import ChainEvaluator
from robot_models.conditioning import Conditioning, conditioning
from robot_models.errors import SpecError
from robot_models.hand import nominal_configuration, require_fixed_to_root
from robot_models.spec import ArmSpec, load_spec, resolve_urdf_path
from robot_models.urdf import load_model, urdf_digest


class Arm:
    """Flange pose T_base_flange, its 6 x n Jacobian [v; w] in base axes, and conditioning.

    Joints of the URDF outside the base-to-flange chain (a gripper's, say) stay at nominal.
    """

    def __init__(self, urdf_xml: str, spec: ArmSpec) -> None:
        self.spec = spec
        self.urdf_xml = urdf_xml
        self.digest = urdf_digest(urdf_xml)
        self.model = load_model(urdf_xml)
        require_fixed_to_root(self.model, spec.base_frame, "base")
        self.q_full_nominal = nominal_configuration(self.model, spec.nominal)
        self.chain = KinematicChain(self.model, spec.base_frame, spec.flange_frame)
        self._eval = ChainEvaluator(self.model, self.chain, self.q_full_nominal)
        self.nominal = self.q_full_nominal[self.chain.q_indices]
        self.lower = self.chain.lower
        self.upper = self.chain.upper

    @classmethod
    def from_files(cls, urdf_path: str | Path, spec_path: str | Path) -> Arm:
        spec = load_spec(spec_path)
        if not isinstance(spec, ArmSpec):
            raise SpecError(f"{spec_path} is a hand spec, not an arm spec")
        return cls(Path(urdf_path).read_text(encoding="utf-8"), spec)

    @classmethod
    def from_spec(cls, spec: ArmSpec) -> Arm:
        return cls(resolve_urdf_path(spec).read_text(encoding="utf-8"), spec)

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def dof(self) -> int:
        return self.chain.dof

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.chain.joint_names

    def flange_pose(self, q: ArrayLike) -> Array:
        """T_base_flange (4, 4) [m]."""
        return self._eval.pose(np.asarray(q, float))

    def jacobian(self, q: ArrayLike) -> Array:
        """(6, n) Jacobian of the flange: linear velocity of its origin, then angular velocity."""
        return self._eval.jacobian(np.asarray(q, float))

    def conditioning(self, q: ArrayLike) -> Conditioning:
        q = np.asarray(q, float)
        return conditioning(self.jacobian(q), q, self.nominal, self.lower, self.upper)

    def clip(self, q: ArrayLike) -> Array:
        return np.clip(np.asarray(q, float), self.lower, self.upper)
