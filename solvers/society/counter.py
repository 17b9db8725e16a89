"""The plan's solver figures: how many solves, and the time spent inside the solvers."""

from __future__ import annotations

from dataclasses import dataclass

from solvers.programs.status import SolveInfo


@dataclass
class SolveCounter:
    solves: int = 0
    solve_time_s: float = 0.0  # [s]

    def add(self, info: SolveInfo) -> None:
        self.solves += 1
        self.solve_time_s += info.solve_time_s
