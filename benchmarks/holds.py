"""Hold rates: the grasp suite's plans (benchmarks/grasps.py) and the examples, executed by
the Actuation agent in MuJoCo (docs/physics.md).

    python benchmarks/holds.py [--seed 0] [--out DIR] [--quick] [--no-examples]
                               [--cache-dir DIR --samples N]

Each request is planned as ``grasp-society simulate`` does (``service.planning.plan_grasp``:
the plan and its hand packets), then simulated once with the default protocol (open,
approach, guarded close, squeeze, settle 0.5 s, a push of 10 m/s^2 times the mass along
each of +-x, +-y, +-z for 1 s). One run gives both verdicts: **strict** (every push moves
the object under 2 cm and turns it under 15 deg) and **DexGraspBench** (under 10 cm, any
rotation). ``--k-tangent`` re-derives the packets with one fixed tangential stiffness (the
default policy sizes it per contact: max(100, 2 f_n / (R + r)) N/m,
solvers/society/commands.py), ``--friction-safety`` and ``--min-normal-force`` plan the
suite with another grip safety factor (default 1.5) or minimum normal force (default 1 N):
what-ifs for the planner; ``--hold-damping-ratios 1,3,5`` executes every plan once more at
each of those grip damping ratios (default 5, docs/physics.md): a what-if for the
Actuation agent on the same plans. Prints and writes DIR/results.md and DIR/results.json: hold rates
by hand, shape and finger count, the medians of simulated and wall time per plan, and per
plan its status, the worst direction and why it failed.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


from benchmarks.grasps import HANDS, SHAPES, suite  # noqa: E402
from robot_models.workspace import BuildParameters  # noqa: E402
from schemas.commands import HandCommandOut  # noqa: E402
from schemas.plan import Plan, PlanRequest  # noqa: E402
from schemas.simulation import SimulationOptions  # noqa: E402
from service.examples import EXAMPLE_PLANS, examples_dir  # noqa: E402
from service.planning import plan_grasp, plan_id  # noqa: E402
from service.settings import get_settings  # noqa: E402
from service.simulation import run_simulation  # noqa: E402
from service.wire_packets import hand_commands_from_wire  # noqa: E402


def restiffened(plan: Plan, k_tangent: float) -> HandCommandOut | None:
    """The plan's hand packets with another tangential stiffness (k_n = max(400, k_t))."""
    return hand_commands_from_wire(plan, null_force="none", k_tangent=k_tangent)


def run_one(
    name: str,
    req: PlanRequest,
    cache: Path,
    params: BuildParameters,
    k_tangent: float | None = None,
    hold_ratios: tuple[float, ...] = (),
) -> dict:
    t0 = time.perf_counter()
    planned = plan_grasp(req, plan_id(req.model_dump_json()), cache, params)
    plan_s = time.perf_counter() - t0
    packets = planned.hand_commands
    if k_tangent is not None:
        packets = restiffened(planned.plan, k_tangent)
    sim = run_simulation(req, planned.plan, packets)
    worst = max(sim.directions, key=lambda d: d.displacement, default=None)
    what_if = {}
    for z in hold_ratios:
        alt = run_simulation(req, planned.plan, packets, SimulationOptions(hold_damping_ratio=z))
        what_if[f"{z:g}"] = [alt.held_all, alt.held_all_dexgraspbench]
    return {
        "name": name,
        "hand": req.hand,
        "fingers": len(req.fingers),
        "shape": req.object.type,
        "friction": req.friction,
        "mass": req.object.mass,
        "plan_status": planned.plan.status,
        "plan_holds": planned.plan.forces.holds,
        "plan_pushes_held": bool(planned.plan.forces.pushes_held),
        "status": sim.status,
        "strict": sim.held_all,
        "dexgraspbench": sim.held_all_dexgraspbench,
        "failed_directions": [d.direction for d in sim.directions if not d.held],
        "worst": None if worst is None else [worst.direction, worst.displacement, worst.rotation],
        "settle_displacement": sim.settle_displacement,
        "max_penetration": sim.max_penetration,
        "max_contact_force": sim.max_contact_force,
        "message": sim.message,
        "simulated_s": sim.simulated_time,
        "wall_s": sim.wall_time,
        "plan_s": plan_s,
        "hold_damping_ratios": what_if,
    }


def _rate(rows: list[dict], key: str) -> str:
    return f"{100 * sum(bool(r[key]) for r in rows) / len(rows):.0f} %" if rows else "-"


def _row(label: str, rows: list[dict]) -> str:
    med = statistics.median(r["wall_s"] for r in rows)
    planned = [r for r in rows if r["plan_holds"]]
    pushed = [r for r in rows if r.get("plan_pushes_held")]
    return (
        f"| {label} | {len(rows)} | {_rate(rows, 'strict')} | {_rate(rows, 'dexgraspbench')} "
        f"| {len(planned)} | {_rate(planned, 'strict')} "
        f"| {len(pushed)} | {_rate(pushed, 'strict')} | {med:.2f} |"
    )


