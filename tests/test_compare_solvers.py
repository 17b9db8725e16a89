"""The solver comparison's quick mode runs and checks its solvers against the reference."""

from __future__ import annotations

import json

from service.cli import main


def test_quick_comparison_writes_results(tmp_path, capsys) -> None:
    out = tmp_path / "cmp"
    assert main(["compare-solvers", "--out", str(out), "--quick"]) == 0
    doc = json.loads((out / "results.json").read_text())
    rows = doc["subproblems"]
    direct = [r for r in rows if r["solver"] == "clarabel (direct)"]
    assert {r["subproblem"] for r in direct} >= {"capability", "task_error", "migration_qp"}
    for r in direct:  # the fast path agrees with the high-accuracy reference
        assert r["statuses"].get("optimal", 0) >= 1
        assert r["max_gap"] is not None and r["max_gap"] < 1e-6
        assert r["max_violation"] is not None and r["max_violation"] < 1e-6
    assert (out / "results.md").read_text().startswith("| subproblem |")
    assert list(out.glob("time_*.png"))
    assert all(p["status"] in ("met", "best_effort") for p in doc["plans"])
