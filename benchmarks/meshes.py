"""Mesh objects: plans on real meshes, and surface queries per second against the analytic
shapes.

    python benchmarks/meshes.py [--out DIR] [--only NAME ...] [--queries-only] [--quick]
                                [--simulate] [--hands utah_mit allegro]

**Plans.** Every mesh of ``../shared/data/meshes`` (MANIFEST.md: robosuite, pybullet_data;
scales to metres from there) with the Utah/MIT-style hand (four fingers) and the Allegro
hand (thumb, index, middle), planned exactly as ``grasp-society plan`` does
(``service.planning.run_plan``): the object at (0.5, 0, 0.3) m in its file's axes, 0.1 kg,
mu 0.5, the stability task [1]*6. A mesh that cannot be closed is planned on its convex
hull (``"repair": "convex_hull"``), and the table says so. Per pair: status, force closure,
Ferrari-Canny epsilon, whether the grip forces hold it, plan wall time; with
``--simulate`` the plan executed in MuJoCo (the Actuation agent: the mesh a mesh geom, which
MuJoCo collides as its convex hull) and its status (held, slipped, dropped). A pair *fits* when
the object's smallest extent lies in 4-11 cm, the range of sizes the grasp suite
(benchmarks/grasps.py) plans on for both hands; the force-closure rate is given over the
pairs that fit and over all.

**Queries.** Median CPU time per query [us] (this thread's CPU time: 5 runs of 2000 random
points within twice the bounding radius, and of their surface points moved by 5 mm noise,
where the planner's queries lie): closest point alone (coal BVH), the full surface point
(Phong normal, tangent frame and rates), signed distance; for a 9600-face sphere mesh, the
largest real mesh (teddy, 2432 faces in 15 bodies) and the analytic sphere, cylinder and
rounded box.

Writes DIR/meshes.json and DIR/meshes.md (also printed).
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import trimesh  # noqa: E402

from robot_models.mesh_loading import MeshError, load_mesh  # noqa: E402
from robot_models.object_registry import register_file  # noqa: E402
from robot_models.surfaces import Cylinder, RoundedBox, Sphere, Surface  # noqa: E402
from robot_models.surfaces.mesh import MeshSurface  # noqa: E402
from schemas.plan import PlanRequest  # noqa: E402
from service.planning import run_plan  # noqa: E402

MESHES = Path(__file__).resolve().parents[2] / "shared" / "data" / "meshes"
SCALES = {"milk": 0.9, "bread": 0.8, "duck_vhacd": 0.05, "teddy_vhacd": 0.1, "bunny": 0.05}
HANDS = {"utah_mit": ["thumb", "index", "middle", "ring"], "allegro": ["thumb", "index", "middle"]}
FIT = (0.04, 0.11)  # [m] smallest extent of an object the hands are planned on elsewhere


def scale_of(stem: str) -> float:
    return SCALES.get(stem, 0.015 if stem.startswith("random_") else 1.0)


def plan_pairs(
    files: list[Path],
    cache: Path,
    deadline: float,
    simulate: bool = False,
    hands: list[str] | None = None,
) -> list[dict[str, object]]:
    rows: list[dict[str, object]] = []
    for path in files:
        stem = path.stem
        hull = False
        try:
            mesh = load_mesh(path.read_bytes(), scale_of(stem))
        except MeshError as exc:
            refusal = str(exc)
            hull = True
            mesh = load_mesh(path.read_bytes(), scale_of(stem), hull=True)
        else:
            refusal = None
        name = register_file(path, scale=scale_of(stem), hull=hull, name=stem)
        size = float(np.min(mesh.extents))
        for hand, fingers in HANDS.items():
            if hands and hand not in hands:
                continue
            options: dict[str, object] = {"deadline_s": deadline}
            if simulate:
                options["simulate"] = {}
            req = PlanRequest.model_validate(
                {
                    "hand": hand,
                    "object": {
                        "type": "mesh",
                        "name": name,
                        "mass": 0.1,
                        "pose": {"position": [0.5, 0.0, 0.3]},
                    },
                    "fingers": fingers,
                    "friction": 0.5,
                    "options": options,
                }
            )
            t = time.perf_counter()
            plan = run_plan(req, cache)
            wall = time.perf_counter() - t
            m = plan.metrics
            row = {
                "mesh": stem,
                "faces": len(mesh.faces),
                "hull": hull,
                "refused_as_is": refusal,
                "smallest_extent_m": size,
                "fits": FIT[0] <= size <= FIT[1],
                "hand": hand,
                "status": plan.status,
                "force_closure": bool(m.force_closure),
                "epsilon": m.epsilon,
                "holds": bool(plan.forces.holds),
                "wall_s": wall,
                "simulation": None if plan.simulation is None else plan.simulation.status,
            }
            rows.append(row)
            print(
                f"{stem:>12} {hand:>8}: {plan.status}, closure {row['force_closure']}, "
                f"epsilon {m.epsilon if m.epsilon is not None else float('nan'):.3g}, "
                f"holds {row['holds']}, {wall:.1f} s, simulation {row['simulation']}",
                flush=True,
            )
    return rows


def per_query_us(fn: object, X: np.ndarray, runs: int = 5) -> float:
    """Median over runs of the CPU time per query [us] (this thread's: on a shared machine
    the wall time counts other processes' turns too)."""
    times = []
    for _ in range(runs):
        t = time.thread_time()
        for x in X:
            fn(x)  # type: ignore[operator]
        times.append((time.thread_time() - t) / len(X) * 1e6)
    return statistics.median(times)


def query_rows(quick: bool) -> list[dict[str, object]]:
    sphere = trimesh.creation.uv_sphere(radius=0.05, count=[50, 50])  # 9600 faces
    shapes: dict[str, Surface] = {
        f"mesh sphere ({len(sphere.faces)} faces)": MeshSurface(sphere.vertices, sphere.faces),
        "sphere (analytic)": Sphere(0.05),
        "cylinder (analytic)": Cylinder(),
        "rounded box (analytic)": RoundedBox([0.03, 0.04, 0.05], 0.01),
    }
    teddy = MESHES / "teddy_vhacd.obj"
    if teddy.is_file():
        shapes["teddy_vhacd (2432 faces, 15 bodies)"] = load_mesh(teddy.read_bytes(), 0.1).base
    rng = np.random.default_rng(0)
    rows: list[dict[str, object]] = []
    for label, s in shapes.items():
        X = rng.uniform(-2, 2, size=(200 if quick else 2000, 3)) * s.bounding_radius
        near = np.array([s.project(x).position for x in X]) + rng.normal(0, 0.005, X.shape)
        row: dict[str, object] = {"shape": label}
        if isinstance(s, MeshSurface):
            row["closest_point_us"] = per_query_us(s.closest_face, X)
            row["closest_point_near_us"] = per_query_us(s.closest_face, near)
        row["project_us"] = per_query_us(s.project, X)
        row["signed_distance_us"] = per_query_us(s.signed_distance, X)
        rows.append(row)
        print(label, {k: round(v, 1) for k, v in row.items() if isinstance(v, float)}, flush=True)
    return rows


def markdown(plans: list[dict[str, object]], queries: list[dict[str, object]]) -> str:
    def rate(rows: list[dict[str, object]]) -> str:
        if not rows:
            return "n/a"
        k = sum(bool(r["force_closure"]) for r in rows)
        return f"{100 * k / len(rows):.0f} % ({k}/{len(rows)})"

    out = []
    if plans:
        fit = [r for r in plans if r["fits"]]
        wall = statistics.median(float(r["wall_s"]) for r in plans)  # type: ignore[arg-type]
        holds = sum(bool(r["holds"]) for r in fit)
        simulated = [r for r in plans if r.get("simulation")]
        held = sum(r["simulation"] == "held" for r in simulated)
        physics = f"{held}/{len(simulated)}" if simulated else "-"
        out += [
            f"| force closure, pairs that fit ({FIT[0] * 100:.0f}-{FIT[1] * 100:.0f} cm) "
            "| force closure, all pairs | grip forces hold, pairs that fit "
            "| held in physics, all pairs | median plan wall [s] |",
            "|---|---|---|---|---|",
            f"| {rate(fit)} | {rate(plans)} | {holds}/{len(fit)} | {physics} | {wall:.1f} |",
            "",
            "| mesh | faces | smallest extent [cm] | fits | hand | status | closure | epsilon "
            "| holds | wall [s] | simulation |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in plans:
            eps = r["epsilon"]
            name = f"{r['mesh']} (hull)" if r["hull"] else str(r["mesh"])
            out.append(
                f"| {name} | {r['faces']} | {100 * float(r['smallest_extent_m']):.2f} | "  # type: ignore[arg-type]
                f"{'yes' if r['fits'] else 'no'} | {r['hand']} | {r['status']} | "
                f"{'yes' if r['force_closure'] else 'no'} | "
                f"{'-' if eps is None else f'{eps:.3g}'} | {'yes' if r['holds'] else 'no'} | "
                f"{float(r['wall_s']):.1f} | {r.get('simulation') or '-'} |"  # type: ignore[arg-type]
            )
        out.append("")
    if queries:
        out += [
            "| shape (CPU time per query) | closest point [us] | closest point, within "
            "~5 mm [us] | surface point (project) [us] | signed distance [us] |",
            "|---|---|---|---|---|",
        ]
        for q in queries:
            cp, cn = q.get("closest_point_us"), q.get("closest_point_near_us")
            out.append(
                f"| {q['shape']} | {'-' if cp is None else f'{cp:.1f}'} | "
                f"{'-' if cn is None else f'{cn:.1f}'} | "
                f"{float(q['project_us']):.1f} | {float(q['signed_distance_us']):.1f} |"  # type: ignore[arg-type]
            )
    return "\n".join(out) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path(tempfile.gettempdir()) / "gs-meshes")
    ap.add_argument("--only", nargs="*", help="mesh file stems (default: all)")
    ap.add_argument("--queries-only", action="store_true")
    ap.add_argument("--quick", action="store_true", help="fewer query points")
    ap.add_argument("--cache-dir", type=Path, default=None, help="workspace model cache")
    ap.add_argument("--deadline", type=float, default=30.0, help="[s] per plan")
    ap.add_argument("--simulate", action="store_true", help="execute each plan in MuJoCo")
    ap.add_argument("--hands", nargs="*", choices=list(HANDS), help="default: both")
    args = ap.parse_args()
    files = sorted(p for p in MESHES.glob("*.*") if p.suffix in (".stl", ".obj", ".ply"))
    if args.only:
        files = [p for p in files if p.stem in args.only]
    from service.settings import get_settings

    cache = args.cache_dir or get_settings().cache_dir
    queries = query_rows(args.quick)
    plans = (
        []
        if args.queries_only
        else plan_pairs(files, cache, args.deadline, args.simulate, args.hands)
    )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "meshes.json").write_text(json.dumps({"plans": plans, "queries": queries}))
    text = markdown(plans, queries)
    (args.out / "meshes.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
