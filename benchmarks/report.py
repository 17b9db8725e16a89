"""Regenerate docs/benchmarks.md: run every benchmark in turn and write their tables.

    python benchmarks/report.py [--quick] [--only SCRIPT ...]

About 12 minutes on 2 cores (workspace models from the settings' cache; the first run builds
them). Each section says what it measures; the figures are this run's. ``--only grasps.py``
runs just that section and splices it into the existing docs/benchmarks.md (replacing the
section of the same title, or appending it), leaving the other sections as they are.
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
DOCS = HERE.parent / "docs" / "benchmarks.md"

SECTIONS = [
    (
        "Subproblems: fast path vs cvxpy vs the bare solver",
        "subproblems.py",
        ["--repeat", "300"],
        "Random contacts on a sphere or the paper's cylinder, random ellipsoid capability sets, "
        "a 12-wrench task set; fingers of 4 joints for the QPs. **bare**: time inside the solver "
        "library on a re-solve (its in-place update, where OSQP refactors, plus its solve call); "
        "**fast**: the whole fast-path call (data written into the prebuilt pattern, update, "
        "solve, unpacking); **cvxpy**: the DPP re-solve of the same problem. Goal: fast within "
        "2x of bare at 4 contacts.",
    ),
    (
        "Plans: the paper's experiments and the Allegro grasps",
        "plans.py",
        ["--repeat", "5"],
        "Median of 5 plans per example (workspace models loaded), single-threaded BLAS; "
        '"in units": the plan\'s cost in bare 4-contact Clarabel SOCP solves measured in the '
        'same run; "in solvers": time inside the solver libraries. The paper\'s four-finger '
        "plan took 5.6 s of VAX 750 CPU; goal here: Fig. 7 under 100 ms on one core, time "
        "outside the solvers under half.",
    ),
    (
        "Scaling, throughput, HTTP latency, workspace builds",
        "performance.py",
        [],
        "Plan time against the number of contacts (1-4 fingers of the Utah/MIT-style hand on "
        "the 4 in cylinder) and the task-set size; plans per second with 1 and 2 worker "
        "processes (goal: 2 workers at least 1.8x); HTTP latency of POST /v1/plans (an already "
        "computed plan: the service's own cost) and POST /v1/analyses under 1, 4, 16 "
        "concurrent clients on loopback; workspace-model build time and cache-hit load.",
    ),
    (
        "Planner before / after (issue 15), measured in one run",
        "planner_ab.py",
        [
            "--rounds",
            "2",
            "--repeat",
            "2",
            "--examples",
            "fig4_two_sites,fig7_four_fingers,fig7_three_fingers,allegro_sphere",
        ],
        "The baseline commit's code (`base`, its defaults: the paper's virtual displacements) "
        "and this tree (`virtual`: every lever but the gradient step; `gradient`: as it plans "
        "by default) run alternately, one worker process each per round, each planning every "
        "example warm on one core and measuring the unit (one bare 4-contact Clarabel "
        "capability SOCP) in the same process; medians over rounds of each worker's median. "
        "The levers: the hand's task step as one QP from the analytic twist gradient (one "
        "task-error evaluation per step tried, not 12); closing sweeps in one batched "
        "kinematics and distance pass; the IK step's box QP by active sets (no solver call); "
        "fingertip and Jacobian from one Pinocchio pass; the starts ranked by a loose-"
        "tolerance task error. Goal (issue 15): Fig. 7 at most 400 units.",
    ),
    (
        "More contacts: a synthetic many-fingered hand",
        "many_fingers.py",
        ["--repeat", "2"],
        "n/2 Utah/MIT-style fingers and n/2 opposed thumbs (`benchmarks/many_fingers.py`) on a "
        "cylinder long enough for all of them; workspace models at 2^14 samples; at most 40 "
        "iterations.",
    ),
    (
        "Grasp suite: force closure, grip forces and met, against an independent existence check",
        "grasps.py",
        ["--seed", "0"],
        "48 plan requests generated from the seed (`benchmarks/grasps.py`): the Utah/MIT-style "
        "and the Allegro hand, three fingers (the thumb and two others) and four, cylinders, "
        "spheres, ellipsoids and rounded boxes of 2.2-5.5 cm radii / semi-axes / half extents "
        "(cylinders 8-20 cm long) at (0.5, 0, 0.3) m offset by up to 2 cm and turned about z, "
        "mu in {0.3, 0.5, 0.8}, masses 0.05-0.5 kg under gravity, the stability task [1]*6, "
        "default options; each planned by `service.planning.run_plan` as `grasp-society plan` "
        "does. **Whether a closing grasp exists** is decided without the planner, by a "
        "brute-force search: 800 surface samples, 1000 random hand poses (uniform rotations, "
        "the object's centre around the fingers' workspace centroids); in each pose, the "
        "points each finger reaches (its fingertip-centre target, the tip radius and the "
        "virtual margin off the surface, inside its workspace model's reachable bins, eroded "
        "by one bin); of those, layouts ranked by how well the thumb opposes the other fingers; "
        "the best 60 checked exactly: rank 6 and a strictly interior internal force "
        "(`force_closure_margin` on `object_only_system`, the request's mu), every finger's IK "
        "lookup reaching its target within its joint limits, and the whole hand (touching "
        "fingertips included) within 2 mm of the object's surface (coal). A layout that "
        "passes is a witness; the search can miss a grasp, never invent one, and a plan in "
        "force closure is a witness too, so *closing grasp exists* counts the requests with "
        "either. **force closure**: the plan's contacts in force closure (rank 6, epsilon > 0); "
        "**holds**: its grip forces exist (`forces.holds`: the weight and the minimum normal "
        "force inside the safety cones, within the fingers' torques); **met**: status `met` "
        "(force closure and holds); epsilon, task error, grip margin (min_i mu f_n,i - "
        "|f_t,i|, of the plans that hold) are medians; wall is the wall time of `run_plan` "
        "(workspace models loaded from the disk cache), CPU its process time (on this shared "
        "machine other work stretches the wall time, and a plan whose wall time passes its "
        "10 s `deadline_s` ends `deadline`). The witness column gives the "
        "witness's own epsilon and whether grip forces hold it (the same analysis as a plan's). "
        "Target (issue 11): force closure on at least 95 % of the requests for which a "
        "closing grasp exists.",
    ),
    (
        "Mesh objects: plans on real meshes, surface queries",
        "meshes.py",
        [],
        "Every mesh of `shared/data/meshes` (19: robosuite household objects, pybullet_data's "
        "duck, teddy, bunny and ten random objects; MANIFEST.md gives sources, licences and "
        "scales) with the Utah/MIT-style hand (four fingers) and the Allegro hand (thumb, "
        "index, middle), planned by `service.planning.run_plan` as `grasp-society plan "
        "--object` does: 0.1 kg at (0.5, 0, 0.3) m, mu 0.5, the stability task [1]*6, "
        "deadline 30 s. The two open meshes (can, bottle) cannot be closed safely and are "
        'planned on their convex hulls (`"repair": "convex_hull"`). A pair *fits* when '
        "the object's smallest extent is 4-11 cm (the sizes the grasp suite plans on). "
        "Surface queries: the median CPU time per query (this thread's, so other work on the "
        "machine does not count) of coal's closest point, the full surface point (Phong "
        "normal, tangent frame and rates) and the signed distance, against the analytic "
        "shapes. Targets (issue 14): force closure on at least 80 % of the pairs that fit; a "
        "projection under 50 us on a 10k-face mesh.",
    ),
    (
        "New plans over HTTP: the warm plan workers",
        "http_plans.py",
        ["--plans", "16"],
        "Distinct Fig. 5 requests (each a new plan id: the friction differs by 1e-6 steps) "
        "planned in this process and POSTed synchronously to a live server on loopback with 2 "
        "warm plan workers (`service/plan_pool.py`: models kept between plans), once the "
        "server's workspace warm-up is done; the same requests in process and over HTTP, each "
        "client a thread with one keep-alive `httpx.Client` (one made per request spends about "
        "60 ms on its TLS context, the client's cost: before 2026-12-17 this benchmark counted "
        "it, and compared different requests, and gave 95 ms). Overhead: the medians' "
        "difference, the median of each request's difference (both carry the noise of "
        "planning the same request twice), and the latency less the plan's own planning time "
        "(`solver.total_time_s`, measured in the worker): the service's own share. Targets "
        "(issue 15): at most 10 ms overhead, at least 20 distinct plans/s from 2 clients.",
    ),
]


def splice(lines: list[str], sections: dict[str, list[str]]) -> list[str]:
    """The report's lines with each given section (by its title) replaced, or appended."""
    out: list[str] = []
    skipping = False
    for line in lines:
        if line.startswith("## "):
            title = line[3:]
            skipping = title in sections
            if skipping:
                out += sections.pop(title)
        if not skipping:
            out.append(line)
    for body in sections.values():
        out += ["", *body]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run)")
    ap.add_argument(
        "--only",
        nargs="+",
        choices=[s[1] for s in SECTIONS],
        help="run only these sections and splice them into the existing report",
    )
    args = ap.parse_args()
    out = [
        "# Benchmarks",
        "",
        f"Regenerated by `python benchmarks/report.py` on {time.strftime('%Y-%m-%d')}, "
        f"{platform.processor() or platform.machine()}, Python "
        f"{platform.python_version()}, one process per section. The machine is shared "
        "and noisy: compare within a table. Solver choices: docs/solvers.md.",
        "",
    ]
    sections: dict[str, list[str]] = {}
    for title, script, extra, prose in SECTIONS:
        if args.only and script not in args.only:
            continue
        if args.quick:
            extra = {
                "subproblems.py": ["--repeat", "30", "--sizes", "1", "4"],
                "plans.py": ["--repeat", "1"],
                "performance.py": ["--quick"],
                "many_fingers.py": ["--repeat", "1", "--fingers", "8"],
                "grasps.py": ["--quick"],
                "meshes.py": ["--only", "bread", "duck_vhacd", "--quick"],
                "planner_ab.py": ["--rounds", "1", "--repeat", "1", "--examples", "fig4_two_sites"],
            }[script]
        print(f"running {script} ...", file=sys.stderr, flush=True)
        res = subprocess.run(
            [sys.executable, str(HERE / script), *extra],
            capture_output=True,
            text=True,
            timeout=1800,
        )
        tables = [
            line
            for line in res.stdout.splitlines()
            if line.startswith(("|", "unit:", "throughput", "grasp suite:")) or not line.strip()
        ]
        cmd = f"`python benchmarks/{script} {' '.join(extra)}`"
        body = [f"## {title}", "", prose, "", cmd, "", *tables, ""]
        if res.returncode:
            body += ["**This section failed:**", "", "```", res.stderr[-2000:], "```", ""]
        sections[title] = body
    if args.only:
        out = splice(DOCS.read_text().splitlines(), sections)
    else:
        out += [line for body in sections.values() for line in body]
    DOCS.write_text("\n".join(out).rstrip() + "\n")
    print(DOCS)


if __name__ == "__main__":
    main()
