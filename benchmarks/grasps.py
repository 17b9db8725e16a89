"""The grasp suite: seeded plan requests, planned, against an independent existence check.

    python benchmarks/grasps.py [--seed 0] [--out DIR] [--quick] [--cache-dir DIR --samples N]

Writes DIR/results.json (every request, its plan's figures and its witness; the aggregates)
and DIR/results.md (the tables, also printed). About 5 s a request on one core.

**Requests** (``suite``, deterministic for a seed): every combination of hand (the bundled
Utah/MIT-style ``utah_mit``, the Allegro hand from example-robot-data), finger count (three:
the thumb and two of index, middle, ring; four: all) and shape (cylinder, sphere, ellipsoid,
rounded box), three requests each (48; ``--quick``: 3). Sizes the hands can span (radii and
semi-axes 2.5-5.5 cm, box half extents 2.2-4.5 cm with 4-10 mm edges, cylinders 8-20 cm
long), the object at (0.5, 0, 0.3) m offset by up to 2 cm and turned about z, friction mu in
{0.3, 0.5, 0.8}, mass 0.05-0.5 kg (gravity (0, 0, -9.81) m/s^2), the stability task [1]*6.
Each is planned through ``service.planning.run_plan`` exactly as ``grasp-society plan`` does.

**Does a closing grasp exist?** (``closing_witness``, independent of the planner: none of its
search, starts or heuristics.) A brute-force search over hand poses and contact layouts:

1. sample surface points of the object (``SURFACE_SAMPLES``; points drawn in a box 1.2 times
   the object's extents, projected onto the surface), each finger's fingertip-centre target
   at point + (tip radius + the request's virtual margin) * normal, as the planner places it;
2. sample hand poses (``POSES``: uniform random rotations, the object's centre drawn around
   the mean of the fingers' workspace centroids, palm frame); a finger reaches a point from a
   pose when its target falls in a reachable bin of the finger's workspace model whose six
   neighbours are reachable too (``Reach``: the bins eroded by one, since a bin on the rim
   holds points the finger does not reach);
3. in every pose where each finger reaches some point, enumerate layouts of reachable points
   (up to ``PER_FINGER`` per finger) and rank them by how well the thumb opposes the others
   (|n_thumb + mean of the others' normals|, 0 when opposed);
4. verify the best layouts (at most ``VERIFIED``, at most two per pose) in turn: rank 6 and a
   strictly interior internal force (``force_closure_margin`` on ``object_only_system``,
   the request's mu); every finger's IK lookup (``WorkspaceModel.lookup``) reaches its target
   within its joint limits; the hand's whole collision geometry (coal; the touching
   fingertips included, which sit the virtual margin off their points; idle fingers in
   whichever of nominal / extended / flexed is clearest) stays out of the object but for at
   most 2 mm, the planner's own allowance for a start (stricter than the planner, which
   lets the touching fingers' distal bodies in).

The first layout that passes is a witness: a closing grasp exists. The search can miss one
(a sampled search), never invent one: each witness is checked exactly. A plan in force
closure is itself a witness, so the rate's denominator is every request with either witness.
Each witness is also analysed as a plan would be (``run_analysis``: the hand at the witness's
pose and joints, the object's mass and the default grip), so the table says whether its
grip forces would hold the object too.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import itertools  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from robot_models.arrays import Array  # noqa: E402
from robot_models.contact import PointContact  # noqa: E402
from robot_models.hand import Hand  # noqa: E402
from robot_models.registry import load_hand  # noqa: E402
from robot_models.surfaces.base import Surface, SurfacePoint  # noqa: E402
from robot_models.transforms import inverse, matrix_to_quaternion  # noqa: E402
from robot_models.workspace import BuildParameters, WorkspaceModel, load_or_build  # noqa: E402
from schemas.analysis import AnalysisRequest  # noqa: E402
from schemas.plan import PlanRequest  # noqa: E402
from service.mappers.geometry import surface_of  # noqa: E402
from service.planning import run_analysis, run_plan  # noqa: E402
from service.settings import get_settings  # noqa: E402
from solvers.society.clearance import hand_clearance  # noqa: E402
from solvers.society.state import GraspState  # noqa: E402
from solvers.subproblems.contact_system import object_only_system  # noqa: E402
from solvers.subproblems.grasp_forces import (  # noqa: E402
    CLOSURE_TOLERANCE,
    force_closure_margin,
)
from solvers.subproblems.metrics import wrench_rank  # noqa: E402

HANDS = ("utah_mit", "allegro")
SHAPES = ("cylinder", "sphere", "ellipsoid", "box")
FRICTIONS = (0.3, 0.5, 0.8)
PER_CELL = 3  # requests per (hand, finger count, shape)
QUICK = (("utah_mit", 3, "cylinder"), ("utah_mit", 4, "sphere"), ("allegro", 3, "box"))
CENTRE = np.array([0.5, 0.0, 0.3])  # [m] the objects' nominal position (as the examples)

SURFACE_SAMPLES = 800
POSES = 1000
POSE_SPREAD = 0.03  # [m] s.d. of the object's centre about the fingers' workspace centroids
PER_FINGER = {3: 6, 4: 4}  # reachable points per finger in a pose's layouts
VERIFIED = 60
MAX_PENETRATION = 0.002  # [m]


# --- the requests -------------------------------------------------------------------------


def _object(shape: str, rng: np.random.Generator) -> dict[str, object]:
    u = rng.uniform
    yaw = u(-np.pi, np.pi)
    pose = {
        "position": [round(float(x), 4) for x in CENTRE + u(-0.02, 0.02, 3)],
        "quaternion": [0.0, 0.0, float(np.sin(yaw / 2)), float(np.cos(yaw / 2))],
    }
    mass = round(float(u(0.05, 0.5)), 3)
    r4 = lambda x: round(float(x), 4)  # noqa: E731
    if shape == "cylinder":
        geo: dict[str, object] = {"radius": r4(u(0.025, 0.05)), "height": r4(u(0.08, 0.2))}
    elif shape == "sphere":
        geo = {"radius": r4(u(0.025, 0.05))}
    elif shape == "ellipsoid":
        geo = {"semi_axes": [r4(x) for x in u(0.025, 0.055, 3)]}
    else:
        geo = {
            "half_extents": [r4(x) for x in u(0.022, 0.045, 3)],
            "edge_radius": r4(u(0.004, 0.01)),
        }
    return {"type": shape, **geo, "pose": pose, "mass": mass}


def suite(seed: int = 0, quick: bool = False) -> list[tuple[str, PlanRequest]]:
    """The suite's named requests for ``seed`` (the quick ones are a subset of the full)."""
    rng = np.random.default_rng(seed)
    out = []
    for hand, n, shape in itertools.product(HANDS, (3, 4), SHAPES):
        for k in range(PER_CELL):
            others = ["index", "middle", "ring"]
            if n == 3:
                others.pop(int(rng.integers(3)))
            body = {
                "hand": hand,
                "object": _object(shape, rng),
                "fingers": ["thumb", *others],
                "task": {"stability": [1.0] * 6, "anticipated": [0.0] * 6},
                "friction": float(rng.choice(FRICTIONS)),
            }
            if not quick or ((hand, n, shape) in QUICK and k == 0):
                out.append((f"{hand}-{n}f-{shape}-{k}", PlanRequest.model_validate(body)))
    return out


