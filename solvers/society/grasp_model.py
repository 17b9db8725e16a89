"""What the prerogatives share to evaluate a state: the hand and its workspace models, the
task set and load, the plan settings, and the subproblems, built once per problem shape.

It turns a GraspState into a ContactSystem (capability sets from the fingers' weighted PCAs
at their joints, or the unit-normal bound without a hand), evaluates the task error, and
re-solves the fingers onto the sites with the differential IK seeded from the workspace
model. It counts every solve and the time spent inside the solvers.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robot_models.arrays import Array
from robot_models.contact import PointContact
from robot_models.hand import Hand
from robot_models.transforms import inverse
from robot_models.workspace import WorkspaceModel
from solvers.programs.status import SolveInfo, SolverOptions, SolveStatus
from solvers.society.state import GraspState
from solvers.subproblems.contact_system import (
    ContactSystem,
    fingertip_system,
    from_contacts,
    nominal_sigma,
    normal_force_bound,
)
from solvers.subproblems.ik import DifferentialIK, IKResult, finger_ik
from solvers.subproblems.task import TaskSet
from solvers.subproblems.task_error import TaskError, TaskErrorResult


@dataclass(frozen=True)
class PlanSettings:
    friction: float = 0.5
    torque_scale: float = 0.0508  # [m]
    force_limit: float = 1.0  # [N] per contact without a hand (the paper's unit normal)
    capability: str = "ellipsoid"  # or "torque"
    virtual_margin: float = 0.003  # [m] the virtual object's extra radius
    error_model: str = "socp"
    options: SolverOptions = field(default_factory=SolverOptions)
    # QPs through Clarabel too: OSQP is faster on the migration QP but was inaccurate on the
    # hand-step QP's coupled equality rows (docs/solvers.md).
    qp_options: SolverOptions = field(default_factory=SolverOptions)
    # The task error's second solver, used when the first reports a numerical fault
    # (error or inaccurate): SCS through cvxpy, a different algorithm (first-order).
    fallback: SolverOptions | None = field(
        default_factory=lambda: SolverOptions(solver="scs", backend="cvxpy", tolerance=1e-7)
    )


@dataclass
class SolveCounter:
    solves: int = 0
    solve_time_s: float = 0.0

    def add(self, info: SolveInfo) -> None:
        self.solves += 1
        self.solve_time_s += info.solve_time_s


class GraspModel:
    def __init__(
        self,
        hand: Hand | None,
        workspaces: dict[str, WorkspaceModel],
        tasks: TaskSet,
        load: Array,
        settings: PlanSettings,
    ) -> None:
        self.hand = hand
        self.workspaces = workspaces
        self.tasks = tasks
        self.load = load
        self.settings = settings
        self.counter = SolveCounter()
        self.fallbacks = 0  # task-error solves retried with the fallback solver
        self._task_error: dict[tuple[object, ...], TaskError] = {}
        self._ik: dict[int, DifferentialIK] = {}
        self._sigma_ref: dict[str, float] = {}

    # --- contacts and their system ------------------------------------------------------
    def contacts(self, state: GraspState) -> list[PointContact]:
        L, mu = self.settings.torque_scale, self.settings.friction
        return [PointContact(s.point, mu, L) for s in state.sites]

    def sigma_ref(self, finger: str) -> float:
        """The finger's largest singular value at nominal: the capability ellipsoid's scale."""
        if finger not in self._sigma_ref:
            assert self.hand is not None
            self._sigma_ref[finger] = nominal_sigma(self.hand.finger(finger))
        return self._sigma_ref[finger]

    def system(
        self, state: GraspState, contacts: list[PointContact] | None = None
    ) -> ContactSystem:
        contacts = contacts if contacts is not None else self.contacts(state)
        if self.hand is None or state.T_world_palm is None:
            A = np.stack([normal_force_bound(self.settings.force_limit) for _ in contacts])
            return from_contacts(contacts, "ellipsoid", A=A)
        R_object_palm = state.surface.pose[:3, :3].T @ state.T_world_palm[:3, :3]
        names = [s.finger for s in state.sites]
        return fingertip_system(
            contacts,
            [self.hand.finger(n) for n in names],
            [state.joints[n] for n in names],
            R_object_palm,
            self.hand.spec.force_limit,
            [self.sigma_ref(n) for n in names],
            self.settings.capability,
        )

    def error(self, state: GraspState) -> TaskErrorResult:
        system = self.system(state)
        key = system.shape_key
        if key not in self._task_error:
            self._task_error[key] = TaskError(
                key, self.tasks.size, self.settings.options, model=self.settings.error_model
            )
        res = self._task_error[key].solve(system, self.tasks)
        self.counter.add(res.info)
        if res.info.status in (SolveStatus.ERROR, SolveStatus.INACCURATE) and (
            self.settings.fallback is not None
        ):
            # A numerical fault: the same problem once more through the fallback solver.
            fkey = ("fallback", *key)
            if fkey not in self._task_error:
                self._task_error[fkey] = TaskError(
                    key, self.tasks.size, self.settings.fallback, model=self.settings.error_model
                )
            again = self._task_error[fkey].solve(system, self.tasks)
            self.counter.add(again.info)
            self.fallbacks += 1
            if again.info.status.usable and (
                not res.info.status.usable or again.info.status == SolveStatus.OPTIMAL
            ):
                return again
        return res

    # --- fingers onto their sites -------------------------------------------------------
    def tip_target(self, state: GraspState, i: int, T_world_palm: Array) -> Array:
        """Palm-frame fingertip-centre target of site i: the site pushed out along its
        normal by the fingertip radius plus the virtual-object margin."""
        assert self.hand is not None
        p, n = state.site_world(i)
        r = self.hand.finger(state.sites[i].finger).tip_radius + self.settings.virtual_margin
        x = p + r * n
        return inverse(T_world_palm)[:3, :3] @ x + inverse(T_world_palm)[:3, 3]

    def solve_finger(self, finger: str, target: Array, current: Array | None) -> IKResult:
        """IK from the workspace model's best configuration for the target's bin (falling back
        to the current joints); the seed is already best-conditioned for the bin."""
        assert self.hand is not None
        f = self.hand.finger(finger)
        if f.dof not in self._ik:
            self._ik[f.dof] = DifferentialIK(f.dof, 3, self.settings.qp_options)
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
        assert best is not None
        return best

    def solve_fingers(
        self,
        state: GraspState,
        T_world_palm: Array,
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

    def log_conditioning(self, state: GraspState) -> float:
        """sum_i log(max(index_i, tiny)) of the fingers holding sites (the hand's measure)."""
        assert self.hand is not None
        total = 0.0
        for site in state.sites:
            idx = self.hand.finger(site.finger).conditioning(state.joints[site.finger]).index
            total += float(np.log(max(idx, 1e-300)))
        return total
