"""The Object Prerogative agent (paper 2.2.4).

It evaluates the task error of the current contact system and migrates the migrating sites
over the surface to reduce it: the migration QP's tangent-plane steps, restricted to what
the hand can follow in its current configuration (each finger's joint limits and its
workspace field), each step re-projected onto the surface and accepted only if the true,
re-solved task error falls by at least ``min_gain`` of itself (a trust-region method: the
region grows on success and halves on
failure). Sites named in ``fixed_contacts`` never move; without a hand the sites migrate
freely. It is satisfied when no step within the smallest trust region lowers the error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robot_models.arrays import Array
from robot_models.contact import PointContact
from solvers.society.grasp_model import GraspModel
from solvers.society.state import GraspState, Site
from solvers.subproblems.migration import ObjectMigration, residual_jacobians
from solvers.subproblems.task_error import TaskErrorResult


@dataclass(frozen=True)
class ObjectStep:
    state: GraspState
    error: TaskErrorResult
    accepted: bool


class ObjectPrerogative:
    def __init__(
        self,
        model: GraspModel,
        trust: float = 0.004,
        min_trust: float = 2e-4,
        max_trust: float = 0.01,
        tol: float = 1e-7,
        field_floor: float = 0.05,
        min_gain: float = 1e-3,
    ):
        self.model = model
        self.trust, self.min_trust, self.max_trust = trust, min_trust, max_trust
        self.tol = tol
        self.min_gain = min_gain  # a step must lower the error by this fraction (stall guard)
        self.field_floor = field_floor  # fraction of the finger's best field value
        self._qp: dict[tuple[int, ...], ObjectMigration] = {}

    def migrating(self, state: GraspState) -> list[int]:
        return [i for i, s in enumerate(state.sites) if not s.fixed]

    def step(self, state: GraspState, current: TaskErrorResult) -> ObjectStep:
        """One accepted migration, or the state unchanged with ``accepted`` False."""
        moving = self.migrating(state)
        if not moving or current.error <= self.tol or not current.info.status.usable:
            return ObjectStep(state, current, False)
        model = self.model
        contacts = model.contacts(state)
        dG = np.stack([c.derivative_wrench_matrices() for c in contacts])
        D = residual_jacobians(current, dG, moving)
        reach = [model.holding.reach(state, i, self.field_floor) for i in moving]
        dofs = tuple(0 if r is None else r.dof for r in reach)
        if dofs not in self._qp:
            self._qp[dofs] = ObjectMigration(dofs, model.settings.qp_options)
        qp = self._qp[dofs]
        while self.trust >= self.min_trust:
            st = qp.solve(current.residuals, D, reach, self.trust)
            model.counter.add(st.info)
            if not st.info.status.usable:
                self.trust /= 2
                continue
            candidate = self._apply(state, contacts, moving, st.steps)
            if candidate is not None:
                err = model.error(candidate)
                if err.info.status.usable and err.error < current.error * (1 - self.min_gain):
                    self.trust = min(self.trust * 1.5, self.max_trust)
                    return ObjectStep(candidate, err, True)
            self.trust /= 2
        return ObjectStep(state, current, False)

    def _apply(
        self, state: GraspState, contacts: list[PointContact], moving: list[int], steps: Array
    ) -> GraspState | None:
        sites = list(state.sites)
        for k, i in enumerate(moving):
            sp = contacts[i].point
            moved = state.surface.project(sp.position + steps[k, 0] * sp.t1 + steps[k, 1] * sp.t2)
            sites[i] = Site(sites[i].finger, moved, sites[i].fixed)
        # A finger that cannot follow returns None: the hand's reach bounds the object's wish.
        return self.model.holding.follow(state.with_sites(tuple(sites)), state.T_world_palm)
