"""benchmarks/scaling.py: its power-law fits recover known laws, its task sets have the
sizes it reports, and its table states the fit of the rows it is given."""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "scaling.py"


def _module():
    """benchmarks/scaling.py, imported by path (it pins BLAS threads: undone here)."""
    if "scaling_benchmark" not in sys.modules:
        spec = importlib.util.spec_from_file_location("scaling_benchmark", SCRIPT)
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        sys.modules["scaling_benchmark"] = mod
        env = dict(os.environ)
        spec.loader.exec_module(mod)
        os.environ.clear()
        os.environ.update(env)
    return sys.modules["scaling_benchmark"]


def test_the_fit_recovers_an_exact_power_law_in_one_and_two_variables() -> None:
    fit = _module().fit
    n = np.array([2.0, 3, 4, 8, 16])
    b, worst = fit(n, 0.7 * n**1.3)
    assert b == pytest.approx([np.log(0.7), 1.3], abs=1e-12)
    assert worst < 1e-12
    X = np.array([[n_, k] for n_ in (2.0, 4, 16) for k in (1.0, 4, 12)])
    b, worst = fit(X, 0.05 * X[:, 0] ** 0.9 * X[:, 1] ** 1.1)
    assert b == pytest.approx([np.log(0.05), 0.9, 1.1], abs=1e-12)
    assert worst < 1e-12
    noisy = 0.05 * X[:, 0] ** 0.9 * X[:, 1] ** 1.1 * np.where(np.arange(len(X)) == 3, 1.2, 1.0)
    assert fit(X, noisy)[1] > 0.05  # a point off the law shows in the fit's largest error


def test_the_task_sets_have_the_sizes_the_grid_reports() -> None:
    m = _module()
    rng = np.random.default_rng(0)
    for k in m.TASK_SIZES:
        T = m.tasks_of_size(k, rng)
        assert T.size == k
        load = T.wrenches.mean(axis=0)  # the +- stability pairs cancel about the load
        assert np.allclose(T.wrenches - load, 0.0) == (k == 1)


def test_the_table_states_the_fit_of_its_rows() -> None:
    m = _module()
    grid = [
        {
            "contacts": n,
            "tasks": k,
            "bare_ms": 0.06 * n**0.9 * k**1.05,
            "fast_ms": 0.09 * n**0.8 * k,
            "iterations": 10,
        }
        for n in m.CONTACTS
        for k in m.TASK_SIZES
    ]
    syn = [
        {
            "plan": f"synthetic {n}",
            "contacts": n,
            "tasks": 12,
            "plan_ms": 50.0 * n**1.5,
            "iterations": 10,
            "per_iteration_ms": 5.0 * n**1.5,
            "solves": 100,
            "status": "met",
        }
        for n in m.SYNTHETIC
    ]
    md = m.markdown(grid, {"Plans against contacts: the synthetic hand": syn})
    assert "t = 0.060 ms x n^0.90 x K^1.05 (largest relative error 0 %)" in md
    assert "t = 0.090 ms x n^0.80 x K^1.00" in md
    assert "plan: t = 50.0 ms x n^1.50" in md
    assert "one iteration: t = 5.0 ms x n^1.50" in md
