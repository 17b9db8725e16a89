"""A bounded load test on loopback: 200 plan requests from 16 concurrent clients."""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor

import httpx

from service.examples import examples_dir
from tests.server import Server


def test_200_plans_from_16_clients(tmp_path, workspace_cache) -> None:
    """0 errors; every plan is retrievable afterwards and is the plan that was returned."""
    cache, params = workspace_cache
    base = json.loads((examples_dir() / "fig4_two_sites.json").read_text())
    s = Server(tmp_path / "db.sqlite3", cache, params.samples).start()
    try:

        def one(k: int) -> tuple[int, str, dict]:
            doc = json.loads(json.dumps(base))
            doc["initial"]["contacts"]["migrating"]["u"] = 0.3 + 0.01 * k  # 200 distinct plans
            with httpx.Client(timeout=120) as c:
                r = c.post(s.url + "/v1/plans", json=doc)
            return r.status_code, r.headers.get("location", ""), r.json()

        with ThreadPoolExecutor(16) as ex:
            results = list(ex.map(one, range(200)))
        assert [code for code, _, _ in results].count(201) == 200
        locations = {loc for _, loc, _ in results}
        assert len(locations) == 200
        with httpx.Client(timeout=60) as c:
            for _, loc, plan in results:
                g = c.get(s.url + loc)
                assert g.status_code == 200 and g.json() == plan
    finally:
        s.stop()
