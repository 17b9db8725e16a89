"""API conventions in the served OpenAPI document: every field of the request, plan, packet
and grasp schemas described (units, frames), the force sign stated, problems typed under
application/problem+json, the figure a binary string, 202s saying when to poll."""

from __future__ import annotations

import json
from collections.abc import Iterator

import pytest

from service.app import create_app
from service.problems import MEDIA, json_position

ROOTS = ["PlanRequest", "Plan", "Commands", "Grasp", "JointTrajectory"]
# Physics results (schemas/simulation.py, issue 15's work in progress) are described there.
EXEMPT = {"Simulation", "SimulationOptions", "DirectionOut"}


@pytest.fixture(scope="module")
def spec() -> dict:
    return create_app().openapi()


def refs(node: object) -> Iterator[str]:
    if isinstance(node, dict):
        if "$ref" in node:
            yield node["$ref"].rsplit("/", 1)[-1]
        for v in node.values():
            yield from refs(v)
    elif isinstance(node, list):
        for v in node:
            yield from refs(v)


def reachable(spec: dict) -> set[str]:
    comps = spec["components"]["schemas"]
    seen: set[str] = set()
    todo = list(ROOTS)
    while todo:
        name = todo.pop()
        if name not in seen:
            seen.add(name)
            todo.extend(refs(comps[name]))
    return seen


def test_every_field_is_described(spec) -> None:
    """Each property of every schema the request, plan, packets and grasp use has a
    description (a schema listing at least the roots and their nested shapes)."""
    comps = spec["components"]["schemas"]
    names = reachable(spec)
    assert {"Pose", "PoseOut", "ContactOut", "FingerCommandOut", "Frames", "Header"} <= names
    missing = [
        f"{n}.{k}"
        for n in sorted(names - EXEMPT)
        for k, p in comps[n].get("properties", {}).items()
        if not p.get("description")
    ]
    assert missing == []
    assert sum(len(comps[n].get("properties", {})) for n in names - EXEMPT) > 150


def test_the_force_sign_and_units_are_stated(spec) -> None:
    """Contact and packet forces say they act on the object, in newtons, and in which frame."""
    comps = spec["components"]["schemas"]
    for schema, frame in (("ContactOut", "world frame"), ("FingerCommandOut", "palm frame")):
        text = comps[schema]["properties"]["force"]["description"]
        assert "[N]" in text and "applies to the object" in text and frame in text


def test_problems_are_typed_under_their_media_type(spec) -> None:
    """Every 4xx/5xx response declares application/problem+json with the Problem schema
    (and nothing under application/json, which is never served for them; a page route may
    add text/html)."""
    seen = 0
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            for code, response in op["responses"].items():
                if code[0] not in "45" or "content" not in response:
                    continue
                seen += 1
                where = f"{method} {path} {code}"
                content = response["content"]
                assert MEDIA in content and "application/json" not in content, where
                assert content[MEDIA]["schema"] == {"$ref": "#/components/schemas/Problem"}, where
    assert seen > 20


def test_figure_is_binary_and_202s_say_when_to_poll(spec) -> None:
    figure = spec["paths"]["/v1/plans/{plan_id}/figure.png"]["get"]["responses"]["200"]
    assert figure["content"]["image/png"]["schema"] == {"type": "string", "format": "binary"}
    for path, method in (("/v1/plans", "post"), ("/v1/plans/{plan_id}", "get")):
        accepted = spec["paths"][path][method]["responses"]["202"]
        assert {"Location", "Retry-After"} <= set(accepted["headers"])


@pytest.mark.parametrize(
    "text", ['{"a": 1,\n  "b" 2}', '{\n\n   "x": [1, 2,, 3]}', "[1, 2", '{"k": tru}']
)
def test_json_position_matches_the_json_module(text: str) -> None:
    """Line and column of a decode error's character offset are those json reports."""
    with pytest.raises(json.JSONDecodeError) as err:
        json.loads(text)
    assert json_position(text, err.value.pos) == (err.value.lineno, err.value.colno)
