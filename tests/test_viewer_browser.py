"""Seeing a plan over HTTP: the scene, the viewer page and /docs against a real server on
loopback, the pages opened in headless Chromium (skipped, saying why, where it is absent;
``.ci/run`` installs Debian's ``chromium``): the scene loads, the canvas shows the object
(pixels differ from the background there), and no script error or failed load is
reported; /docs renders its operations with nothing fetched from outside the server."""

from __future__ import annotations

import io
import json
import re

import httpx
import numpy as np
import pytest
import trimesh

from service.examples import examples_dir
from tests.browser import Browser, chromium_path
from tests.server import Server

BACKGROUND = (244, 246, 248)  # the viewer's background, #f4f6f8
CHROMIUM = chromium_path()
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None,
    reason="headless Chromium is not installed (apt-get install chromium; .ci/run does)",
)


@pytest.fixture(scope="module")
def server(tmp_path_factory, workspace_cache):
    cache, params = workspace_cache
    s = Server(tmp_path_factory.mktemp("db") / "plans.sqlite3", cache, params.samples)
    s.env["GRASP_SOCIETY_WARM_UP"] = "false"  # only the Utah/MIT hand's workspaces, on demand
    s.start()
    yield s
    s.stop()


@pytest.fixture(scope="module")
def plan(server) -> dict:
    doc = json.loads((examples_dir() / "fig7_three_fingers.json").read_text(encoding="utf-8"))
    doc["options"] = {"max_iterations": 8, "deadline_s": 120}
    r = httpx.post(server.url + "/v1/plans", json=doc, timeout=180)
    assert r.status_code == 201, r.text
    return dict(r.json())


@pytest.fixture(scope="module")
def browser():
    if CHROMIUM is None:
        pytest.skip("headless Chromium is not installed")
    b = Browser(CHROMIUM)
    yield b
    b.close()


def test_the_scene_over_http(server, plan) -> None:
    """scene.glb is binary glTF that parses back, its contact nodes at the plan's contacts;
    an unknown plan is a 404 problem for the scene and the view."""
    r = httpx.get(f"{server.url}/v1/plans/{plan['id']}/scene.glb", timeout=60)
    assert r.status_code == 200 and r.headers["content-type"] == "model/gltf-binary"
    assert r.content[:4] == b"glTF"
    scene = trimesh.load(io.BytesIO(r.content), file_type="glb")
    for c in plan["contacts"]:
        T = scene.graph.get(f"contact/{c['finger']}")[0]
        np.testing.assert_allclose(T[:3, 3], c["position"], atol=1e-9)
    for tail in ("scene.glb", "view"):
        r = httpx.get(f"{server.url}/v1/plans/0123456789abcdef/{tail}")
        assert r.status_code == 404
        assert r.headers["content-type"].startswith("application/problem+json")
        assert r.json()["status"] == 404


def test_pages_load_no_script_from_outside(server, plan) -> None:
    """The view page and /docs name only scripts and styles served here (no CDN), and each
    one is served."""
    for path in (f"/v1/plans/{plan['id']}/view", "/docs"):
        html = httpx.get(server.url + path).text
        refs = re.findall(r'(?:src|href)=["\']([^"\']+)["\']', html)
        refs += re.findall(r'"(/static/[^"]+)"', html)  # the import map
        assert not [u for u in refs if re.match(r"(https?:)?//", u)], refs
        for ref in {u for u in refs if u.startswith("/static/")}:
            if not ref.endswith("/"):
                assert httpx.get(server.url + ref).status_code == 200, ref


@pytest.mark.slow
@needs_chromium
def test_the_view_page_draws_the_scene(server, plan, browser) -> None:
    """In headless Chromium the page reaches 'ready' with the plan's numbers beside the
    scene, the canvas differs from the background at its centre (where the camera looks at
    the object) and over a good part of it, and nothing reported an error."""
    browser.open(f"{server.url}/v1/plans/{plan['id']}/view")
    state = browser.wait_for(
        "document.body && document.body.dataset.state !== 'loading' && document.body.dataset.state"
    )
    assert state == "ready", (state, browser.errors())
    assert browser.evaluate("document.documentElement.dataset.errors || ''") == ""
    assert browser.errors() == []
    text = browser.evaluate("document.getElementById('numbers').innerText")
    assert plan["status"] in text and "epsilon" in text
    steps = browser.evaluate("Number(document.getElementById('step').max) + 1")
    assert steps == len(plan["trajectory"])
    from PIL import Image

    image = Image.open(io.BytesIO(browser.screenshot())).convert("RGB")
    box = browser.evaluate(
        "(() => { const r = document.querySelector('#view canvas').getBoundingClientRect();"
        " return [r.left, r.top, r.width, r.height]; })()"
    )
    x, y, w, h = (int(v) for v in box)
    canvas = np.asarray(image, dtype=int)[y : y + h - 60, x : x + w]  # above the slider
    differs = np.abs(canvas - BACKGROUND).sum(axis=2) > 24
    cy, cx = canvas.shape[0] // 2, canvas.shape[1] // 2
    assert differs[cy - 5 : cy + 5, cx - 5 : cx + 5].all(), "the object is not drawn"
    assert differs.mean() > 0.05
    assert not differs.all(), "the background is not drawn"


@pytest.mark.slow
@needs_chromium
def test_docs_work_offline(server, browser) -> None:
    """/docs renders the API's operations from the locally served Swagger UI, with no
    script error and no failed load."""
    browser.open(server.url + "/docs")
    n = browser.wait_for("document.querySelectorAll('.opblock').length")
    assert n and n >= 10, browser.errors()
    assert browser.errors() == []
    title = browser.evaluate("document.querySelector('.information-container .title').innerText")
    assert "grasp-society" in title