def markdown(rows: list[dict], examples: list[dict]) -> str:
    out = [
        "| group | plans | held, strict | held, DexGraspBench | plans whose grip holds "
        "| of those held, strict | plans whose grip holds through the push "
        "| of those held, strict | median wall [s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    if rows:
        out.append(_row("all", rows))
        for key, values in (("hand", HANDS), ("shape", SHAPES), ("fingers", (3, 4))):
            for v in values:
                sub = [r for r in rows if r[key] == v]
                if sub:
                    out.append(_row(f"{key} {v}", sub))
        sims = statistics.median(r["simulated_s"] for r in rows)
        out.append(f"\nSimulated time per plan: median {sims:.2f} s.")
        statuses: dict[str, int] = {}
        for r in rows:
            statuses[r["status"]] = statuses.get(r["status"], 0) + 1
        out.append("Outcomes: " + ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())))
        fails: dict[str, int] = {}
        for r in rows:
            for d in r["failed_directions"]:
                fails[d] = fails.get(d, 0) + 1
        if fails:
            out.append(
                "Pushes not held (plans): " + ", ".join(f"{k} {v}" for k, v in fails.items())
            )
    if examples:
        out += [
            "",
            "| example | plan | simulation | failed pushes | wall [s] |",
            "|---|---|---|---|---|",
        ]
        for r in examples:
            failed = ", ".join(r["failed_directions"]) or "-"
            out.append(
                f"| {r['name']} | {r['plan_status']} | {r['status']} | {failed} "
                f"| {r['wall_s']:.2f} |"
            )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None, help="output folder (default: a new temp folder)")
    ap.add_argument("--quick", action="store_true", help="the suite's quick subset")
    ap.add_argument("--no-examples", action="store_true", help="the suite only")
    ap.add_argument("--cache-dir", default=None, help="workspace models (default: settings)")
    ap.add_argument("--samples", type=int, default=None, help="workspace samples per finger")
    ap.add_argument(
        "--k-tangent",
        type=float,
        default=None,
        help="[N/m] re-derive the packets with this tangential stiffness (a what-if)",
    )
    ap.add_argument(
        "--friction-safety",
        type=float,
        default=None,
        help="plan every request with this grip.friction_safety (a what-if; default 1.5)",
    )
    ap.add_argument(
        "--min-normal-force",
        type=float,
        default=None,
        help="[N] plan every request with this grip.min_normal_force (a what-if; default 1)",
    )
    ap.add_argument(
        "--hold-damping-ratios",
        default="",
        help="comma list: every plan executed once more at each grip damping ratio (what-if)",
    )
    args = ap.parse_args(argv)
    ratios = tuple(float(z) for z in args.hold_damping_ratios.split(",") if z.strip())
    settings = get_settings()
    cache = Path(args.cache_dir) if args.cache_dir else settings.cache_dir
    params = BuildParameters(
        resolution=settings.workspace_resolution,
        samples=args.samples or settings.workspace_samples,
    )
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="grasp-holds-"))
    out.mkdir(parents=True, exist_ok=True)
    rows, examples = [], []
    requests = suite(args.seed, args.quick)
    for k, (name, req) in enumerate(requests):
        update = {}
        if args.friction_safety is not None:
            update["friction_safety"] = args.friction_safety
        if args.min_normal_force is not None:
            update["min_normal_force"] = args.min_normal_force
        if update:
            req = req.model_copy(update={"grip": req.grip.model_copy(update=update)})
        rows.append(run_one(name, req, cache, params, args.k_tangent, ratios))
        r = rows[-1]
        print(
            f"[{k + 1}/{len(requests)}] {name}: {r['status']}, {r['wall_s']:.1f} s",
            file=sys.stderr,
            flush=True,
        )
    if not args.no_examples:
        for name in EXAMPLE_PLANS:
            doc = (examples_dir() / f"{name}.json").read_text()
            req = PlanRequest.model_validate_json(doc)
            examples.append(run_one(name, req, cache, params, args.k_tangent, ratios))
            print(f"{name}: {examples[-1]['status']}", file=sys.stderr, flush=True)
    doc = {
        "seed": args.seed,
        "quick": args.quick,
        "k_tangent": args.k_tangent,
        "friction_safety": args.friction_safety,
        "min_normal_force": args.min_normal_force,
        "hold_damping_ratios": list(ratios),
        "rows": rows,
        "examples": examples,
    }
    (out / "results.json").write_text(json.dumps(doc, indent=2))
    md = markdown(rows, examples)
    for z in ratios:
        strict = sum(r["hold_damping_ratios"][f"{z:g}"][0] for r in rows)
        dgb = sum(r["hold_damping_ratios"][f"{z:g}"][1] for r in rows)
        md += f"\nGrip damping ratio {z:g} (what-if, same plans): {strict} of {len(rows)} "
        md += f"held strictly, {dgb} under DexGraspBench's thresholds.\n"
    (out / "results.md").write_text(md)
    print(md)
    print(out, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