# --- does a closing grasp exist? ------------------------------------------------------------


class Reach:
    """A finger's reachable bins as a dense boolean grid (palm frame), eroded by one bin: a
    point counts only when its bin and the bin's six neighbours are reachable (a bin on the
    workspace's rim holds points the finger does not reach)."""

    def __init__(self, model: WorkspaceModel) -> None:
        self.model = model
        self.lo = model.bins.min(axis=0) - 1
        grid = np.zeros(model.bins.max(axis=0) - self.lo + 2, dtype=bool)
        grid[tuple((model.bins - self.lo).T)] = True
        inner = grid.copy()
        for axis in range(3):
            for shift in (-1, 1):
                inner &= np.roll(grid, shift, axis=axis)
        self.grid = inner

    def contains(self, X: Array) -> np.ndarray:
        """(...,) whether each palm-frame point (..., 3) [m] lies in a reachable bin."""
        b = np.floor(X / self.model.resolution).astype(np.int64) - self.lo
        inside = np.all((b >= 0) & (b < self.grid.shape), axis=-1)
        out = np.zeros(X.shape[:-1], dtype=bool)
        out[inside] = self.grid[tuple(b[inside].T)]
        return out


@dataclass(frozen=True)
class Witness:
    """A verified closing grasp: the hand pose, every finger's joints, the contact points."""

    T_world_palm: Array
    joints: dict[str, Array]
    points: list[SurfacePoint]
    closure_margin: float
    poses_reaching: int  # sampled poses from which every finger reaches some point
    verified: int  # layouts checked exactly before this one passed


