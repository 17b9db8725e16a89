"""Re-planning in a control loop: the object moves a little between plans (3 mm and 1 deg
by default, a random direction each time), and each new request is planned twice, from
scratch and from the last plan (its hand pose and contact sites carried with the object,
as the request's ``initial.hand_pose`` and ``initial.contacts``: what a client that tracks
the object would send). Both are timed in one process, warm, one thread.

    python benchmarks/replan.py [--moves 8] [--step-mm 3] [--step-deg 1]
        [--examples fig7_four_fingers,...] [--json OUT]

From scratch, the planner searches its starts (the closing search, the screening) as for
any request; from the last plan it starts at the carried sites and only iterates.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import copy  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from robot_models.arrays import Array  # noqa: E402
from schemas.plan import PlanRequest  # noqa: E402
from service.examples import examples_dir  # noqa: E402
from service.planning import plan_problem  # noqa: E402
from service.settings import get_settings  # noqa: E402
from solvers.society.conditioning_agent import plan  # noqa: E402
from solvers.society.plan import GraspPlan  # noqa: E402

EXAMPLES = ("fig7_four_fingers", "fig7_three_fingers", "allegro_sphere")


def pose_doc(T: Array) -> dict[str, list[float]]:
    """A homogeneous transform as the wire's pose (position, unit quaternion x y z w)."""
    q = pin.Quaternion(np.asarray(T[:3, :3], float)).coeffs()
    return {"position": [float(x) for x in T[:3, 3]], "quaternion": [float(x) for x in q]}


def pose_matrix(pose: dict[str, list[float]]) -> Array:
    """The wire's pose as a homogeneous transform."""
    x, y, z, w = pose.get("quaternion", [0.0, 0.0, 0.0, 1.0])
    T = np.eye(4)
    T[:3, :3] = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
    T[:3, 3] = pose["position"]
    return T


def moved(
    doc: dict, rng: np.random.Generator, step_m: float, step_deg: float
) -> tuple[dict, Array]:
    """The request with its object moved by ``step_m`` [m] along a random direction and
    turned by ``step_deg`` about a random axis through its origin; and the world motion
    D that carries what moves with the object (x -> D x)."""
    T_old = pose_matrix(doc["object"]["pose"])
    axis = rng.normal(size=3)
    d = rng.normal(size=3)
    R = pin.exp3(axis / np.linalg.norm(axis) * np.radians(step_deg))
    T_new = np.eye(4)
    T_new[:3, :3] = R @ T_old[:3, :3]
    T_new[:3, 3] = T_old[:3, 3] + step_m * d / np.linalg.norm(d)
    out = copy.deepcopy(doc)
    out["object"]["pose"] = pose_doc(T_new)
    return out, T_new @ np.linalg.inv(T_old)


def from_plan(doc: dict, T_world_palm: Array, sites: dict[str, Array], D: Array) -> dict:
    """The request ``doc`` starting where the last plan ended, carried by the world motion D:
    the hand pose D T_world_palm and each finger's site D p (world points, projected onto
    the object by the planner)."""
    out = copy.deepcopy(doc)
    carried = {f: (D[:3, :3] @ p + D[:3, 3]).tolist() for f, p in sites.items()}
    out["initial"] = {
        "hand_pose": pose_doc(D @ T_world_palm),
        "contacts": {f: {"position": p} for f, p in carried.items()},
    }
    return out


def plan_sites(result: GraspPlan) -> dict[str, Array]:
    """Each finger's site of a plan, world frame [m]."""
    P = result.state.surface.pose
    return {s.finger: P[:3, :3] @ s.point.position + P[:3, 3] for s in result.state.sites}


def _timed(doc: dict) -> tuple[GraspPlan, float]:
    problem = plan_problem(PlanRequest.model_validate(doc), get_settings().cache_dir)
    t0 = time.perf_counter()
    result = plan(problem)
    return result, time.perf_counter() - t0


def chain(name: str, moves: int, step_m: float, step_deg: float, seed: int) -> list[dict]:
    """One example's chain of moves: per move, the plan from scratch and from the last."""
    doc = json.loads((examples_dir() / f"{name}.json").read_text())
    last, _ = _timed(doc)  # the first plan (untimed: it also warms the process)
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(moves):
        doc, D = moved(doc, rng, step_m, step_deg)
        scratch, t_scratch = _timed(doc)
        if last.state.T_world_palm is None:
            raise SystemExit(f"{name}: a re-plan from the last plan needs a hand")
        warm, t_warm = _timed(from_plan(doc, last.state.T_world_palm, plan_sites(last), D))
        rows.append(
            {
                "example": name,
                "move": k,
                "scratch_ms": 1e3 * t_scratch,
                "scratch_status": scratch.status,
                "scratch_error": scratch.evaluation.error.error,
                "warm_ms": 1e3 * t_warm,
                "warm_status": warm.status,
                "warm_error": warm.evaluation.error.error,
                "warm_iterations": warm.iterations,
            }
        )
        last = warm
    return rows


def markdown(rows: list[dict]) -> str:
    out = [
        "| example | moves | from scratch, median [ms] | from the last plan, median [ms] "
        "| scratch / last | met (scratch, last) | task error, median (scratch, last) "
        "| iterations from the last plan, median |",
        "|---|---:|---:|---:|---:|---|---|---:|",
    ]
    for name in dict.fromkeys(r["example"] for r in rows):
        rs = [r for r in rows if r["example"] == name]
        s = statistics.median(r["scratch_ms"] for r in rs)
        w = statistics.median(r["warm_ms"] for r in rs)
        met = (
            sum(r["scratch_status"] == "met" for r in rs),
            sum(r["warm_status"] == "met" for r in rs),
        )
        err = (
            statistics.median(r["scratch_error"] for r in rs),
            statistics.median(r["warm_error"] for r in rs),
        )
        its = statistics.median(r["warm_iterations"] for r in rs)
        out.append(
            f"| {name} | {len(rs)} | {s:.0f} | {w:.0f} | {s / w:.2f} | {met[0]}, {met[1]} "
            f"| {err[0]:.3g}, {err[1]:.3g} | {its:g} |"
        )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--moves", type=int, default=8)
    ap.add_argument("--step-mm", type=float, default=3.0)
    ap.add_argument("--step-deg", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--examples", default=",".join(EXAMPLES))
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    rows: list[dict] = []
    for name in args.examples.split(","):
        rows += chain(name, args.moves, args.step_mm / 1e3, args.step_deg, args.seed)
    print(f"{args.moves} moves of {args.step_mm:g} mm and {args.step_deg:g} deg per example\n")
    print(markdown(rows))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
