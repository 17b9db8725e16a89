"""A plan's grasp for robot software: ``moveit_msgs/Grasp`` and the arm's approach as a
``trajectory_msgs/JointTrajectory`` (schemas/grasp.py, docs/reference.md)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query
from fastapi.responses import JSONResponse

from robot_models.registry import load_arm
from schemas.grasp import Grasp, JointTrajectory
from schemas.plan import Plan, PlanRequest
from service.deps import ModelPoolDep, StoreDep, check_plan_models
from service.json_bodies import StrictJSONRoute
from service.problems import PROBLEM_RESPONSES, ProblemError
from service.store import Store

router = APIRouter(
    route_class=StrictJSONRoute, prefix="/v1/plans", tags=["plans"], responses=PROBLEM_RESPONSES
)


def _stored(store: Store, plan_id: str) -> tuple[PlanRequest, str]:
    """A done plan's request and its JSON (404, 409 otherwise)."""
    row = store.get(plan_id)
    if row is None:
        raise ProblemError(404, "No such plan", f"no plan {plan_id!r}")
    if row.state != "done" or row.plan is None:
        raise ProblemError(409, "Plan not ready", f"plan {plan_id!r} is {row.state}")
    req = check_plan_models(plan_id, row.request)
    plan = Plan.model_validate_json(row.plan)
    if plan.hand is None or plan.hand_pose is None:
        raise ProblemError(
            409, "No grasp", f"plan {plan_id!r} has no hand pose", "/problems/no-grasp"
        )
    return req, row.plan


def _grasp(request_json: str, plan_json: str) -> dict[str, object]:
    """In a model process: the plan's grasp (JSON)."""
    from service.grasping import grasp

    req = PlanRequest.model_validate_json(request_json)
    return grasp(req, Plan.model_validate_json(plan_json)).model_dump(mode="json")


def _arm(request_json: str, plan_json: str, arm: str) -> tuple[dict[str, object], bool]:
    """In a model process: the arm's approach trajectory (JSON) and whether it is feasible."""
    from service.grasping import arm_motion

    req = PlanRequest.model_validate_json(request_json)
    m = arm_motion(req, Plan.model_validate_json(plan_json), arm)
    return m.trajectory.model_dump(mode="json"), m.feasible


@router.get("/{plan_id}/grasp", operation_id="get_plan_grasp", response_model=Grasp)
async def get_plan_grasp(plan_id: str, store: StoreDep, models: ModelPoolDep) -> JSONResponse:
    """The plan as a ``moveit_msgs/Grasp``: the grasp pose of the end-effector link in the
    world frame, the approach and retreat, the open (pre-grasp) and grasp postures with
    their timing, the quality and the largest contact force. 409 without a hand pose."""
    req, plan_json = _stored(store, plan_id)
    out = await models.run(_grasp, req.model_dump_json(), plan_json)
    return JSONResponse(out)


@router.get(
    "/{plan_id}/arm_trajectory",
    operation_id="get_plan_arm_trajectory",
    response_model=JointTrajectory,
)
async def get_plan_arm_trajectory(
    plan_id: str,
    store: StoreDep,
    models: ModelPoolDep,
    arm: Annotated[str | None, Query(max_length=64)] = None,
) -> JSONResponse:
    """The arm's approach and grasp as a ``trajectory_msgs/JointTrajectory`` in its base
    frame: the flange's straight line from the approach pose to the grasp pose, timed so
    no joint exceeds 5 % of its URDF velocity limit. The arm is the query's, else the
    request's; neither: 409 (no arm, no arm commands). 409 too when the arm cannot reach."""
    req, plan_json = _stored(store, plan_id)
    arm_name = arm or req.arm
    if arm_name is None:
        raise ProblemError(
            409, "No arm", "the plan's request names no arm: ask for one with ?arm=NAME"
        )
    load_arm(arm_name)  # an unknown arm: 422, checked before the model process
    out, feasible = await models.run(_arm, req.model_dump_json(), plan_json, arm_name)
    if not feasible:
        raise ProblemError(
            409,
            "Unreachable",
            f"the arm {arm_name} cannot follow the approach to the plan's hand pose",
            "/problems/unreachable",
        )
    return JSONResponse(out)