def surface_samples(surface: Surface, rng: np.random.Generator, n: int) -> list[SurfacePoint]:
    """Points of the surface (object frame): uniform in 1.2 x its extents, projected."""
    R = 10 * surface.bounding_radius
    ext = np.array([abs(surface.project(R * e).position[k]) for k, e in enumerate(np.eye(3))])
    return [surface.project(x) for x in rng.uniform(-1.2 * ext, 1.2 * ext, (n, 3))]


def _closes(points: list[SurfacePoint], mu: float, L: float) -> float:
    """The force-closure margin of point contacts (0: not in force closure)."""
    system = object_only_system([PointContact(p, mu, L) for p in points])
    if wrench_rank(system) < 6:
        return 0.0
    m = force_closure_margin(system)
    return m if m > CLOSURE_TOLERANCE else 0.0


def _clear(hand: Hand, surface: Surface, T_world_palm: Array, joints: dict[str, Array]) -> bool:
    """Idle fingers parked where clearest; every body of the hand, the touching fingertips
    included, within MAX_PENETRATION of the object."""
    clearance = hand_clearance(hand)
    joints = dict(joints)
    for name, f in hand.fingers.items():
        if name not in joints:
            trials = [f.nominal, f.lower, f.upper]
            gaps = [
                clearance.clearances(
                    GraspState(surface, (), T_world_palm, {**joints, name: q})
                ).get(name, np.inf)
                for q in trials
            ]
            joints[name] = trials[int(np.argmax(gaps))]
    return clearance.minimum(GraspState(surface, (), T_world_palm, joints)) >= -MAX_PENETRATION


def closing_witness(
    req: PlanRequest, hand: Hand, models: dict[str, WorkspaceModel], seed: int
) -> Witness | None:
    """A closing grasp of the request's object by its fingers, found by the brute-force
    search of the module docstring, or None when the search finds none."""
    rng = np.random.default_rng(seed)
    surface = surface_of(req.object)
    fingers = list(req.fingers)  # the thumb first
    pts = surface_samples(surface, rng, SURFACE_SAMPLES)
    P = np.array([p.position for p in pts])
    N = np.array([p.normal for p in pts])
    R = Rotation.random(POSES, random_state=rng).as_matrix()  # R_palm_object
    mid = np.mean([models[f].centres.mean(axis=0) for f in fingers], axis=0)
    t = mid + rng.normal(0.0, POSE_SPREAD, (POSES, 3))  # the object's centre, palm frame
    masks = []
    for f in fingers:
        c = P + (hand.finger(f).tip_radius + req.options.virtual_margin) * N
        masks.append(Reach(models[f]).contains(np.einsum("mij,nj->mni", R, c) + t[:, None]))
    reaching = np.flatnonzero(np.all([m.any(axis=1) for m in masks], axis=0))
    gap = 2 * max(hand.finger(f).tip_radius for f in fingers)  # fingertips must not overlap
    ranked: list[tuple[float, int, tuple[int, ...]]] = []
    per = PER_FINGER.get(len(fingers), 3)
    for m in reaching:
        choice = [
            rng.choice(np.flatnonzero(k[m]), min(per, int(k[m].sum())), replace=False)
            for k in masks
        ]
        combos = np.array(list(itertools.product(*choice)))  # (C, fingers)
        score = np.linalg.norm(N[combos[:, 0]] + N[combos[:, 1:]].mean(axis=1), axis=1)
        X = P[combos]
        d = np.linalg.norm(X[:, :, None] - X[:, None], axis=-1)
        d[:, np.arange(len(fingers)), np.arange(len(fingers))] = np.inf
        score[d.min(axis=(1, 2)) < gap] = np.inf
        for j in np.argsort(score)[:2]:
            if np.isfinite(score[j]):
                ranked.append((float(score[j]), int(m), tuple(int(x) for x in combos[j])))
    ranked.sort()
    L = req.task.torque_scale or surface.bounding_radius
    for k, (_, pose, idx) in enumerate(ranked[:VERIFIED]):
        layout = [pts[i] for i in idx]
        margin = _closes(layout, req.friction, L)
        if margin <= 0:
            continue
        T_palm_obj = np.eye(4)
        T_palm_obj[:3, :3], T_palm_obj[:3, 3] = R[pose], t[pose]
        joints = {}
        for f, i in zip(fingers, idx, strict=True):
            target = (
                R[pose] @ (P[i] + (hand.finger(f).tip_radius + req.options.virtual_margin) * N[i])
                + t[pose]
            )
            hit = models[f].lookup(hand.finger(f), target)
            if not (hit.reached and hand.finger(f).within_limits(hit.q)):
                break
            joints[f] = hit.q
        else:
            T_world_palm = surface.pose @ inverse(T_palm_obj)
            if _clear(hand, surface, T_world_palm, joints):
                return Witness(T_world_palm, joints, layout, margin, len(reaching), k + 1)
    return None


