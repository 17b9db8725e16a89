"""A multi-fingered hand loaded from a URDF and its spec; one Finger per spec finger."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from robot_models.chain import KinematicChain
from robot_models.chain_evaluator import ChainEvaluator
from robot_models.conditioning import (
    Conditioning,
    conditioning,
    joint_limit_weight,
    manipulability_index,
)
from robot_models.errors import SpecError
from robot_models.memo import remember
from robot_models.mesh_references import localize
from robot_models.spec import FingerSpec, HandSpec, load_spec, resolve_urdf_path
from robot_models.urdf import frame_id, load_model, urdf_digest

# How many configurations each finger remembers the kinematics and conditioning of: the
# planner evaluates a finger again at the joints its IK has just reached (the contact
# system, the trajectory's record, the next step's reach), and these give the same numbers.
MEMO_SIZE = 8


def nominal_configuration(model: pin.Model, nominal: Mapping[str, float]) -> Array:
    """Full q: the spec's nominal joints, mid-range for the others (0 where unbounded)."""
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    q = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)
    q = np.where(np.abs(q) > 1e6, 0.0, q)
    for name, value in nominal.items():
        if not model.existJointName(name):
            raise SpecError(f"nominal names joint {name!r}, which the URDF lacks")
        jm = model.joints[model.getJointId(name)]
        if jm.nq != 1:
            raise SpecError(f"nominal joint {name!r} is not a 1-dof joint")
        q[jm.idx_q] = value
    return np.asarray(q, dtype=float)


def require_fixed_to_root(model: pin.Model, frame: str, role: str) -> int:
    """Frame id of ``frame``, checked to be rigidly attached to the URDF root."""
    fid = frame_id(model, frame)
    if model.frames[fid].parentJoint != 0:
        raise SpecError(f"the {role} frame {frame!r} must be fixed to the URDF root link")
    return fid


class Finger:
    """One finger: the chain from the palm to the centre of its fingertip sphere.

    Positions are in palm-frame coordinates [m]; Jacobians are 3 x n [m/rad]. The last
    ``MEMO_SIZE`` configurations' fingertip, Jacobian and conditioning are remembered (one
    Pinocchio pass gives tip and Jacobian); like its evaluator, a finger is not to be shared
    between threads.
    """

    def __init__(
        self, spec: FingerSpec, chain: KinematicChain, evaluator: ChainEvaluator, nominal: Array
    ) -> None:
        self.spec = spec
        self.chain = chain
        self._eval = evaluator
        self._kinematics: dict[bytes, tuple[Array, Array]] = {}  # q -> (tip, J), read-only
        self._conditioning: dict[bytes, Conditioning] = {}  # q -> its conditioning
        self.nominal = nominal
        self.lower = chain.lower
        self.upper = chain.upper

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def dof(self) -> int:
        return self.chain.dof

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.chain.joint_names

    @property
    def tip_radius(self) -> float:
        return self.spec.tip_radius

    def _key(self, q: ArrayLike) -> tuple[Array, bytes]:
        q = np.asarray(q, float)
        if q.shape != (self.chain.dof,):  # the evaluator's own error for a wrong shape
            self._eval.pose(q)
        return q, q.tobytes()

    def _tip_jacobian(self, q: ArrayLike) -> tuple[Array, Array]:
        """(tip, J) at q, read-only, from the memo or one kinematics pass."""
        q, key = self._key(q)
        hit = self._kinematics.get(key)
        if hit is None:
            tip, J = self._eval.tip_and_jacobian(q)
            tip.setflags(write=False)
            J.setflags(write=False)
            hit = remember(self._kinematics, key, (tip, J), MEMO_SIZE)
        return hit

    def fingertip(self, q: ArrayLike) -> Array:
        """Fingertip-sphere centre in the palm frame [m]."""
        q, key = self._key(q)
        hit = self._kinematics.get(key)
        if hit is not None:
            return hit[0].copy()
        return self._eval.pose(q)[:3, 3].copy()

    def tip_pose(self, q: ArrayLike) -> Array:
        """T_palm_tip (4, 4): the fingertip frame, whose orientation is the last phalange's."""
        return self._eval.pose(np.asarray(q, float))

    def jacobian(self, q: ArrayLike) -> Array:
        """(3, n) Jacobian of the fingertip centre in palm coordinates."""
        return self._tip_jacobian(q)[1].copy()

    def tip_and_jacobian(self, q: ArrayLike) -> tuple[Array, Array]:
        """``fingertip`` and ``jacobian`` from one kinematics pass (read-only arrays)."""
        return self._tip_jacobian(q)

    def weight(self, q: ArrayLike) -> float:
        """The paper's joint-limit weight W(theta)."""
        return float(joint_limit_weight(q, self.nominal, self.lower, self.upper))

    def conditioning(self, q: ArrayLike) -> Conditioning:
        """PCAs, weight and weighted index at q (its arrays read-only)."""
        q, key = self._key(q)
        hit = self._conditioning.get(key)
        if hit is None:
            hit = conditioning(self._tip_jacobian(q)[1], q, self.nominal, self.lower, self.upper)
            hit.singular_values.setflags(write=False)
            hit.axes.setflags(write=False)
            hit = remember(self._conditioning, key, hit, MEMO_SIZE)
        return hit

    def batch(self, Q: ArrayLike) -> tuple[Array, Array]:
        """Fingertip positions (N, 3) and Jacobians (N, 3, n) of many configurations (numpy)."""
        p, _, J = self.chain.batch_kinematics(np.asarray(Q, float))
        return p, J[:, :3, :]

    def batch_tips(self, Q: ArrayLike) -> Array:
        """Fingertip positions (N, 3) of many configurations, palm frame (numpy, no Jacobian)."""
        return self.chain.batch_tips(np.asarray(Q, float))

    def batch_index(self, Q: ArrayLike) -> tuple[Array, Array]:
        """Fingertip positions (N, 3) and weighted indices (N,) of many configurations."""
        Q = np.atleast_2d(np.asarray(Q, float))
        p, J = self.batch(Q)
        sigma = np.linalg.svd(J, compute_uv=False)
        w = joint_limit_weight(Q, self.nominal, self.lower, self.upper)
        return p, manipulability_index(sigma, w)

    def clip(self, q: ArrayLike) -> Array:
        """q clipped into the joint limits."""
        return np.clip(np.asarray(q, float), self.lower, self.upper)

    def within_limits(self, q: ArrayLike, tol: float = 1e-9) -> bool:
        q = np.asarray(q, float)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))


