"""Timed re-solves: one problem object per (subproblem, solver, shape), as the planner keeps
them, and the second of two calls timed."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar, cast

from solvers.programs.status import SolverOptions

T = TypeVar("T")


class ProblemCache:
    """One problem object per (subproblem, solver, shape) for a run: the timings are
    re-solves, not first builds."""

    def __init__(self) -> None:
        self._built: dict[tuple[object, ...], object] = {}

    def get(
        self, kind: str, opt: SolverOptions, key: tuple[object, ...], make: Callable[[], T]
    ) -> T:
        """The problem built for (kind, opt, key), built by ``make`` the first time."""
        k = (kind, opt, key)
        if k not in self._built:
            self._built[k] = make()
        return cast(T, self._built[k])


def timed(call: Callable[[], T], warm: bool = True) -> tuple[T, float]:
    """The result and seconds [s] of the second of two calls (the first may compile the
    problem)."""
    if warm:
        call()
    t0 = time.perf_counter()
    out = call()
    return out, time.perf_counter() - t0
