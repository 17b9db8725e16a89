"""The Python face (grasp_society): requests in every accepted form give the same plan as
the service's use case; simulate executes it; bad input is an InvalidRequest."""

from __future__ import annotations

import json

import pytest

import grasp_society as gs
from robot_models.workspace import BuildParameters
from service.examples import examples_dir
from service.planning import run_plan

TIMING = ("solve_time_s", "total_time_s")


def _strip(plan: gs.Plan) -> dict:
    doc = json.loads(plan.model_dump_json())
    for k in TIMING:
        doc["solver"].pop(k, None)
    return doc


def test_a_path_a_dict_json_and_the_model_plan_alike(tmp_path) -> None:
    path = examples_dir() / "fig4_two_sites.json"
    text = path.read_text()
    model = gs.PlanRequest.model_validate_json(text)
    plans = [gs.plan(path), gs.plan(str(path)), gs.plan(json.loads(text)), gs.plan(text)]
    plans.append(gs.plan(model))
    reference = run_plan(model, tmp_path, BuildParameters(samples=2**8), lambda f, m: None)
    assert all(_strip(p) == _strip(reference) for p in plans)
    assert reference.status == "best_effort"  # the paper's Fig. 4: rank 5


def test_simulate_is_deterministic_and_consistent() -> None:
    req = gs.example("fig4_two_sites")
    plan = gs.plan(req)
    first = gs.simulate(req, plan)
    again = gs.simulate(req, plan)
    wall = {"wall_time"}  # the only field that may differ: wall-clock seconds
    assert first.model_dump(exclude=wall) == again.model_dump(exclude=wall)
    assert first.plan_id == plan.id
    if first.directions:
        assert first.held_all == all(d.held for d in first.directions)
        assert {d.direction for d in first.directions} == {"+x", "-x", "+y", "-y", "+z", "-z"}


def test_bad_input_is_an_invalid_request() -> None:
    with pytest.raises(gs.InvalidRequest, match="friction"):
        gs.plan(
            {**json.loads((examples_dir() / "fig4_two_sites.json").read_text()), "friction": -1}
        )
    with pytest.raises(gs.InvalidRequest, match="not-a-file"):
        gs.plan("not-a-file.json")
    with pytest.raises(gs.InvalidRequest, match="push_acceleration"):
        gs.simulate(gs.example("fig4_two_sites"), options={"push_acceleration": -5})
    with pytest.raises(gs.InvalidRequest, match="no example"):
        gs.example("fig99")


def test_a_failed_simulation_of_a_weightless_request_says_the_mass_was_assumed() -> None:
    """Fig. 4 gives no mass: the physics needs one (0.1 kg) and the plan's grip carries
    none, so where the object slips or falls the message says so; with a mass it does not."""
    req = gs.example("fig4_two_sites")
    sim = gs.simulate(req, gs.plan(req))
    assert sim.status in ("slipped", "dropped") and sim.mass == 0.1
    assert "no object mass" in sim.message and "object.mass" in sim.message
    heavy = json.loads(req.model_dump_json())
    heavy["object"]["mass"] = 0.1
    sim = gs.simulate(heavy)
    assert sim.status in ("slipped", "dropped") and "no object mass" not in sim.message
