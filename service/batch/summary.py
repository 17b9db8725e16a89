"""A batch folder's dataset summary: per object and hand, how many plans, how many held
(grip forces hold the object; with ``--simulate``, the physics held it under every push),
how many distinct grasps held (by ``columns.grasp_key``), and the distribution of the held
grasps' quality (Ferrari-Canny epsilon)."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from service.batch.output import journal_lines, read_results


@dataclass(frozen=True)
class GroupSummary:
    object: str
    hand: str
    plans: int
    met: int
    held: int
    distinct_held: int
    epsilon_min: float | None  # of the held grasps
    epsilon_median: float | None
    epsilon_p90: float | None
    epsilon_max: float | None


@dataclass(frozen=True)
class Summary:
    plans: int
    failed: int  # plan ids whose last attempt failed, never planned
    rejected: int  # input lines that were not requests (the last run's)
    groups: tuple[GroupSummary, ...]

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2)


def summarize(folder: Path) -> Summary:
    """The summary of the plans in ``folder`` (a FileNotFoundError when it has none)."""
    if not (folder / "results").is_dir():
        raise FileNotFoundError(f"{folder} is not a batch output folder (no results/)")
    table = read_results(folder).to_pydict()
    groups: dict[tuple[str, str], list[int]] = {}
    for k, (obj, hand) in enumerate(zip(table["object"], table["hand"], strict=True)):
        groups.setdefault((obj, hand or "-"), []).append(k)
    out = []
    for (obj, hand), rows in sorted(groups.items()):
        # held: in physics when simulated (--simulate), else grip forces exist
        held = [
            k
            for k in rows
            if (table["holds"][k] if table["sim_held"][k] is None else table["sim_held"][k])
        ]
        eps = np.array([table["epsilon"][k] for k in held], dtype=float)
        q = [float(v) for v in np.quantile(eps, [0, 0.5, 0.9, 1])] if held else [None] * 4
        out.append(
            GroupSummary(
                object=obj,
                hand=hand,
                plans=len(rows),
                met=sum(table["status"][k] == "met" for k in rows),
                held=len(held),
                distinct_held=len({table["grasp"][k] for k in held}),
                epsilon_min=q[0],
                epsilon_median=q[1],
                epsilon_p90=q[2],
                epsilon_max=q[3],
            )
        )
    planned = set(table["plan_id"])
    failed = {d["plan_id"] for d in journal_lines(folder / "failures.jsonl")} - planned
    rejected_file = folder / "rejected.json"
    rejected = len(json.loads(rejected_file.read_text())) if rejected_file.exists() else 0
    return Summary(len(planned), len(failed), rejected, tuple(out))


def _num(x: float | None) -> str:
    return "-" if x is None else f"{x:.4g}"


def summary_text(s: Summary) -> str:
    """The summary as a table (objects as their compact JSON, shortened)."""
    head = f"{'object':<44} {'hand':<10} {'plans':>6} {'met':>5} {'held':>5} {'distinct':>8}"
    head += "  epsilon of the held: min / median / p90 / max"
    lines = [head]
    for g in s.groups:
        obj = g.object if len(g.object) <= 44 else g.object[:41] + "..."
        eps = " / ".join(
            _num(x) for x in (g.epsilon_min, g.epsilon_median, g.epsilon_p90, g.epsilon_max)
        )
        lines.append(
            f"{obj:<44} {g.hand:<10} {g.plans:>6} {g.met:>5} {g.held:>5} {g.distinct_held:>8}"
            f"  {eps}"
        )
    lines.append(f"{s.plans} plans, {s.failed} failed, {s.rejected} input lines rejected")
    return "\n".join(lines)