# --- the run ------------------------------------------------------------------------------


def witness_analysis(req: PlanRequest, hand: Hand, w: Witness) -> dict[str, object]:
    """The witness analysed as a plan's grasp is: force closure, epsilon, grip forces."""
    q = matrix_to_quaternion(w.T_world_palm[:3, :3])
    joints = {k: v for f, qf in w.joints.items() for k, v in hand.finger_joints(f, qf).items()}
    a = run_analysis(
        AnalysisRequest.model_validate(
            {
                "object": req.object.model_dump(),
                "contacts": [{"finger": f} for f in req.fingers],
                "task": req.task.model_dump(),
                "friction": req.friction,
                "hand": req.hand,
                "hand_pose": {"position": list(w.T_world_palm[:3, 3]), "quaternion": list(q)},
                "joints": joints,
                "grip": req.grip.model_dump(),
            }
        )
    )
    return {
        "force_closure": a.metrics.force_closure,
        "epsilon": a.metrics.epsilon,
        "holds": a.forces.holds,
        "closure_margin": w.closure_margin,
        "poses_reaching": w.poses_reaching,
        "verified": w.verified,
    }


def run_one(
    k: int, name: str, req: PlanRequest, seed: int, cache: Path, params: BuildParameters
) -> dict[str, object]:
    hand = load_hand(str(req.hand))
    models = {f: load_or_build(hand, f, cache, params) for f in req.fingers}
    t0 = time.perf_counter()
    w = closing_witness(
        req, hand, models, int(np.random.SeedSequence([seed, k]).generate_state(1)[0])
    )
    search_s = time.perf_counter() - t0
    t0, c0 = time.perf_counter(), time.process_time()
    plan = run_plan(req, cache, params)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    m = plan.metrics
    return {
        "name": name,
        "hand": req.hand,
        "fingers": len(req.fingers),
        "shape": req.object.type,
        "friction": req.friction,
        "mass": req.object.mass,
        "status": plan.status,
        "force_closure": m.force_closure,
        "holds": plan.forces.holds,
        "met": plan.status == "met",
        "epsilon": m.epsilon,
        "task_error": m.task_error,
        "grip_margin": plan.forces.margin if plan.forces.holds else None,
        "wall_s": wall,
        "cpu_s": cpu,
        "planner_s": plan.solver.total_time_s,
        "search_found": w is not None,
        "exists": w is not None or m.force_closure,
        "witness": None if w is None else witness_analysis(req, hand, w),
        "search_s": search_s,
        "request": json.loads(req.model_dump_json(exclude_unset=True)),
    }


def _median(xs: list[float]) -> float | None:
    return float(np.median(xs)) if xs else None


def aggregate(rows: list[dict]) -> dict[str, object]:
    """Counts, rates and medians of a group of rows (rates in [0, 1]; None when empty)."""
    n = len(rows)
    exists = [r for r in rows if r["exists"]]
    times = [r["wall_s"] for r in rows]
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    return {
        "n": n,
        "statuses": dict(sorted(statuses.items())),
        "met_rate": sum(r["met"] for r in rows) / n,
        "force_closure_rate": sum(r["force_closure"] for r in rows) / n,
        "holds_rate": sum(r["holds"] for r in rows) / n,
        "exists": len(exists),
        "search_found": sum(r["search_found"] for r in rows),
        "closure_where_exists": (
            sum(r["force_closure"] for r in exists) / len(exists) if exists else None
        ),
        "epsilon_median": _median([r["epsilon"] for r in rows]),
        "task_error_median": _median(
            [r["task_error"] for r in rows if r["task_error"] is not None]
        ),
        "grip_margin_median": _median(
            [r["grip_margin"] for r in rows if r["grip_margin"] is not None]
        ),
        "wall_s_median": _median(times),
        "wall_s_p90": float(np.percentile(times, 90)),
        "cpu_s_median": _median([r["cpu_s"] for r in rows]),
        "cpu_s_p90": float(np.percentile([r["cpu_s"] for r in rows], 90)),
        "planner_s_median": _median([r["planner_s"] for r in rows]),
    }


