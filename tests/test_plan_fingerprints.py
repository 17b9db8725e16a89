"""benchmarks/plan_fingerprints.py: a plan's fingerprint is its outcome, to the last bit, and
nothing else."""

from __future__ import annotations

import copy

import numpy as np

from benchmarks.plan_fingerprints import fingerprint, lifted
from schemas.plan import PlanRequest
from service.cli.common import build_parameters, load_request
from service.examples import examples_dir
from service.planning import run_plan
from service.settings import get_settings


def test_a_fingerprint_is_the_plans_outcome_to_the_last_bit() -> None:
    """Fig. 4 planned twice gives one fingerprint; its solve counts and times do not enter it;
    one contact moved by one ulp, or one trajectory step's error, changes it."""
    req = load_request(str(examples_dir() / "fig4_two_sites.json"), PlanRequest)
    params, cache = build_parameters(), get_settings().cache_dir
    a, b = (run_plan(req, cache, params, None).model_dump(mode="json") for _ in range(2))
    assert fingerprint(a) == fingerprint(b)
    c = copy.deepcopy(a)
    c["solver"]["total_time_s"] += 1.0
    c["solver"]["solves"] += 1
    assert fingerprint(c) == fingerprint(a)
    d = copy.deepcopy(a)
    x = d["contacts"][0]["position"][0]
    d["contacts"][0]["position"][0] = float(np.nextafter(x, np.inf))
    assert fingerprint(d) != fingerprint(a)
    e = copy.deepcopy(a)
    e["trajectory"][-1]["task_error"] *= 1 + 1e-15
    assert fingerprint(e) != fingerprint(a)


def test_the_compared_plans_have_their_deadline_lifted() -> None:
    """The worker's requests plan to 600 s, whatever their own deadline, and keep every
    other option."""
    req = load_request(str(examples_dir() / "allegro_sphere.json"), PlanRequest)
    out = lifted(req)
    assert out.options.deadline_s == 600.0 != req.options.deadline_s
    assert out.options.model_dump(exclude={"deadline_s"}) == req.options.model_dump(
        exclude={"deadline_s"}
    )
    assert out.model_dump(exclude={"options"}) == req.model_dump(exclude={"options"})
