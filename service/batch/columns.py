"""One plan as one row of the results table (the Parquet columns, docs/batch.md)."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from robot_models.transforms import quaternion_to_matrix
from schemas.plan import Plan, PlanRequest

GRASP_GRID = 0.003  # [m] contacts closer than this (object frame) are the same grasp

SCHEMA_FIELDS: tuple[tuple[str, str], ...] = (
    ("plan_id", "string"),
    ("line", "int64"),
    ("index", "int64"),
    ("object", "string"),
    ("hand", "string"),
    ("arm", "string"),
    ("fingers", "list<string>"),
    ("seed", "int64"),
    ("status", "string"),
    ("message", "string"),
    ("task_error", "double"),
    ("wrench_rank", "int64"),
    ("epsilon", "double"),
    ("min_singular_value", "double"),
    ("isotropy", "double"),
    ("force_closure", "bool"),
    ("holds", "bool"),
    ("margin", "double"),
    ("iterations", "int64"),
    ("solves", "int64"),
    ("grasp", "string"),
    ("simulation", "string"),
    ("sim_held", "bool"),
    ("hand_position", "list<double>"),
    ("hand_quaternion", "list<double>"),
    ("contacts", "list<double>"),
    ("plan_seconds", "double"),
    ("worker", "string"),
)


def object_key(req: PlanRequest) -> str:
    """The object without its pose or mass: its shape and size, as compact JSON."""
    doc = req.object.model_dump(exclude={"pose", "mass"})
    return json.dumps(doc, sort_keys=True, separators=(",", ":"))


def grasp_key(req: PlanRequest, plan: Plan) -> str:
    """The grasp as a signature: each finger's contact in the object's frame on a 3 mm grid,
    sorted; two plans with the same key are the same grasp."""
    pose = req.object.pose
    R = quaternion_to_matrix(np.array(pose.quaternion, dtype=float))
    p = np.array(pose.position, dtype=float)
    cells = []
    for c in plan.contacts:
        local = R.T @ (np.array(c.position, dtype=float) - p)
        cell = tuple(int(v) for v in np.round(local / GRASP_GRID))
        cells.append(f"{c.finger or '-'}@{cell[0]},{cell[1]},{cell[2]}")
    return ";".join(sorted(cells))


def row_of(
    req: PlanRequest,
    plan: Plan,
    line: int,
    index: int,
    seconds: float,
    worker: str,
    simulation: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The row of one plan (a dict keyed by the SCHEMA_FIELDS names); ``simulation``: its
    wire Simulation (with ``--simulate``), whose status and ``held_all`` it records."""
    m, hp = plan.metrics, plan.hand_pose
    row: dict[str, Any] = {
        "plan_id": plan.id,
        "line": line,
        "index": index,
        "object": object_key(req),
        "hand": req.hand,
        "arm": req.arm,
        "fingers": list(req.fingers),
        "seed": req.options.seed,
        "status": plan.status,
        "message": plan.message,
        "task_error": m.task_error,
        "wrench_rank": m.wrench_rank,
        "epsilon": m.epsilon,
        "min_singular_value": m.min_singular_value,
        "isotropy": m.isotropy,
        "force_closure": m.force_closure,
        "holds": plan.forces.holds,
        "margin": plan.forces.margin,
        "iterations": plan.iterations,
        "solves": plan.solver.solves,
        "grasp": grasp_key(req, plan),
        "simulation": None if simulation is None else simulation["status"],
        "sim_held": None if simulation is None else simulation["held_all"],
        "hand_position": None if hp is None else list(hp.position),
        "hand_quaternion": None if hp is None else list(hp.quaternion),
        "contacts": [x for c in plan.contacts for x in c.position],
        "plan_seconds": seconds,
        "worker": worker,
    }
    return row
