"""RFC 9457 problem details for every error the service returns; no stack traces, no bare 500s."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from robot_models.errors import RobotModelError, UnknownModelError
from schemas.service import InvalidParam, Problem
from service.errors import InvalidRequestError
from solvers.errors import SolversError

MEDIA = "application/problem+json"
PROBLEM_REF = "#/components/schemas/Problem"
log = logging.getLogger(__name__)


class ProblemError(Exception):
    """Raise in a route to answer with a problem."""

    def __init__(
        self,
        status: int,
        title: str,
        detail: str | None = None,
        type_: str = "about:blank",
        headers: dict[str, str] | None = None,
    ) -> None:
        super().__init__(detail or title)
        self.status, self.title, self.detail, self.type = status, title, detail, type_
        self.headers = headers or {}


def problem_response(
    status: int,
    title: str,
    detail: str | None,
    request: Request,
    type_: str = "about:blank",
    invalid: list[InvalidParam] | None = None,
) -> JSONResponse:
    body = Problem(
        type=type_,
        title=title,
        status=status,
        detail=detail,
        instance=str(request.url.path),
        invalid_params=invalid,
    )
    return JSONResponse(body.model_dump(exclude_none=True), status_code=status, media_type=MEDIA)


def json_position(doc: object, pos: int) -> tuple[int, int]:
    """Line and column (both from 1) of character ``pos`` of a JSON text."""
    text = doc.decode("utf-8", "replace") if isinstance(doc, bytes) else str(doc)
    return text.count("\n", 0, pos) + 1, pos - (text.rfind("\n", 0, pos) + 1) + 1


def _invalid_param(e: Mapping[str, Any], body: object) -> InvalidParam:
    """One validation error; bad JSON says where (line, column) and what the parser saw."""
    if e.get("type") == "json_invalid" and len(e["loc"]) == 2 and isinstance(e["loc"][1], int):
        line, column = json_position(body, e["loc"][1])
        why = (e.get("ctx") or {}).get("error", "invalid JSON")
        return InvalidParam(
            name="body", reason=f"invalid JSON at line {line}, column {column}: {why}"
        )
    return InvalidParam(
        name=".".join(str(p) for p in e["loc"] if p != "body") or "body", reason=str(e["msg"])
    )


def _typed_openapi(app: FastAPI) -> None:
    """Problem responses typed under application/problem+json (the media type they are
    served with), so generated clients parse them; FastAPI puts a model's schema under
    application/json."""
    build = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema:
            return app.openapi_schema
        schema = build()
        for path in schema.get("paths", {}).values():
            for op in path.values():
                for response in op.get("responses", {}).values() if isinstance(op, dict) else ():
                    content = response.get("content", {})
                    if MEDIA in content and not content[MEDIA].get("schema"):
                        moved = content.pop("application/json", None)
                        content[MEDIA] = moved or {"schema": {"$ref": PROBLEM_REF}}
        return schema

    app.openapi = openapi  # type: ignore[method-assign]


def install(app: FastAPI) -> None:
    _typed_openapi(app)

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        invalid = [_invalid_param(e, exc.body) for e in exc.errors()]
        first = invalid[0] if invalid else None
        detail = f"{first.name}: {first.reason}" if first else "invalid request"
        return problem_response(
            422, "Invalid request", detail, request, "/problems/invalid-request", invalid
        )

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        return problem_response(exc.status_code, str(exc.detail), None, request)

    @app.exception_handler(ProblemError)
    async def _problem(request: Request, exc: ProblemError) -> JSONResponse:
        response = problem_response(exc.status, exc.title, exc.detail, request, exc.type)
        response.headers.update(exc.headers)
        return response

    @app.exception_handler(UnknownModelError)
    async def _unknown(request: Request, exc: UnknownModelError) -> JSONResponse:
        return problem_response(
            422, f"Unknown {exc.kind}", str(exc), request, "/problems/unknown-model"
        )

    @app.exception_handler(RobotModelError)
    async def _model(request: Request, exc: RobotModelError) -> JSONResponse:
        return problem_response(
            422, "Invalid model input", str(exc), request, "/problems/invalid-model-input"
        )

    @app.exception_handler(InvalidRequestError)
    async def _invalid(request: Request, exc: InvalidRequestError) -> JSONResponse:
        return problem_response(
            422, "Invalid request", str(exc), request, "/problems/invalid-request"
        )

    @app.exception_handler(SolversError)
    async def _solvers(request: Request, exc: SolversError) -> JSONResponse:
        return problem_response(422, "Invalid task", str(exc), request, "/problems/invalid-task")

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
        log.exception("unexpected error on %s", request.url.path)
        return problem_response(
            500, "Internal error", "an unexpected error; it was logged", request
        )


PROBLEM_RESPONSES: dict[int | str, dict[str, object]] = {
    code: {"model": Problem, "content": {MEDIA: {}}, "description": text}
    for code, text in [
        (404, "Not found"),
        (409, "Conflict"),
        (413, "Body too large"),
        (422, "Invalid request"),
        (500, "Internal error"),
    ]
}
