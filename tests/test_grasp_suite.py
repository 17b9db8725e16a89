"""The grasp suite (benchmarks/grasps.py): its quick mode runs, its numbers are consistent, its
requests are seeded, and its existence check can say no."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from robot_models.registry import load_hand
from robot_models.workspace import load_or_build
from schemas.plan import PlanRequest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "grasps.py"
STATUSES = {"met", "best_effort", "stalled", "deadline", "infeasible", "unreachable"}


def _module():
    """benchmarks/grasps.py, imported by path (benchmarks/ is no package)."""
    if "grasp_suite" not in sys.modules:
        spec = importlib.util.spec_from_file_location("grasp_suite", SCRIPT)
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        sys.modules["grasp_suite"] = mod  # its dataclasses look their module up
        env = dict(os.environ)
        spec.loader.exec_module(mod)  # it pins BLAS threads for its own runs: undo that here
        os.environ.clear()
        os.environ.update(env)
    return sys.modules["grasp_suite"]


@pytest.fixture(scope="module")
def quick(tmp_path_factory, workspace_cache):
    cache, params = workspace_cache
    out = tmp_path_factory.mktemp("grasp-suite")
    args = ["--quick", "--out", str(out), "--cache-dir", str(cache)]
    res = subprocess.run(
        [sys.executable, str(SCRIPT), *args, "--samples", str(params.samples)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads((out / "results.json").read_text()), out, res.stdout


def _rate(rows, key) -> float:
    return sum(bool(r[key]) for r in rows) / len(rows)


def test_quick_mode_rows_are_consistent(quick) -> None:
    """Every row is a plan of its own request; met implies force closure and holds; a plan
    in force closure counts as a closing grasp that exists."""
    doc, _, _ = quick
    rows = doc["rows"]
    assert len(rows) == len(_module().QUICK)
    assert {r["hand"] for r in rows} == {"utah_mit", "allegro"}
    for r in rows:
        req = PlanRequest.model_validate(r["request"])
        assert (req.hand, len(req.fingers), req.object.type) == (
            r["hand"],
            r["fingers"],
            r["shape"],
        )
        assert req.fingers[0] == "thumb"
        assert 0.05 <= r["mass"] <= 0.5 and r["friction"] in (0.3, 0.5, 0.8)
        assert r["status"] in STATUSES
        assert r["met"] == (r["status"] == "met")
        if r["met"]:  # a stability task: met is force closure with grip forces that hold
            assert r["force_closure"] and r["holds"]
        if r["epsilon"] > 0:  # the 8-edge pyramids lie inside the cones
            assert r["force_closure"]
        assert (r["grip_margin"] is not None) == r["holds"]
        if r["holds"]:
            assert r["grip_margin"] >= 0
        assert r["exists"] == (r["search_found"] or r["force_closure"])
        assert r["wall_s"] > 0 and r["planner_s"] <= r["wall_s"]
        w = r["witness"]
        assert (w is not None) == r["search_found"]
        if w is not None:  # the witness, analysed as a plan's grasp is, closes too
            assert w["force_closure"] and w["closure_margin"] > 0
    assert any(r["search_found"] for r in rows)


def test_quick_mode_aggregates_follow_from_the_rows(quick) -> None:
    """The aggregate rates, counts and medians are those of the rows, group by group."""
    doc, _, _ = quick
    rows = doc["rows"]
    groups = doc["aggregate"]
    assert set(groups) == {"all", "hand", "shape", "fingers"}
    for kind, by in groups.items():
        assert sum(a["n"] for a in by.values()) == len(rows)
        for key, a in by.items():
            sub = rows if kind == "all" else [r for r in rows if str(r[kind]) == key]
            assert a["n"] == len(sub) and sum(a["statuses"].values()) == len(sub)
            for name, col in (
                ("met_rate", "met"),
                ("force_closure_rate", "force_closure"),
                ("holds_rate", "holds"),
            ):
                assert 0 <= a[name] <= 1
                assert a[name] == pytest.approx(_rate(sub, col))
            assert a["met_rate"] <= min(a["force_closure_rate"], a["holds_rate"])
            exists = [r for r in sub if r["exists"]]
            assert a["exists"] == len(exists) >= a["search_found"]
            if exists:
                assert a["closure_where_exists"] == pytest.approx(_rate(exists, "force_closure"))
            times = [r["wall_s"] for r in sub]
            assert a["wall_s_median"] == pytest.approx(np.median(times))
            assert min(times) <= a["wall_s_median"] <= a["wall_s_p90"] <= max(times)
            assert a["epsilon_median"] == pytest.approx(np.median([r["epsilon"] for r in sub]))


def test_quick_mode_writes_its_tables(quick) -> None:
    """results.md has the aggregate and the per-request tables, also printed on stdout."""
    doc, out, stdout = quick
    md = (out / "results.md").read_text()
    assert md.startswith("| group |")
    for r in doc["rows"]:
        assert f"| {r['name']} |" in md
    assert md in stdout and stdout.startswith("grasp suite:")


def test_requests_are_seeded() -> None:
    """The same seed gives the same requests, another seed others; quick is a subset."""
    mod = _module()
    a, b, c = mod.suite(0), mod.suite(0), mod.suite(1)
    assert len(a) >= 40
    assert [r.model_dump() for _, r in a] == [r.model_dump() for _, r in b]
    assert [r.model_dump() for _, r in a] != [r.model_dump() for _, r in c]
    full = {n: r.model_dump() for n, r in a}
    assert all(full[n] == r.model_dump() for n, r in mod.suite(0, quick=True))
    kinds = {(r.hand, len(r.fingers), r.object.type, r.friction) for _, r in a}
    assert {k[:3] for k in kinds} == {
        (h, n, s) for h in mod.HANDS for n in (3, 4) for s in mod.SHAPES
    }
    assert {k[3] for k in kinds} == {0.3, 0.5, 0.8}


def test_existence_check_finds_no_grasp_of_an_object_too_big_to_span(workspace_cache) -> None:
    """A 16 cm-radius ball is beyond the Utah/MIT hand's span (its fingertips' workspaces, some
    15 cm across, cover a cap of under 30 degrees, and points within a cap of 90 - atan(mu)
    degrees are never in force closure): the search finds no witness."""
    mod = _module()
    cache, params = workspace_cache
    hand = load_hand("utah_mit")
    fingers = ["thumb", "index", "middle"]
    models = {f: load_or_build(hand, f, cache, params) for f in fingers}
    req = PlanRequest.model_validate(
        {"hand": "utah_mit", "object": {"type": "sphere", "radius": 0.16}, "fingers": fingers}
    )
    assert mod.closing_witness(req, hand, models, 0) is None
