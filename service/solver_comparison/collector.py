"""The measurements of every (subproblem, solver, size) and their summary rows."""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from typing import TypedDict

import numpy as np

USABLE = ("optimal", "inaccurate")  # statuses whose gap and violation are compared


class Row(TypedDict):
    """One summary row: times [ms], median iterations, status counts, and the largest
    objective gap to the reference and constraint violation (None when no usable solve)."""

    subproblem: str
    solver: str
    contacts: int
    median_ms: float
    p90_ms: float
    iterations: float
    statuses: dict[str, int]
    max_gap: float | None
    max_violation: float | None


@dataclass
class _Samples:
    seconds: list[float] = field(default_factory=list)
    iterations: list[int] = field(default_factory=list)
    statuses: list[str] = field(default_factory=list)
    gaps: list[float] = field(default_factory=list)
    violations: list[float] = field(default_factory=list)


class Collector:
    """Solves recorded per (subproblem, solver, contacts)."""

    def __init__(self) -> None:
        self.samples: dict[tuple[str, str, int], _Samples] = defaultdict(_Samples)

    def add(
        self,
        sub: str,
        solver: str,
        n: int,
        seconds: float,
        iterations: int,
        status: str,
        gap: float,
        violation: float,
    ) -> None:
        """One solve: its time [s], iterations, status, gap and violation (NaN if unusable)."""
        r = self.samples[(sub, solver, n)]
        r.seconds.append(seconds)
        r.iterations.append(iterations)
        r.statuses.append(status)
        r.gaps.append(gap)
        r.violations.append(violation)

    def table(self) -> list[Row]:
        """The summary rows, sorted by (subproblem, solver, contacts)."""
        out: list[Row] = []
        for (sub, solver, n), r in sorted(self.samples.items(), key=lambda kv: kv[0]):
            t = np.array(r.seconds) * 1e3
            ok = [
                g for g, s in zip(r.gaps, r.statuses, strict=True) if s in USABLE and np.isfinite(g)
            ]
            vi = [
                v
                for v, s in zip(r.violations, r.statuses, strict=True)
                if s in USABLE and np.isfinite(v)
            ]
            counts: dict[str, int] = defaultdict(int)
            for s in r.statuses:
                counts[s] += 1
            out.append(
                {
                    "subproblem": sub,
                    "solver": solver,
                    "contacts": n,
                    "median_ms": float(np.median(t)),
                    "p90_ms": float(np.percentile(t, 90)),
                    "iterations": float(np.median(r.iterations)),
                    "statuses": dict(counts),
                    "max_gap": float(max(ok)) if ok else None,
                    "max_violation": float(max(vi)) if vi else None,
                }
            )
        return out