class Hand:
    """A hand: a Pinocchio model, its palm frame and its fingers (disjoint chains)."""

    def __init__(self, urdf_xml: str, spec: HandSpec, digest: str | None = None) -> None:
        """``digest`` keys caches built from the hand (default: of the URDF text)."""
        self.spec = spec
        self.urdf_xml = urdf_xml
        self.digest = digest or urdf_digest(urdf_xml)
        self.model = load_model(urdf_xml)
        self.palm_frame_id = require_fixed_to_root(self.model, spec.palm_frame, "palm")
        self.q_nominal = nominal_configuration(self.model, spec.nominal)
        self.fingers: dict[str, Finger] = {}
        used: dict[str, str] = {}
        for fs in spec.fingers:
            chain = KinematicChain(self.model, spec.palm_frame, fs.tip_frame)
            for jn in chain.joint_names:
                if jn in used:
                    raise SpecError(
                        f"fingers {used[jn]!r} and {fs.name!r} share joint {jn!r}; "
                        "finger chains must be disjoint"
                    )
                used[jn] = fs.name
            evaluator = ChainEvaluator(self.model, chain, self.q_nominal)
            self.fingers[fs.name] = Finger(fs, chain, evaluator, self.q_nominal[chain.q_indices])

    @classmethod
    def from_files(cls, urdf_path: str | Path, spec_path: str | Path) -> Hand:
        spec = load_spec(spec_path)
        if not isinstance(spec, HandSpec):
            raise SpecError(f"{spec_path} is an arm spec, not a hand spec")
        return cls.from_urdf_file(Path(urdf_path), spec)

    @classmethod
    def from_spec(cls, spec: HandSpec) -> Hand:
        """Load the URDF the spec points to (beside it, or in example-robot-data)."""
        return cls.from_urdf_file(resolve_urdf_path(spec), spec)

    @classmethod
    def from_urdf_file(
        cls, path: Path, spec: HandSpec, package_dirs: tuple[Path, ...] = ()
    ) -> Hand:
        """The hand of a URDF file whose mesh references are relative to its folder or
        ``package://`` ones in ``package_dirs`` (robot_models.mesh_references); the digest
        covers the mesh files too."""
        text, digest, _ = localize(path.read_text(encoding="utf-8"), path.parent, package_dirs)
        return cls(text, spec, digest)

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def finger_names(self) -> tuple[str, ...]:
        return tuple(self.fingers)

    def finger(self, name: str) -> Finger:
        try:
            return self.fingers[name]
        except KeyError:
            raise SpecError(
                f"hand {self.name!r} has no finger {name!r}; fingers: {list(self.fingers)}"
            ) from None

    def configuration(self, joints: Mapping[str, float] | None = None) -> Array:
        """Full q: nominal, overridden by the named joints."""
        q = self.q_nominal.copy()
        for name, value in (joints or {}).items():
            if not self.model.existJointName(name):
                raise SpecError(f"hand {self.name!r} has no joint {name!r}")
            q[self.model.joints[self.model.getJointId(name)].idx_q] = float(value)
        return q

    def finger_joints(self, finger: str, q: ArrayLike) -> dict[str, float]:
        """The finger's joint positions by URDF joint name."""
        f = self.finger(finger)
        return dict(zip(f.joint_names, (float(x) for x in np.asarray(q, float)), strict=True))
