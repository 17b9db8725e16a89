"""Median time of each convex subproblem, fast path vs cvxpy, against the bare solver.

For 1, 2, 4, 8 and 16 contacts (random contacts on a sphere or the paper's cylinder, random
ellipsoid capability sets, a 12-wrench task set) every subproblem is re-solved many times
with fresh data. "bare" is the solver's own solve call alone on the fast path (Clarabel's
``solve()``, OSQP's ``solve()``), "fast" the whole fast-path call (data written into the
prebuilt matrices, update, solve, unpacking), "cvxpy" the DPP re-solve of the same problem
(Clarabel for SOCPs, OSQP for QPs). All in one process, one run: compare within a row.

    python benchmarks/subproblems.py [--sizes 1 2 4 8 16] [--repeat 200] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from types import SimpleNamespace

import numpy as np

from service.solver_comparison.instances import random_grasp, random_reach
from solvers.programs.status import SolverOptions
from solvers.subproblems.capability import WrenchCapability
from solvers.subproblems.grasp_forces import GraspForceOptimization
from solvers.subproblems.hand_step import HandStep
from solvers.subproblems.migration import ObjectMigration, residual_jacobians
from solvers.subproblems.task import task_set
from solvers.subproblems.task_error import TaskError

L = 0.0508


def measure(call: Callable[[], object], bare: Callable[[object], float], repeat: int):
    call()  # build / warm up
    total, inner = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = call()
        total.append(time.perf_counter() - t0)
        inner.append(bare(out))
    return float(np.median(total)), float(np.median(inner))


def bench_size(n: int, repeat: int, rng: np.random.Generator) -> list[dict]:
    systems = [random_grasp(rng, n) for _ in range(8)]
    T = task_set(np.full(6, 0.8), rng.normal(size=6) * 0.2)
    d = rng.normal(size=6)
    fast_socp = SolverOptions()
    cvx_socp = SolverOptions(backend="cvxpy")
    fast_qp = SolverOptions(solver="osqp", tolerance=1e-6)
    cvx_qp = SolverOptions(solver="osqp", backend="cvxpy", tolerance=1e-6)
    key = systems[0][0].shape_key
    cycle = iter(range(10**9))

    def pick():
        return systems[next(cycle) % len(systems)]

    rows = []

    def add(name, make_fast, make_cvx, bare_of=lambda r: r.info.solve_time_s):
        fast = measure(make_fast, bare_of, repeat)
        cvx = measure(make_cvx, bare_of, max(repeat // 5, 10))
        rows.append(
            {
                "subproblem": name,
                "contacts": n,
                "fast_ms": 1e3 * fast[0],
                "bare_ms": 1e3 * fast[1],
                "cvxpy_ms": 1e3 * cvx[0],
                "fast_over_bare": fast[0] / fast[1],
                "cvxpy_over_bare": cvx[0] / fast[1],
            }
        )

    cap_f, cap_c = WrenchCapability(key, fast_socp), WrenchCapability(key, cvx_socp)
    add("capability", lambda: cap_f.solve(pick()[0], d), lambda: cap_c.solve(pick()[0], d))
    te_f, te_c = TaskError(key, T.size, fast_socp), TaskError(key, T.size, cvx_socp)
    add("task_error", lambda: te_f.solve(pick()[0], T), lambda: te_c.solve(pick()[0], T))
    w = np.array([0.0, 0.0, 0.05, 0.0, 0.0, 0.0])
    for obj in ("min_internal", "max_margin"):
        g_f = GraspForceOptimization(key, obj, fast_socp)
        g_c = GraspForceOptimization(key, obj, cvx_socp)
        add(
            f"grasp_forces/{obj}",
            lambda g=g_f: g.solve(pick()[0], w),
            lambda g=g_c: g.solve(pick()[0], w),
        )
    # Migration: every contact migrates, each held by a 4-joint finger.
    s0, c0 = systems[0]
    r0 = te_f.solve(s0, T)
    D = residual_jacobians(
        r0, np.stack([c.derivative_wrench_matrices() for c in c0]), list(range(n))
    )
    reach2 = random_reach(rng, n, 2)
    m_f, m_c = ObjectMigration([4] * n, fast_qp), ObjectMigration([4] * n, cvx_qp)
    add(
        "migration_qp",
        lambda: m_f.solve(r0.residuals, D, reach2, 0.003),
        lambda: m_c.solve(r0.residuals, D, reach2, 0.003),
    )
    reach6 = random_reach(rng, n, 6)
    A = rng.normal(size=(6, 6))
    H, g = A.T @ A + 0.1 * np.eye(6), rng.normal(size=6)
    h_f, h_c = HandStep([4] * n, fast_qp), HandStep([4] * n, cvx_qp)
    add(
        "hand_step_qp",
        lambda: h_f.solve(H, g, reach6, 0.005, 0.05),
        lambda: h_c.solve(H, g, reach6, 0.005, 0.05),
    )
    if n == 1:  # the IK QP is per finger: one row, at "1 contact"
        from robot_models.registry import load_hand
        from solvers.subproblems.ik import DifferentialIK

        f = load_hand("utah_mit").finger("index")
        q = f.nominal
        J, e = f.jacobian(q), np.array([1e-3, -2e-3, 5e-4])
        ik_f = DifferentialIK(4, 3, fast_qp)
        add(
            "finger_ik_qp_step",
            lambda: ik_f.step(J, e, q, f.lower, f.upper, 0.2, 1e-8, closed_form=False),
            lambda: _cvx_ik_step(J, e, q, f.lower, f.upper),
        )
    return rows


_IK_CVX: dict[str, object] = {}


def _cvx_ik_step(J, e, q, lower, upper):
    """The IK QP step in cvxpy (OSQP), Parameters built once."""
    import cvxpy as cp

    from solvers.programs.cvx import solve_cvxpy

    if not _IK_CVX:
        dq = cp.Variable(4)
        Jp, ep = cp.Parameter((3, 4)), cp.Parameter(3)
        lo, hi = cp.Parameter(4), cp.Parameter(4)
        prob = cp.Problem(
            cp.Minimize(cp.sum_squares(Jp @ dq - ep) + 1e-8 * cp.sum_squares(dq)),
            [dq >= lo, dq <= hi],
        )
        _IK_CVX.update(prob=prob, Jp=Jp, ep=ep, lo=lo, hi=hi)
    P = _IK_CVX
    P["Jp"].value, P["ep"].value = J, e
    P["lo"].value = np.maximum(lower - q, -0.2)
    P["hi"].value = np.minimum(upper - q, 0.2)

    opts = SolverOptions(solver="osqp", backend="cvxpy", tolerance=1e-6)
    return SimpleNamespace(info=solve_cvxpy(P["prob"], opts))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 2, 4, 8, 16])
    ap.add_argument("--repeat", type=int, default=200)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    rows = []
    for n in args.sizes:
        rows += bench_size(n, args.repeat, rng)
    print(
        "| subproblem | contacts | bare [ms] | fast [ms] | fast / bare | cvxpy [ms] | "
        "cvxpy / bare |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    for r in sorted(rows, key=lambda r: (r["subproblem"], r["contacts"])):
        print(
            f"| {r['subproblem']} | {r['contacts']} | {r['bare_ms']:.3f} | {r['fast_ms']:.3f} "
            f"| {r['fast_over_bare']:.2f} | {r['cvxpy_ms']:.3f} | {r['cvxpy_over_bare']:.1f} |"
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)


if __name__ == "__main__":
    main()
