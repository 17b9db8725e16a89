"""Plans before and after a change, compared bit for bit: does a speed lever leave every plan
as it was?

Each request (the examples, the grasp suite's requests) is planned as the service plans it
(``service.planning.run_plan``) with its deadline lifted to 600 s, so that no plan depends on
the machine's speed, and its plan is hashed: status, hand pose, contacts, fingers, metrics,
forces, the whole trajectory and the iteration count (not the solve counts or times). With
``--baseline REF`` the ref's code (``git archive``) plans the same requests in a second
process first, and the hashes are compared; the exit code is 1 when any plan differs.

    python benchmarks/plan_fingerprints.py [--baseline REF] [--suite-every K]
        [--no-examples] [--out FILE.json]
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import hashlib  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import TYPE_CHECKING  # noqa: E402

if TYPE_CHECKING:
    from schemas.plan import PlanRequest

ROOT = Path(__file__).resolve().parent.parent
HASHED = ("status", "hand_pose", "contacts", "fingers", "metrics", "forces", "trajectory")


def fingerprint(plan: dict) -> str:
    """The hash of a served plan's (``Plan.model_dump(mode="json")``) outcome."""
    keep = {k: plan.get(k) for k in (*HASHED, "iterations")}
    # derived from the contacts' positions, and absent before 2026-12-22: left out, so that
    # plans from before then compare
    keep["contacts"] = [
        {k: v for k, v in c.items() if k != "on_edge"} for c in keep.get("contacts") or []
    ]
    return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:16]


def request_files(folder: Path, examples: bool, suite_every: int) -> list[Path]:
    """The requests as JSON files: the examples' plan requests (their own files: a worker
    resolves their mesh files itself) and every ``suite_every``-th grasp-suite request
    (seed 0), written by this tree so both sides plan the same requests."""
    sys.path.insert(0, str(ROOT))
    from benchmarks.grasps import suite
    from service.examples import examples_dir

    paths = []
    if examples:
        paths += [f for f in sorted(examples_dir().glob("*.json")) if f.stem[:8] != "analysis"]
    if suite_every > 0:
        folder.mkdir(parents=True, exist_ok=True)
        for name, req in suite(0)[::suite_every]:
            path = folder / f"{name}.json"
            path.write_text(req.model_dump_json())
            paths.append(path)
    return paths


def lifted(req: PlanRequest) -> PlanRequest:
    """The request with its deadline lifted to 600 s, so that no plan depends on the
    machine's speed. The deadline is an option: a top-level ``deadline_s`` given to
    ``model_copy`` was silently ignored until 2026-12-22, so a plan near the 10 s default
    could depend on the load."""
    return req.model_copy(update={"options": req.options.model_copy(update={"deadline_s": 600.0})})


def worker(paths: list[str]) -> None:
    """Plan each request file with the code on sys.path, its deadline lifted; one JSON line
    per plan."""
    sys.path.insert(0, str(Path.cwd()))
    from schemas.plan import PlanRequest
    from service.cli.common import build_parameters, load_request
    from service.cli.mesh_files import resolve_mesh_file
    from service.planning import run_plan
    from service.settings import get_settings

    params, cache = build_parameters(), get_settings().cache_dir
    for p in paths:
        req = resolve_mesh_file(load_request(p, PlanRequest), None, p)
        req = lifted(req)
        t0 = time.perf_counter()
        plan = run_plan(req, cache, params, None).model_dump(mode="json")
        row = {"request": Path(p).stem, "hash": fingerprint(plan), "status": plan["status"]}
        print(json.dumps({**row, "plan_s": round(time.perf_counter() - t0, 3)}), flush=True)


def checkout(ref: str, folder: Path) -> Path:
    """The tracked files of this repository at git ``ref``, extracted into ``folder``."""
    folder.mkdir(parents=True)
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", ref], capture_output=True, check=True
    )
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive.stdout, check=True)
    return folder


def _plan_all(tree: Path, paths: list[Path]) -> dict[str, dict]:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", *map(str, paths)]
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, check=True)
    rows = [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]
    return {r["request"]: r for r in rows}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", default=None, help="git ref whose plans to compare with")
    ap.add_argument("--suite-every", type=int, default=1, help="every K-th suite request (0: none)")
    ap.add_argument("--no-examples", action="store_true")
    ap.add_argument("--out", default=None, help="write the fingerprints here (JSON)")
    ap.add_argument("--worker", nargs="*", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker is not None:
        worker(args.worker)
        return 0
    with tempfile.TemporaryDirectory(prefix="plan-fingerprints-") as tmp:
        paths = request_files(Path(tmp) / "requests", not args.no_examples, args.suite_every)
        base = None
        if args.baseline is not None:
            tree = checkout(args.baseline, Path(tmp) / "base")
            base = _plan_all(tree, paths)
        now = _plan_all(ROOT, paths)
    differ = (
        [] if base is None else [k for k in now if base.get(k, {}).get("hash") != now[k]["hash"]]
    )
    for name, row in now.items():
        mark = " DIFFERS" if name in differ else ""
        print(f"{name:28s} {row['hash']} {row['status']:12s} {row['plan_s']:7.2f} s{mark}")
    if base is not None:
        t_base = sum(r["plan_s"] for r in base.values())
        t_now = sum(r["plan_s"] for r in now.values())
        print(
            f"\n{len(now) - len(differ)} of {len(now)} plans identical to {args.baseline}"
            f" (planned one after the other: {t_base:.1f} s before, {t_now:.1f} s now)"
        )
        for name in differ:
            print(
                f"  differs: {name} ({base.get(name, {}).get('status')} -> {now[name]['status']})"
            )
    if args.out:
        Path(args.out).write_text(json.dumps({"now": now, "baseline": base}, indent=1))
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
