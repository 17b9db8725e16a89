"""grasp-society's Python face: plan a grasp, analyze one, simulate one, load the models.

    >>> import grasp_society as gs
    >>> plan = gs.plan("examples/fig7_four_fingers.json")  # a path, JSON, a dict, a PlanRequest
    >>> plan.status, plan.metrics.force_closure

Everything returned is a wire type of ``schemas`` (pydantic models: ``.model_dump_json()``);
bad input raises ``grasp_society.InvalidRequest`` (a ValueError) naming the field.
"""

from __future__ import annotations

from grasp_society.api import (
    InvalidRequest,
    analyze,
    example,
    examples,
    load_arm,
    load_hand,
    plan,
    simulate,
)
from schemas.analysis import Analysis, AnalysisRequest
from schemas.plan import Plan, PlanRequest

__all__ = [
    "Analysis",
    "AnalysisRequest",
    "InvalidRequest",
    "Plan",
    "PlanRequest",
    "analyze",
    "example",
    "examples",
    "load_arm",
    "load_hand",
    "plan",
    "simulate",
]
