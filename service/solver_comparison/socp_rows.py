"""The SOCP subproblems (capability, task error, both grasp-force objectives) of one contact
system through every SOCP solver, each against the reference."""

from __future__ import annotations

from functools import partial

import numpy as np

from robot_models.arrays import Array
from service.solver_comparison.collector import Collector
from service.solver_comparison.lineup import REF, Lineup
from service.solver_comparison.timing import ProblemCache, timed
from solvers.subproblems.capability import WrenchCapability
from solvers.subproblems.contact_system import ContactSystem
from solvers.subproblems.grasp_forces import GraspForceOptimization
from solvers.subproblems.task import TaskSet
from solvers.subproblems.task_error import TaskError


def cone_violation(system: ContactSystem, f: Array) -> float:
    """Largest violation of the friction cones and capability sets by forces (n, 3)."""
    v = np.maximum(np.hypot(f[:, 1], f[:, 2]) - system.friction * f[:, 0], 0.0)
    if system.kind == "ellipsoid":
        cap = np.maximum(np.linalg.norm(np.einsum("nij,nj->ni", system.A, f), axis=1) - 1, 0)
    else:
        cap = np.array(
            [np.max(np.abs(B @ fi) - b) for B, b, fi in zip(system.B, system.b, f, strict=True)]
        ).clip(0)
    return float(max(v.max(initial=0), cap.max(initial=0)))


def socp_rows(
    col: Collector,
    cache: ProblemCache,
    label_n: int,
    system: ContactSystem,
    tasks: TaskSet,
    rng: np.random.Generator,
    solvers: Lineup,
) -> None:
    """Rows labelled with ``label_n`` contacts, for a random direction and a balanceable load."""
    key = system.shape_key
    d = rng.normal(size=6)
    w = system.wrench(np.tile([0.3, 0.0, 0.0], (system.n, 1))) * 0.5  # a balanceable load
    ref_cap = WrenchCapability(key, REF).solve(system, d)
    ref_err = TaskError(key, tasks.size, REF).solve(system, tasks)
    ref_gf = {
        o: GraspForceOptimization(key, o, REF).solve(system, w)
        for o in ("min_internal", "max_margin")
    }
    for name, opt in solvers:
        cap = cache.get("cap", opt, key, partial(WrenchCapability, key, opt))
        res, s = timed(partial(cap.solve, system, d))
        u = d / np.linalg.norm(d)
        ok = res.info.status.usable
        viol = (
            max(
                cone_violation(system, res.forces),
                float(np.linalg.norm(system.wrench(res.forces) - res.value * u)),
            )
            if ok
            else np.nan
        )
        col.add(
            "capability",
            name,
            label_n,
            s,
            res.info.iterations,
            str(res.info.status),
            abs(res.value - ref_cap.value) if ok else np.nan,
            viol,
        )
        te = cache.get("te", opt, (key, tasks.size), partial(TaskError, key, tasks.size, opt))
        err, s = timed(partial(te.solve, system, tasks))
        ok = err.info.status.usable
        viol = max(cone_violation(system, f) for f in err.forces) if ok else np.nan
        col.add(
            "task_error",
            name,
            label_n,
            s,
            err.info.iterations,
            str(err.info.status),
            abs(err.error - ref_err.error) if ok else np.nan,
            viol,
        )
        for o, ref in ref_gf.items():
            gf = cache.get(o, opt, key, partial(GraspForceOptimization, key, o, opt))
            forces, s = timed(partial(gf.solve, system, w))
            ok = forces.info.status.usable and ref.info.status.usable
            if o == "min_internal":
                gap = abs(float(np.sum(forces.forces**2)) - float(np.sum(ref.forces**2)))
            else:
                gap = abs(forces.margin - ref.margin)
            viol = (
                max(
                    cone_violation(system, forces.forces),
                    float(np.linalg.norm(system.wrench(forces.forces) - w)),
                )
                if ok
                else np.nan
            )
            col.add(
                f"grasp_forces/{o}",
                name,
                label_n,
                s,
                forces.info.iterations,
                str(forces.info.status),
                gap if ok else np.nan,
                viol,
            )
