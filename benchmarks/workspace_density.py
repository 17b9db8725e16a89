"""How densely must joint space be sampled for the workspace model's per-bin maximum to
match a local optimization started in that bin?

For several sample counts (with and without the random-search refinement) the index
finger's model is built; for a fixed random subset of bins, SLSQP maximizes the weighted
index W prod sigma subject to the fingertip staying in the bin and the joint limits,
started from every model's configuration for that bin. The best local optimum is the
reference; the table gives how many of those bins each model marks reachable and, over
those it does, its per-bin maximum relative to the reference; then build times.

    python benchmarks/workspace_density.py [--hand utah_mit] [--bins 120] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from scipy.optimize import minimize

from robot_models.registry import load_hand
from robot_models.workspace import BuildParameters, build_workspace


def local_optimum(finger, q0: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """SLSQP from q0: max index s.t. lo <= p(q) <= hi, joint limits."""
    scale = 1.0 / max(finger.conditioning(q0).index, 1e-12)

    def neg(q: np.ndarray) -> float:
        return -finger.conditioning(q).index * scale

    cons = [
        {"type": "ineq", "fun": lambda q: finger.fingertip(q) - lo},
        {"type": "ineq", "fun": lambda q: hi - finger.fingertip(q)},
    ]
    res = minimize(
        neg,
        q0,
        method="SLSQP",
        bounds=list(zip(finger.lower, finger.upper, strict=True)),
        constraints=cons,
        options={"maxiter": 200, "ftol": 1e-12},
    )
    q = np.clip(res.x, finger.lower, finger.upper)
    p = finger.fingertip(q)
    if np.all(p >= lo - 1e-7) and np.all(p <= hi + 1e-7):
        return float(finger.conditioning(q).index)
    return -np.inf


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--hand", default="utah_mit")
    ap.add_argument("--finger", default="index")
    ap.add_argument("--bins", type=int, default=120)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    hand = load_hand(args.hand)
    finger = hand.finger(args.finger)
    runs = []
    for log2n in (12, 14, 16, 18, 20):
        for it in (0, 30):  # raw samples; random search + null-space polish
            params = BuildParameters(
                samples=2**log2n, refine_iterations=it, polish_iterations=20 if it else 0
            )
            t0 = time.perf_counter()
            model = build_workspace(hand, args.finger, params, progress=lambda a, b: None)
            runs.append((log2n, it, time.perf_counter() - t0, model))
    biggest = runs[-1][3]
    rng = np.random.default_rng(0)
    chosen = biggest.bins[rng.choice(len(biggest.bins), args.bins, replace=False)]
    h = biggest.resolution
    ref = []
    t0 = time.perf_counter()
    for b in chosen:
        key = tuple(int(v) for v in b)
        starts = [m.configs[m._lut[key]] for *_, m in runs if key in m._lut]
        ref.append(max(local_optimum(finger, q, b * h, (b + 1) * h) for q in starts))
    t_ref = time.perf_counter() - t0
    ref_arr = np.array(ref)
    rows = []
    print(
        f"# Workspace density, {args.hand}/{args.finger}, {args.bins} bins, reference: best "
        f"SLSQP optimum in the bin ({t_ref:.1f} s)\n"
    )
    print(
        "| samples | refined | build [s] | bins | reference bins covered | median ratio | "
        "p10 ratio | covered bins within 5 % |"
    )
    print("|---:|:---:|---:|---:|---:|---:|---:|---:|")
    for log2n, it, dt, m in runs:
        ratios = []
        for b, r in zip(chosen, ref_arr, strict=True):
            i = m._lut.get(tuple(int(v) for v in b))
            ratios.append(m.index[i] / r if i is not None else 0.0)
        ra = np.array(ratios)
        covered = float(np.mean(ra > 0))
        rc = ra[ra > 0]
        row = {
            "samples": 2**log2n,
            "refined": bool(it),
            "build_s": round(dt, 3),
            "bins": len(m.bins),
            "covered": covered,
            "median_ratio": float(np.median(rc)),
            "p10_ratio": float(np.percentile(rc, 10)),
            "within_5pct": float(np.mean(rc >= 0.95)),
        }
        rows.append(row)
        print(
            f"| 2^{log2n} | {'yes' if it else 'no'} | {dt:.2f} | {len(m.bins)} | "
            f"{100 * covered:.1f} % | "
            f"{row['median_ratio']:.3f} | {row['p10_ratio']:.3f} | "
            f"{100 * row['within_5pct']:.0f} % |"
        )
    print("\nDefault build time per finger (2^18 samples, refined):\n")
    print("| hand | finger | build [s] | bins |")
    print("|---|---|---:|---:|")
    builds = []
    for hname in ("utah_mit", "allegro"):
        try:
            hh = load_hand(hname)
        except Exception as exc:  # example-robot-data may be absent
            print(f"| {hname} | - | skipped: {exc} | |")
            continue
        for fname in hh.finger_names:
            t0 = time.perf_counter()
            m = build_workspace(hh, fname, BuildParameters(), progress=lambda a, b: None)
            dt = time.perf_counter() - t0
            builds.append({"hand": hname, "finger": fname, "build_s": dt, "bins": len(m.bins)})
            print(f"| {hname} | {fname} | {dt:.2f} | {len(m.bins)} |")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"density": rows, "builds": builds}, fh, indent=2)


if __name__ == "__main__":
    main()