def _f(x: object, fmt: str = ".3g") -> str:
    return "-" if x is None else format(x, fmt)


def _pct(x: object) -> str:
    return "-" if x is None else f"{100 * float(x):.0f} %"  # type: ignore[arg-type]


def markdown(rows: list[dict], groups: dict[str, dict[str, dict]]) -> str:
    head = (
        "| group | n | statuses | met | force closure | holds | closing grasp exists | "
        "closure where one exists | epsilon (median) | task error (median) | "
        "grip margin [N] (median) | wall per plan [s] (median / p90) | "
        "CPU per plan [s] (median / p90) |"
    )
    out = [head, "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for kind, by in groups.items():
        for key, a in by.items():
            st = ", ".join(f"{k} {v}" for k, v in a["statuses"].items())
            out.append(
                f"| {kind + ' ' if kind != 'all' else ''}{key} | {a['n']} | {st} | "
                f"{_pct(a['met_rate'])} | {_pct(a['force_closure_rate'])} | "
                f"{_pct(a['holds_rate'])} | {a['exists']} ({a['search_found']} by the search) | "
                f"{_pct(a['closure_where_exists'])} | {_f(a['epsilon_median'])} | "
                f"{_f(a['task_error_median'])} | {_f(a['grip_margin_median'])} | "
                f"{_f(a['wall_s_median'], '.2f')} / {_f(a['wall_s_p90'], '.2f')} | "
                f"{_f(a['cpu_s_median'], '.2f')} / {_f(a['cpu_s_p90'], '.2f')} |"
            )
    out += [
        "",
        "| request | mu | mass [kg] | status | closure | holds | epsilon | task error | "
        "grip margin [N] | witness (its epsilon, holds) | wall [s] | CPU [s] |",
        "|---|---:|---:|---|:---:|:---:|---:|---:|---:|---|---:|---:|",
    ]
    yn = {True: "yes", False: "no"}
    for r in rows:
        w = r["witness"]
        wit = "none found" if w is None else f"{w['epsilon']:.3g}, {yn[w['holds']]}"
        out.append(
            f"| {r['name']} | {r['friction']} | {r['mass']} | {r['status']} | "
            f"{yn[r['force_closure']]} | {yn[r['holds']]} | {_f(r['epsilon'])} | "
            f"{_f(r['task_error'])} | {_f(r['grip_margin'])} | {wit} | {r['wall_s']:.2f} | "
            f"{r['cpu_s']:.2f} |"
        )
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None, help="output folder (default: a new temp folder)")
    ap.add_argument("--quick", action="store_true", help=f"{len(QUICK)} requests only")
    ap.add_argument("--cache-dir", default=None, help="workspace models (default: settings)")
    ap.add_argument("--samples", type=int, default=None, help="workspace samples per finger")
    args = ap.parse_args(argv)
    settings = get_settings()
    cache = Path(args.cache_dir) if args.cache_dir else settings.cache_dir
    params = BuildParameters(
        resolution=settings.workspace_resolution,
        samples=args.samples or settings.workspace_samples,
    )
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="grasp-suite-"))
    out.mkdir(parents=True, exist_ok=True)
    requests = suite(args.seed, args.quick)
    rows = []
    for k, (name, req) in enumerate(requests):
        rows.append(run_one(k, name, req, args.seed, cache, params))
        r = rows[-1]
        print(
            f"[{k + 1}/{len(requests)}] {name}: {r['status']}, closure {r['force_closure']}, "
            f"exists {r['exists']}, {r['wall_s']:.2f} s",
            file=sys.stderr,
            flush=True,
        )
    keys = {"hand": HANDS, "shape": SHAPES, "fingers": (3, 4)}
    groups = {"all": {"all": aggregate(rows)}}
    for kind, values in keys.items():
        groups[kind] = {}
        for v in values:
            sub = [r for r in rows if r[kind] == v]
            if sub:
                groups[kind][str(v)] = aggregate(sub)
    doc = {
        "seed": args.seed,
        "quick": args.quick,
        "samples": params.samples,
        "rows": rows,
        "aggregate": groups,
    }
    (out / "results.json").write_text(json.dumps(doc, indent=2))
    md = markdown(rows, groups)
    (out / "results.md").write_text(md)
    a = groups["all"]["all"]
    print(
        f"grasp suite: {a['n']} requests, force closure on {_pct(a['closure_where_exists'])} of "
        f"the {a['exists']} for which a closing grasp exists (target 95 %)\n"
    )
    print(md)
    print(out, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
