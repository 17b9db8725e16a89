"""How the contact sites are held: two strategies behind one interface.

* ``FreeSites``: no hand (object-only requests, as in the paper's Fig. 4): every contact is
  bounded by the unit normal force, a migration is always followed, nothing limits the reach.
* ``HandSites``: each site is held by a fingertip of a hand: the capability sets come from
  the fingers' weighted PCAs at their joints, a migration or hand move is followed by
  re-solving the fingers onto the sites (differential IK seeded from the workspace model),
  and a migrating site may only go where its finger can follow (joint limits, workspace
  field).

The prerogatives and the Conditioning agent ask the strategy, never whether there is a hand.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from robot_models.arrays import Array
from robot_models.contact import PointContact
from robot_models.hand import Hand
from robot_models.transforms import inverse
from robot_models.workspace import WorkspaceModel
from solvers.errors import SubproblemError
from solvers.programs.status import SolverOptions
from solvers.society.counter import SolveCounter
from solvers.society.state import GraspState
from solvers.subproblems.contact_system import (
    ContactSystem,
    fingertip_system,
    from_contacts,
    nominal_sigma,
    object_only_system,
    torque_polytope,
)
from solvers.subproblems.hand_gradient import CapabilityDerivative, capability_derivative
from solvers.subproblems.ik import DifferentialIK, IKResult, finger_ik
from solvers.subproblems.reach import FingerReach


class Holding(ABC):
    """The sites' holders: what a contact can apply, and what a step of the sites can be."""

    @abstractmethod
    def system(self, state: GraspState, contacts: list[PointContact]) -> ContactSystem:
        """The contact system of the state's contacts (capability sets included)."""

    def grip_system(self, state: GraspState, contacts: list[PointContact]) -> ContactSystem:
        """The contact system whose capability sets bound the grip forces in newtons."""
        return self.system(state, contacts)

    @abstractmethod
    def follow(self, candidate: GraspState, T_world_palm: Array | None) -> GraspState | None:
        """The candidate sites held from hand pose ``T_world_palm``, or None when they cannot be."""

    @abstractmethod
    def reach(self, state: GraspState, i: int, field_floor: float) -> FingerReach | None:
        """The linearized limits on moving site i (None: it moves freely)."""


class FreeSites(Holding):
    """Point contacts without a hand, each bounded by f_n <= ``force_limit`` (the paper's
    unit normal force, in task units); their grip forces are bounded by ``grip_limit`` [N]
    (None: unbounded, as nothing says what could press)."""

    def __init__(self, force_limit: float, grip_limit: float | None = None) -> None:
        self.force_limit = force_limit
        self.grip_limit = grip_limit

    def system(self, state: GraspState, contacts: list[PointContact]) -> ContactSystem:
        return object_only_system(contacts, self.force_limit)

    def grip_system(self, state: GraspState, contacts: list[PointContact]) -> ContactSystem:
        return free_grip_system(contacts, self.grip_limit)

    def follow(self, candidate: GraspState, T_world_palm: Array | None) -> GraspState | None:
        return candidate

    def reach(self, state: GraspState, i: int, field_floor: float) -> FingerReach | None:
        return None


def free_grip_system(contacts: Sequence[PointContact], limit: float | None) -> ContactSystem:
    """Point contacts whose normal force is bounded by ``limit`` [N], or unbounded (None)."""
    if limit is not None:
        return object_only_system(contacts, limit)
    unbounded = object_only_system(contacts, 1.0)
    return replace(unbounded, A=np.zeros_like(unbounded.A))


def hand_grip_system(
    hand: Hand,
    contacts: Sequence[PointContact],
    fingers: Sequence[str],
    joints: Sequence[Array],
    R_object_palm: Array,
    force_limit: float,
    sigma_refs: Sequence[float],
) -> ContactSystem:
    """The fingers' physical capability for grip forces: joint torques |J^T F| <= tau_max
    with tau_max = force_limit sigma_ref [N m], unweighted (the joint-limit weight W is the
    planner's preference for mid-range joints, not a limit of the motors)."""
    B, b = [], []
    for c, name, q, ref in zip(contacts, fingers, joints, sigma_refs, strict=True):
        J = hand.finger(name).jacobian(q)
        Bi, bi = torque_polytope(J, 1.0, R_object_palm, c, force_limit * ref)
        B.append(Bi)
        b.append(bi)
    return from_contacts(contacts, "torque", B=B, b=b)


