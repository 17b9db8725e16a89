"""Re-planning in a control loop: the object moves a little between plans (3 mm and 1 deg
by default, a random direction each time), and each new request is planned twice, from
scratch and from the last plan (its hand pose and contact sites carried with the object,
as the request's ``initial.hand_pose`` and ``initial.contacts``: what a client that tracks
the object would send, read off the served plan). Both are planned as the service plans
(``service.planning.plan_grasp``: the plan and its hand packets), timed in one process,
warm, one thread; with ``--simulate`` each plan is also executed in physics (the Actuation
agent's default protocol, as ``benchmarks/holds.py``) and held strictly or not.

    python benchmarks/replan.py [--moves 8] [--step-mm 3] [--step-deg 1] [--simulate]
        [--examples fig7_four_fingers,...] [--suite-every K] [--json OUT]

``--suite-every K`` adds every K-th request of the grasp suite (seed 0: masses, so the
pushes are sized). From scratch, the planner searches its starts (the closing search, the
screening) as for any request; from the last plan it starts at the carried sites and only
iterates.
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

from benchmarks.grasps import suite  # noqa: E402
from robot_models.arrays import Array  # noqa: E402
from schemas.plan import Plan, PlanRequest  # noqa: E402
from service.examples import examples_dir  # noqa: E402
from service.planning import PlannedGrasp, plan_grasp, plan_id  # noqa: E402
from service.settings import get_settings  # noqa: E402
from service.simulation import run_simulation  # noqa: E402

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


def plan_start(plan: Plan) -> tuple[Array, dict[str, Array]]:
    """A served plan's hand pose T_world_palm and each finger's site (world frame [m])."""
    if plan.hand_pose is None:
        raise SystemExit(f"plan {plan.id}: a re-plan from the last plan needs a hand")
    T = np.asarray(plan.hand_pose.matrix, float).reshape(4, 4)
    return T, {c.finger: np.asarray(c.position, float) for c in plan.contacts if c.finger}


def _timed(doc: dict) -> tuple[PlanRequest, PlannedGrasp, float]:
    req = PlanRequest.model_validate(doc)
    t0 = time.perf_counter()
    planned = plan_grasp(req, plan_id(req.model_dump_json()), get_settings().cache_dir)
    return req, planned, time.perf_counter() - t0


def _held(req: PlanRequest, planned: PlannedGrasp, simulate: bool) -> bool | None:
    if not simulate:
        return None
    return bool(run_simulation(req, planned.plan, planned.hand_commands).held_all)


def chain(
    name: str, doc: dict, moves: int, step_m: float, step_deg: float, seed: int, simulate: bool
) -> list[dict]:
    """One request's chain of moves: per move, the plan from scratch and from the last."""
    _, last, _ = _timed(doc)  # the first plan (untimed: it also warms the process)
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(moves):
        doc, D = moved(doc, rng, step_m, step_deg)
        req, scratch, t_scratch = _timed(doc)
        T, sites = plan_start(last.plan)
        req_w, warm, t_warm = _timed(from_plan(doc, T, sites, D))
        rows.append(
            {
                "example": name,
                "move": k,
                "scratch_ms": 1e3 * t_scratch,
                "scratch_status": scratch.plan.status,
                "scratch_error": scratch.plan.metrics.task_error,
                "scratch_held": _held(req, scratch, simulate),
                "warm_ms": 1e3 * t_warm,
                "warm_status": warm.plan.status,
                "warm_error": warm.plan.metrics.task_error,
                "warm_held": _held(req_w, warm, simulate),
                "warm_iterations": warm.plan.iterations,
            }
        )
        last = warm
    return rows


def _err(x: float | None) -> float:
    return float("nan") if x is None else x


def _line(label: str, rs: list[dict], simulated: bool) -> str:
    """One table row: the medians and counts over the rows ``rs``."""
    s = statistics.median(r["scratch_ms"] for r in rs)
    w = statistics.median(r["warm_ms"] for r in rs)
    met = [sum(r[f"{v}_status"] == "met" for r in rs) for v in ("scratch", "warm")]
    err = [statistics.median(_err(r[f"{v}_error"]) for r in rs) for v in ("scratch", "warm")]
    its = statistics.median(r["warm_iterations"] for r in rs)
    line = (
        f"| {label} | {len(rs)} | {s:.0f} | {w:.0f} | {s / w:.2f} | {met[0]}, {met[1]} "
        f"| {err[0]:.3g}, {err[1]:.3g} | {its:g} |"
    )
    if simulated:
        held = [sum(bool(r[f"{v}_held"]) for r in rs) for v in ("scratch", "warm")]
        line += f" {held[0]}, {held[1]} |"
    return line


def markdown(rows: list[dict]) -> str:
    """Per request, then over all of them when there are several."""
    simulated = any(r["scratch_held"] is not None for r in rows)
    out = [
        "| request | moves | from scratch, median [ms] | from the last plan, median [ms] "
        "| scratch / last | met (scratch, last) | task error, median (scratch, last) "
        "| iterations from the last plan, median |"
        + (" held (scratch, last) |" if simulated else ""),
        "|---|---:|---:|---:|---:|---|---|---:|" + ("---|" if simulated else ""),
    ]
    names = list(dict.fromkeys(r["example"] for r in rows))
    out += [_line(n, [r for r in rows if r["example"] == n], simulated) for n in names]
    if len(names) > 1:
        out.append(_line("all", rows, simulated))
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--moves", type=int, default=8)
    ap.add_argument("--step-mm", type=float, default=3.0)
    ap.add_argument("--step-deg", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--examples", default=",".join(EXAMPLES))
    ap.add_argument("--suite-every", type=int, default=0, help="also every K-th suite request")
    ap.add_argument("--simulate", action="store_true", help="execute every plan in physics")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    docs = [
        (n, json.loads((examples_dir() / f"{n}.json").read_text()))
        for n in args.examples.split(",")
        if n
    ]
    if args.suite_every > 0:
        docs += [(n, json.loads(r.model_dump_json())) for n, r in suite(0)[:: args.suite_every]]
    rows: list[dict] = []
    for name, doc in docs:
        rows += chain(
            name, doc, args.moves, args.step_mm / 1e3, args.step_deg, args.seed, args.simulate
        )
    print(f"{args.moves} moves of {args.step_mm:g} mm and {args.step_deg:g} deg per request\n")
    print(markdown(rows))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
