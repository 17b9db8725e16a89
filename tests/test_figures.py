"""The committed figures (docs/figures/): each example's PNG has its summary beside it and
carries the same summary, and re-planning a fast subset gives the committed summaries."""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import pytest
from PIL import Image

from robot_models.workspace import BuildParameters
from schemas.plan import Plan, PlanRequest
from service.examples import EXAMPLE_PLANS, examples_dir
from service.figures import SUMMARY_KEY, render, summary, title_of
from service.planning import run_plan
from tests.test_cli import run

FIGURES = Path(__file__).resolve().parent.parent / "docs" / "figures"
REPLANNED = ("fig4_two_sites", "fig7_three_fingers")  # no hand (exact), and a Fig. 7 grasp
# Floats are kept to 4 decimals and the titles show 3 significant digits: a change above
# 1e-3 changes what a figure shows; below it, solver and platform noise is tolerated.
TOLERANCE = 1e-3
REGENERATE = "grasp-society figures"
_PLANS: dict[str, tuple[PlanRequest, Plan]] = {}


def committed(name: str) -> dict[str, Any]:
    return json.loads((FIGURES / f"{name}.json").read_text(encoding="utf-8"))


def differences(a: Any, b: Any, at: str = "plan") -> list[str]:
    """Where two summaries differ: exact for strings, booleans, integers and shapes; floats
    within TOLERANCE."""
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return [f"{at}: keys {sorted(a)} != {sorted(b)}"]
        return [d for k in a for d in differences(a[k], b[k], f"{at}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{at}: {len(a)} entries != {len(b)}"]
        return [
            d
            for k, (x, y) in enumerate(zip(a, b, strict=True))
            for d in differences(x, y, f"{at}[{k}]")
        ]
    floats = isinstance(a, float) or isinstance(b, float)
    numbers = all(isinstance(x, int | float) and not isinstance(x, bool) for x in (a, b))
    if floats and numbers:
        return [] if abs(a - b) <= TOLERANCE else [f"{at}: {a} != {b}"]
    return [] if type(a) is type(b) and a == b else [f"{at}: {a!r} != {b!r}"]


@pytest.fixture(scope="module")
def replanned(workspace_cache):
    """Plans of the REPLANNED examples with the workspace build parameters their summaries
    record (the suite's cache folder)."""
    cache, _ = workspace_cache

    def get(name: str) -> tuple[PlanRequest, Plan]:
        if name not in _PLANS:
            ws = committed(name)["workspace"]
            params = BuildParameters(resolution=ws["resolution"], samples=ws["samples"])
            path = examples_dir() / f"{name}.json"
            req = PlanRequest.model_validate_json(path.read_text(encoding="utf-8"))
            _PLANS[name] = (req, run_plan(req, cache, params))
        return _PLANS[name]

    return get


def test_every_example_has_a_figure_and_a_summary() -> None:
    """docs/figures/ holds exactly one PNG and one JSON per example, each naming the example
    and the command that redraws it."""
    assert sorted(p.stem for p in FIGURES.glob("*.png")) == sorted(EXAMPLE_PLANS)
    assert sorted(p.stem for p in FIGURES.glob("*.json")) == sorted(EXAMPLE_PLANS)
    for name in EXAMPLE_PLANS:
        record = committed(name)
        assert record["example"] == f"examples/{name}.json"
        assert record["regenerate"] == f"{REGENERATE} --only {name}"


@pytest.mark.parametrize("name", EXAMPLE_PLANS)
def test_each_png_carries_the_summary_beside_it(name: str) -> None:
    """The PNG's Summary chunk equals <name>.json's plan: the two were drawn together."""
    with Image.open(FIGURES / f"{name}.png") as png:
        carried = json.loads(png.text[SUMMARY_KEY])  # type: ignore[attr-defined]
    assert carried == committed(name)["plan"], (
        f"docs/figures/{name}.png and .json come from different runs: run `{REGENERATE}`"
    )


@pytest.mark.parametrize("name", REPLANNED)
def test_replanned_summary_matches_the_committed_one(replanned, name: str) -> None:
    """Re-planning the example gives its committed summary: statuses, ranks, fingers and
    steps exactly, numbers within TOLERANCE."""
    _, plan = replanned(name)
    diffs = differences(summary(plan), committed(name)["plan"])
    assert not diffs, (
        f"docs/figures/{name}.* are stale (the plan changed: {'; '.join(diffs[:6])}); "
        f"regenerate them with `{REGENERATE}` (this one: `{REGENERATE} --only {name}`)"
    )


@pytest.mark.parametrize("name", REPLANNED)
def test_render_gives_a_png_titled_with_its_numbers(replanned, name: str) -> None:
    """render() gives a PNG that opens, carries the plan's summary, and a title stating the
    plan's status, task error (3 digits) and wrench rank."""
    req, plan = replanned(name)
    data = render(req, plan, name)
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    with Image.open(io.BytesIO(data)) as png:
        assert png.size[0] > 1000 and png.size[1] > 500
        assert json.loads(png.text[SUMMARY_KEY]) == summary(plan)  # type: ignore[attr-defined]
    title = title_of(name, summary(plan))
    assert plan.metrics.task_error is not None
    for part in (plan.status, f"{plan.metrics.task_error:.3g}", f"rank {plan.metrics.wrench_rank}"):
        assert part in title


def test_a_changed_plan_is_reported() -> None:
    """The comparison catches a changed status, finger, step count or a number moved by more
    than TOLERANCE, and lets noise under it pass."""
    s = committed("fig7_three_fingers")["plan"]
    assert differences(s, json.loads(json.dumps(s))) == []

    def changed(edit) -> list[str]:
        t = json.loads(json.dumps(s))
        edit(t)
        return differences(t, s)

    assert changed(lambda t: t.update(status="stalled")) == [
        f"plan.status: 'stalled' != {s['status']!r}"
    ]
    assert changed(lambda t: t.update(steps=t["steps"] + 1))
    assert changed(lambda t: t["contacts"][0].update(finger="ring"))
    assert changed(lambda t: t["contacts"][0].update(u=t["contacts"][0]["u"] + 2e-3))
    assert changed(lambda t: t["contacts"].pop())
    assert changed(lambda t: t.update(force_closure=not t["force_closure"]))
    assert not changed(lambda t: t.update(epsilon=t["epsilon"] + 2e-4))


def test_figures_command_writes_the_figure_and_its_summary(tmp_path) -> None:
    """`grasp-society figures --only fig4_two_sites` writes the PNG and a JSON equal to the
    committed one (fig4 has no hand: no workspace model to build); an unknown example is a
    usage error before anything is planned."""
    env = {"GRASP_SOCIETY_CACHE_DIR": str(tmp_path / "cache")}
    out = run("figures", "--only", "fig4_two_sites", "--out", str(tmp_path), env=env)
    assert out.returncode == 0, out.stderr
    written = json.loads((tmp_path / "fig4_two_sites.json").read_text(encoding="utf-8"))
    expected = committed("fig4_two_sites")
    assert written.keys() == expected.keys()
    assert (written["example"], written["regenerate"]) == (
        expected["example"],
        expected["regenerate"],
    )
    assert differences(written["plan"], expected["plan"]) == []
    with Image.open(tmp_path / "fig4_two_sites.png") as png:
        assert json.loads(png.text[SUMMARY_KEY]) == written["plan"]  # type: ignore[attr-defined]
    bad = run("figures", "--only", "fig4_two_sites", "no_such", "--out", str(tmp_path / "b"))
    assert bad.returncode == 2 and "no_such" in bad.stderr
    assert not (tmp_path / "b" / "fig4_two_sites.png").exists()
