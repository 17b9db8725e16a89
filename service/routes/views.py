"""Seeing a plan: its 3D scene (binary glTF), the viewer page that shows it, and the API docs,
all served with their scripts from the package (``service/static/``): nothing from a CDN."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, FastAPI, Response
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

from schemas.plan import Plan, PlanRequest
from schemas.service import Problem
from service.deps import ModelPoolDep, StoreDep, check_plan_models
from service.json_bodies import StrictJSONRoute
from service.problems import MEDIA, PROBLEM_RESPONSES, ProblemError
from service.routes.plans import UNAVAILABLE
from service.store import JobRow, Store

STATIC = Path(__file__).resolve().parent.parent / "static"
GLB = "model/gltf-binary"
router = APIRouter(
    route_class=StrictJSONRoute,
    prefix="/v1/plans",
    tags=["plans"],
    responses={**PROBLEM_RESPONSES, **UNAVAILABLE},
)
NOT_READY: dict[int | str, dict[str, object]] = {
    409: {"model": Problem, "content": {MEDIA: {}}, "description": "the plan is not done"}
}


def _done(store: Store, plan_id: str) -> tuple[JobRow, str]:
    """A done plan's row and its JSON: a 404 problem for an unknown id, 409 for one not
    done."""
    row = store.get(plan_id)
    if row is None:
        raise ProblemError(404, "No such plan", f"no plan {plan_id!r}")
    if row.state != "done" or row.plan is None:
        raise ProblemError(409, "Plan not ready", f"plan {plan_id!r} is {row.state}")
    return row, row.plan


def _scene(plan_json: str, request_json: str) -> bytes:
    """In a model process: the stored plan's scene."""
    from service.scene import scene_glb

    return scene_glb(
        PlanRequest.model_validate_json(request_json), Plan.model_validate_json(plan_json)
    )


@router.get(
    "/{plan_id}/scene.glb",
    operation_id="get_plan_scene",
    responses={200: {"content": {GLB: {}}, "description": "binary glTF"}, **NOT_READY},
    response_class=Response,
)
async def get_plan_scene(plan_id: str, store: StoreDep, models: ModelPoolDep) -> Response:
    """The plan's 3D scene as binary glTF: the object, the hand's links at the planned
    joints, the arm (when the request names one), each contact with its force arrow and
    friction cone, the hand frame's path; named nodes, world frame, metres, +z up. The
    scene's extras carry the trajectory (the moving nodes' transforms per step)."""
    row, plan_json = _done(store, plan_id)
    check_plan_models(plan_id, row.request)
    glb = await models.run(_scene, plan_json, row.request)
    return Response(
        glb,
        media_type=GLB,
        headers={"Content-Disposition": f'inline; filename="{plan_id}.glb"'},
    )


@router.get(
    "/{plan_id}/view",
    operation_id="get_plan_view",
    responses={200: {"content": {"text/html": {}}, "description": "the viewer page"}, **NOT_READY},
    response_class=HTMLResponse,
)
async def get_plan_view(plan_id: str, store: StoreDep) -> HTMLResponse:
    """A page that shows the plan's scene (orbit controls, a slider that plays the
    trajectory) beside its numbers; its scripts are served by this service."""
    _done(store, plan_id)
    return HTMLResponse((STATIC / "viewer" / "view.html").read_text(encoding="utf-8"))


def install(app: FastAPI) -> None:
    """The views' routes, the static assets at ``/static`` and Swagger UI at ``/docs`` with
    its scripts served locally (create the app with ``docs_url=None``)."""
    app.include_router(router)
    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    @app.get("/docs", include_in_schema=False)
    async def docs() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url=app.openapi_url or "/openapi.json",
            title=f"{app.title} - API docs",
            swagger_js_url="/static/swagger-ui/swagger-ui-bundle.js",
            swagger_css_url="/static/swagger-ui/swagger-ui.css",
            swagger_favicon_url="/static/swagger-ui/favicon-32x32.png",
        )
