"""A synthetic many-fingered hand for scaling benchmarks: n/2 Utah/MIT-style fingers along
the palm's top edge and n/2 opposed thumbs along its bottom edge, 30 mm apart, each with
an abduction and three flexion joints (43, 33, 25 mm phalanges, a 9.5 mm fingertip).

    python benchmarks/many_fingers.py [--fingers 8 16] [--repeat 3]
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from robot_models.hand import Hand
from robot_models.spec import parse_spec
from robot_models.surfaces import Cylinder
from robot_models.workspace import BuildParameters, WorkspaceModel, load_or_build
from solvers.society.conditioning_agent import plan
from solvers.society.grasp_model import PlanSettings
from solvers.society.plan import PlanProblem

LINKS = (0.043, 0.033, 0.025)
TIP = 0.0095


def _finger(name: str, xyz: tuple[float, float, float], rpy: tuple[float, float, float]) -> str:
    deg = math.pi / 180
    joints = [
        ("abduction", (1, 0, 0), xyz, rpy, (-30 * deg, 30 * deg)),
        ("proximal", (0, 1, 0), (0, 0, 0), (0, 0, 0), (-10 * deg, 90 * deg)),
        ("medial", (0, 1, 0), (0, 0, LINKS[0]), (0, 0, 0), (0.0, 90 * deg)),
        ("distal", (0, 1, 0), (0, 0, LINKS[1]), (0, 0, 0), (0.0, 90 * deg)),
    ]
    out, parent = [], "palm"
    for jn, axis, o, r, (lo, hi) in joints:
        link = f"{name}_{jn}_link"
        out.append(
            f'<joint name="{name}_{jn}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{link}"/><origin xyz="{o[0]} {o[1]} {o[2]}" '
            f'rpy="{r[0]} {r[1]} {r[2]}"/><axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>'
            f'<limit lower="{lo}" upper="{hi}" effort="5" velocity="6"/></joint>'
        )
        out.append(f'<link name="{link}"/>')
        parent = link
    out.append(
        f'<joint name="{name}_tip_joint" type="fixed"><parent link="{parent}"/>'
        f'<child link="{name}_tip"/><origin xyz="0 0 {LINKS[2]}"/></joint>'
    )
    out.append(
        f'<link name="{name}_tip"><collision><geometry><sphere radius="{TIP}"/>'
        f"</geometry></collision></link>"
    )
    return "\n".join(out)


def many_finger_hand(n: int) -> Hand:
    if n % 2:
        raise ValueError("an even number of fingers")
    half = n // 2
    ys = (np.arange(half) - (half - 1) / 2) * 0.03
    parts = [
        '<robot name="many"><link name="palm"><collision><origin xyz="-0.015 0 0"/>'
        f'<geometry><box size="0.03 {0.03 * half + 0.03} 0.1"/></geometry></collision>'
        "</link>"
    ]
    fingers = {}
    for k, y in enumerate(ys):
        parts.append(_finger(f"f{k}", (0.0, float(y), 0.05), (0.0, 0.0, 0.0)))
        parts.append(_finger(f"t{k}", (0.015, float(y), -0.03), (math.pi, -math.pi / 2, 0.0)))
        fingers[f"f{k}"] = {"tip_frame": f"f{k}_tip", "tip_radius": TIP}
        fingers[f"t{k}"] = {"tip_frame": f"t{k}_tip", "tip_radius": TIP}
    parts.append("</robot>")
    spec = parse_spec(
        {
            "name": f"many{n}",
            "kind": "hand",
            "urdf": "inline",
            "palm_frame": "palm",
            "fingers": fingers,
        }
    )
    return Hand("\n".join(parts), spec)  # type: ignore[arg-type]


def many_finger_problem(
    hand: Hand, workspaces: dict[str, WorkspaceModel] | None = None
) -> PlanProblem:
    """The stability task on a cylinder long enough for all the hand's fingers (40
    iterations at most, 120 s); without workspace models the problem serves the closing
    search alone."""
    n = len(hand.finger_names)
    return PlanProblem(
        surface=Cylinder(0.0508, 0.03 * n + 0.1),
        fingers=hand.finger_names,
        stability=np.ones(6),
        anticipated=np.zeros(6),
        hand=hand,
        workspaces=workspaces or {},
        settings=PlanSettings(torque_scale=0.0508),
        max_iterations=40,
        deadline_s=120,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fingers", type=int, nargs="+", default=[8, 16])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    cache = Path(tempfile.mkdtemp())
    print(
        "| contacts | plan [ms] | per iteration [ms] | iterations | status | rank | "
        "workspace builds [s] |"
    )
    print("|---:|---:|---:|---:|---|---:|---:|")
    for n in args.fingers:
        hand = many_finger_hand(n)
        t0 = time.perf_counter()
        ws = {
            f: load_or_build(hand, f, cache, BuildParameters(samples=2**14))
            for f in hand.finger_names
        }
        build = time.perf_counter() - t0
        problem = many_finger_problem(hand, ws)
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            p = plan(problem)
            times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        print(
            f"| {n} | {1e3 * med:.0f} | {1e3 * med / max(p.iterations, 1):.0f} | "
            f"{p.iterations} | {p.status} | {p.metrics.wrench_rank} | {build:.1f} |"
        )


if __name__ == "__main__":
    main()
