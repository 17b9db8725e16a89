"""The QP subproblems (object migration, hand step, a differential-IK step) sized for one
contact system through every QP solver, each against the reference."""

from __future__ import annotations

from functools import partial

import numpy as np

from robot_models.arrays import Array
from robot_models.contact import PointContact
from service.solver_comparison.collector import Collector
from service.solver_comparison.instances import random_reach
from service.solver_comparison.lineup import REF, Lineup
from service.solver_comparison.timing import ProblemCache, timed
from solvers.programs.status import SolveInfo, SolverOptions
from solvers.subproblems.contact_system import ContactSystem
from solvers.subproblems.differential_ik import DifferentialIK, IKStepResult
from solvers.subproblems.hand_step import HandStep, HandStepResult
from solvers.subproblems.migration import MigrationStep, ObjectMigration, residual_jacobians
from solvers.subproblems.reach import FingerReach
from solvers.subproblems.task import TaskSet
from solvers.subproblems.task_error import TaskError

MIGRATION_BOUND = 0.003  # [m] per contact step
HAND_BOUND = np.array([0.005] * 3 + [0.05] * 3)  # palm twist bounds ([m], [rad])


def reach_violation(
    steps: Array,
    bound: float | Array,
    reach: list[FingerReach],
    joint_steps: tuple[Array, ...],
    followed: list[Array],
) -> float:
    """Largest violation of the step bounds, of each finger following its step variables
    (J dq = M s) and of the joint limits."""
    v = float(np.max(np.abs(steps) - bound, initial=0.0))
    for rr, dq, st in zip(reach, joint_steps, followed, strict=True):
        v = max(
            v,
            float(np.linalg.norm(rr.J @ dq - rr.M @ st)),
            float(np.max(np.maximum(rr.lower - dq, dq - rr.upper), initial=0.0)),
        )
    return max(v, 0.0)


def qp_rows(
    col: Collector,
    cache: ProblemCache,
    label_n: int,
    system: ContactSystem,
    contacts: list[PointContact],
    tasks: TaskSet,
    rng: np.random.Generator,
    solvers: Lineup,
) -> None:
    """Rows labelled with ``label_n`` contacts: every contact migrates with a random finger,
    the hand steps with random fingers, one random 4-joint IK step."""
    n = system.n
    r0 = TaskError(system.shape_key, tasks.size).solve(system, tasks)
    D = residual_jacobians(
        r0, np.stack([c.derivative_wrench_matrices() for c in contacts]), list(range(n))
    )
    reach2 = random_reach(rng, n, 2)
    reach6 = random_reach(rng, n, 6)
    A = rng.normal(size=(6, 6))
    H, g = A.T @ A + 0.1 * np.eye(6), rng.normal(size=6)
    J, e, q = rng.normal(size=(3, 4)) * 0.05, rng.normal(size=3) * 1e-3, np.zeros(4)
    lo, hi = -0.3 * np.ones(4), 0.3 * np.ones(4)

    def mig(opt: SolverOptions) -> MigrationStep:
        m = cache.get("mig", opt, (n,), lambda: ObjectMigration([4] * n, opt))
        return m.solve(r0.residuals, D, reach2, MIGRATION_BOUND)

    def hs(opt: SolverOptions) -> HandStepResult:
        h = cache.get("hs", opt, (n,), lambda: HandStep([4] * n, opt))
        return h.solve(H, g, reach6, 0.005, 0.05)

    def ik(opt: SolverOptions) -> IKStepResult:
        k = cache.get("ik", opt, (4,), lambda: DifferentialIK(4, 3, opt))
        return k.step(J, e, q, lo, hi, 0.2, 1e-6, closed_form=False)

    ref_mig, ref_hs, ref_ik = mig(REF), hs(REF), ik(REF)

    def ik_objective(res: IKStepResult) -> float:
        return float(np.sum((J @ res.x - e) ** 2))

    def mig_scores(res: MigrationStep) -> tuple[float, float]:
        if not res.info.status.usable:
            return np.nan, np.nan
        gap = abs(float(res.predicted_error) - float(ref_mig.predicted_error))
        steps = res.steps.reshape(-1)
        return gap, reach_violation(
            steps, MIGRATION_BOUND, reach2, res.joint_steps, list(res.steps)
        )

    def hs_scores(res: HandStepResult) -> tuple[float, float]:
        if not res.info.status.usable:
            return np.nan, np.nan
        gap = abs(float(res.predicted_change) - float(ref_hs.predicted_change))
        return gap, reach_violation(res.twist, HAND_BOUND, reach6, res.joint_steps, [res.twist] * n)

    def ik_scores(res: IKStepResult) -> tuple[float, float]:
        if not res.info.status.usable:
            return np.nan, np.nan
        x = res.x
        return abs(ik_objective(res) - ik_objective(ref_ik)), float(
            max(np.max(lo - x), np.max(x - hi), 0.0)
        )

    def add(
        sub: str, solver: str, info: SolveInfo, seconds: float, scores: tuple[float, float]
    ) -> None:
        col.add(sub, solver, label_n, seconds, info.iterations, str(info.status), *scores)

    for name, opt in solvers:
        m, s = timed(partial(mig, opt))
        add("migration_qp", name, m.info, s, mig_scores(m))
        h, s = timed(partial(hs, opt))
        add("hand_step_qp", name, h.info, s, hs_scores(h))
        k, s = timed(partial(ik, opt))
        add("ik_qp_step", name, k.info, s, ik_scores(k))
