"""benchmarks/planner_ab.py's phase timing: each phase adds up the time its functions'
calls take (a fake clock), what a variant's code lacks is left out, and every phase names
functions this tree has."""

from __future__ import annotations

import importlib
import sys
import types

import pytest

import benchmarks.planner_ab as ab


class _Clock:
    """perf_counter advancing by 1 s a call."""

    def __init__(self) -> None:
        self.t = 0.0

    def perf_counter(self) -> float:
        self.t += 1.0
        return self.t


def test_phases_add_up_their_functions_calls(monkeypatch: pytest.MonkeyPatch) -> None:
    mod = types.ModuleType("fake_phase_module")

    class Solver:
        def solve(self, x: int) -> int:
            return 2 * x

    def search(x: int) -> int:
        return x + 1

    mod.Solver, mod.search = Solver, search  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "fake_phase_module", mod)
    monkeypatch.setattr(ab, "time", _Clock())
    monkeypatch.setattr(
        ab,
        "PHASES",
        {
            "search": ("fake_phase_module:search",),
            "solves": ("fake_phase_module:Solver.solve",),
            "absent": ("fake_phase_module:nothing", "no_such_module_here:f"),
        },
    )
    totals = ab._timed_phases()
    assert mod.search(1) == 2 and mod.search(5) == 6  # the wrapped functions still answer
    assert mod.Solver().solve(3) == 6
    # each call: one clock reading before and one after, 1 s apart
    assert totals == {"search": 2.0, "solves": 1.0, "absent": 0.0}


def test_every_phase_names_a_function_of_this_tree() -> None:
    for phase, names in ab.PHASES.items():
        for name in names:
            module, attr = name.split(":")
            owner = importlib.import_module(module)
            for part in attr.split("."):
                owner = getattr(owner, part)
            assert callable(owner), (phase, name)