class HandSites(Holding):
    """Sites held by the fingertips of ``hand``; ``workspaces`` seed the fingers' IK."""

    def __init__(
        self,
        hand: Hand,
        workspaces: Mapping[str, WorkspaceModel],
        force_limit: float,
        capability: str,
        virtual_margin: float,
        qp_options: SolverOptions,
        counter: SolveCounter,
    ) -> None:
        self.hand = hand
        self.workspaces = workspaces
        self.force_limit = force_limit  # [N] the hand spec's, scaling every capability set
        self.capability = capability
        self.virtual_margin = virtual_margin  # [m]
        self.qp_options = qp_options
        self.counter = counter
        self._ik: dict[int, DifferentialIK] = {}
        self._sigma_ref: dict[str, float] = {}

    @staticmethod
    def _pose(state: GraspState) -> Array:
        if state.T_world_palm is None:
            raise SubproblemError("a state held by a hand needs its hand pose")
        return state.T_world_palm

    def sigma_ref(self, finger: str) -> float:
        """The finger's largest singular value at nominal: the capability ellipsoid's scale."""
        if finger not in self._sigma_ref:
            self._sigma_ref[finger] = nominal_sigma(self.hand.finger(finger))
        return self._sigma_ref[finger]

    def _held(self, state: GraspState) -> tuple[list[str], Array, list[float]]:
        """The sites' fingers, the palm's rotation in the object frame, their sigma_ref."""
        R_object_palm = state.surface.pose[:3, :3].T @ self._pose(state)[:3, :3]
        names = [s.finger for s in state.sites]
        return names, R_object_palm, [self.sigma_ref(n) for n in names]

    def system(self, state: GraspState, contacts: list[PointContact]) -> ContactSystem:
        names, R_object_palm, sigmas = self._held(state)
        fingers = [self.hand.finger(n) for n in names]
        joints = [state.joints[n] for n in names]
        return fingertip_system(
            contacts, fingers, joints, R_object_palm, self.force_limit, sigmas, self.capability
        )

    def grip_system(self, state: GraspState, contacts: list[PointContact]) -> ContactSystem:
        names, R_object_palm, sigmas = self._held(state)
        joints = [state.joints[n] for n in names]
        return hand_grip_system(
            self.hand, contacts, names, joints, R_object_palm, self.force_limit, sigmas
        )

    def twist_derivative(
        self, state: GraspState, contacts: list[PointContact]
    ) -> CapabilityDerivative:
        """The capability sets' derivative with respect to the hand twist, the fingers
        following by the minimum-norm differential IK (``hand_gradient``)."""
        names, R_object_palm, sigmas = self._held(state)
        fingers = [self.hand.finger(n) for n in names]
        joints = [state.joints[n] for n in names]
        return capability_derivative(
            contacts, fingers, joints, R_object_palm, self.force_limit, sigmas, self.capability
        )

    def follow(self, candidate: GraspState, T_world_palm: Array | None) -> GraspState | None:
        if T_world_palm is None:
            raise SubproblemError("fingers follow from a hand pose")
        solved = self.solve_fingers(candidate, T_world_palm)
        return None if solved is None else candidate.with_hand(T_world_palm, solved[0])

    def reach(self, state: GraspState, i: int, field_floor: float) -> FingerReach:
        """A migration of site i by (d1, d2) along its tangents moves the fingertip-sphere
        centre by (I + rho S) [t1 t2] (d1, d2) (S the shape operator, rho the tip radius plus
        the virtual margin); the finger's joints and workspace field must follow it.
        ``field_floor`` is the least field value allowed, as a fraction of the best."""
        site = state.sites[i]
        f = self.hand.finger(site.finger)
        q = state.joints[site.finger]
        sp = site.point
        rho = f.tip_radius + self.virtual_margin
        R_palm_object = self._pose(state)[:3, :3].T @ state.surface.pose[:3, :3]
        M = R_palm_object @ (np.eye(3) + rho * sp.shape_operator) @ sp.tangents.T
        ws = self.workspaces.get(site.finger)
        grad, fval, floor = None, 0.0, 0.0
        if ws is not None:
            tip = f.fingertip(q)
            value, gradient = ws.field_and_gradient(tip)
            grad, fval = gradient[0], float(value[0])
            floor = field_floor * float(ws.index.max())
        return FingerReach(f.jacobian(q), q, f.lower, f.upper, M, grad, fval, min(floor, fval))

    # --- fingers onto their sites -------------------------------------------------------
    def tip_target(self, state: GraspState, i: int, T_world_palm: Array) -> Array:
        """Palm-frame fingertip-centre target of site i: the site pushed out along its
        normal by the fingertip radius plus the virtual-object margin [m]."""
        p, n = state.site_world(i)
        r = self.hand.finger(state.sites[i].finger).tip_radius + self.virtual_margin
        x = p + r * n
        T_palm_world = inverse(T_world_palm)
        return T_palm_world[:3, :3] @ x + T_palm_world[:3, 3]

    def solve_finger(self, finger: str, target: Array, current: Array | None) -> IKResult:
        """IK from the workspace model's best configuration for the target's bin (falling back
        to the current joints); the seed is already best-conditioned for the bin."""
        f = self.hand.finger(finger)
        if f.dof not in self._ik:
            self._ik[f.dof] = DifferentialIK(f.dof, 3, self.qp_options)
        ik = self._ik[f.dof]
        seeds = []
        ws = self.workspaces.get(finger)
        if ws is not None:
            s = ws.seed(target)
            if s is not None:
                seeds.append(s)
        if current is not None:
            seeds.append(current)
        if not seeds:
            seeds.append(f.nominal)
        best: IKResult | None = None
        for seed in seeds:
            res = finger_ik(
                f, target, q0=seed, condition=False, solver=ik, tol=1e-7, max_iterations=50
            )
            self.counter.solves += res.iterations
            self.counter.solve_time_s += res.info.solve_time_s * res.iterations
            if res.converged:
                return res
            if best is None or res.position_error < best.position_error:
                best = res
        if best is None:
            raise SubproblemError("no IK seed")
        return best

    def solve_fingers(
        self, state: GraspState, T_world_palm: Array
    ) -> tuple[dict[str, Array], float] | None:
        """Joints putting every finger on its site from hand pose T_world_palm, or None when
        some finger cannot reach; also the largest tip error [m]."""
        joints = dict(state.joints)  # idle fingers (holding no site) keep their joints
        worst = 0.0
        for i, site in enumerate(state.sites):
            target = self.tip_target(state, i, T_world_palm)
            res = self.solve_finger(site.finger, target, state.joints.get(site.finger))
            if not res.converged:
                return None
            joints[site.finger] = res.q
            worst = max(worst, res.position_error)
        return joints, worst
