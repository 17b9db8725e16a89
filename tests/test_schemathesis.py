"""schemathesis against the app's OpenAPI schema (seeded, bounded): no 5xx but the
documented 503 and 504 problems (a full queue, a broken store, a plan past its deadline on a
slow machine), every response conforms to the schema (status codes, content types, bodies)."""

from __future__ import annotations

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from service.app import create_app
from service.settings import Settings

DOCUMENTED_5XX = (503, 504)


@schemathesis.check
def no_undocumented_server_error(ctx, response, case) -> None:
    """A 5xx is a defect unless it is a documented 503/504 problem."""
    content_type = str(response.headers.get("content-type", ""))
    if response.status_code in DOCUMENTED_5XX and "application/problem+json" in content_type:
        return None
    if response.status_code >= 500:
        raise AssertionError(f"{case.operation.label}: {response.status_code} {response.text}")
    return None


CHECKS = [
    no_undocumented_server_error,
    status_code_conformance,
    content_type_conformance,
    response_schema_conformance,
]


@pytest.fixture(scope="module")
def api(tmp_path_factory, workspace_cache):
    cache, params = workspace_cache
    d = tmp_path_factory.mktemp("schemathesis")
    app = create_app(
        Settings(database=d / "db.sqlite3", cache_dir=cache, workspace_samples=params.samples)
    )
    return schemathesis.openapi.from_asgi("/openapi.json", app)


def test_every_operation_against_its_schema(api) -> None:
    labels = []
    for result in api.get_all_operations():
        op = result.ok()
        labels.append(op.label)

        @given(case=op.as_strategy())
        @settings(
            max_examples=20,
            deadline=None,
            derandomize=True,
            database=None,
            suppress_health_check=list(HealthCheck),
        )
        def run(case) -> None:
            case.call_and_validate(checks=CHECKS, timeout=120)

        run()
    assert "POST /v1/plans" in labels and "POST /v1/models/hands" in labels
