"""Sites on an object's edge (solvers/society/edges.py, plan_choice.py): the search goes on
past a plan with a site on an edge, and keeps the plan with fewest."""

from __future__ import annotations

import numpy as np

from robot_models.mesh_loading import load_mesh
from robot_models.surfaces import RoundedBox
from schemas.plan import Plan, PlanRequest
from service.cli.mesh_files import resolve_mesh_file
from service.examples import examples_dir
from service.planning import run_plan
from service.settings import get_settings
from solvers.society.edges import on_edge
from solvers.society.evaluation import Evaluation

MILK = examples_dir() / "meshes" / "milk.stl"
AT = np.array([0.5, 0.0, 0.3])


def _milk_plan() -> Plan:
    """The carton (4 x 4 x 14 cm) with the four Utah/MIT fingers, 0.1 kg at mu 0.5, as
    ``benchmarks/meshes.py`` plans it."""
    doc = {
        "hand": "utah_mit",
        "object": {
            "type": "mesh",
            "path": str(MILK),
            "scale": 0.9,
            "mass": 0.1,
            "pose": {"position": AT.tolist()},
        },
        "fingers": ["thumb", "index", "middle", "ring"],
        "friction": 0.5,
        "options": {"deadline_s": 600},
    }
    req = resolve_mesh_file(PlanRequest.model_validate(doc), None, str(MILK))
    return run_plan(req, get_settings().cache_dir)


def _sites_on_edges(plan: Plan) -> int:
    """Counted on the carton loaded afresh, each contact projected onto it."""
    carton = load_mesh(MILK.read_bytes(), 0.9).base
    return sum(on_edge(carton, carton.project(np.asarray(c.position) - AT)) for c in plan.contacts)


def test_a_plan_with_sites_on_an_edge_neither_ends_the_search_nor_is_kept(monkeypatch) -> None:
    """The carton's first plan that holds puts three fingertips on its edges (it dropped in
    physics); the search goes on and keeps a plan with every site on a face. With the
    fingers on edges not counted, the edge plan is kept (the check can fail)."""
    kept = _milk_plan()
    assert kept.status == "met" and kept.forces.pushes_held
    assert _sites_on_edges(kept) == 0 and "edge" not in kept.message
    assert not any(c.on_edge for c in kept.contacts)  # the plan's own flags agree
    monkeypatch.setattr(Evaluation, "edge_sites", property(lambda self: ()))
    blind = _milk_plan()
    assert blind.status == "met" and _sites_on_edges(blind) >= 2
    assert sum(c.on_edge for c in blind.contacts) == _sites_on_edges(blind)


def test_on_edge_tells_a_face_from_its_edge() -> None:
    box = RoundedBox([0.03, 0.02, 0.05], 0.001)
    assert not on_edge(box, box.project([0.0, 0.0, 0.2]))
    assert on_edge(box, box.project([0.029, 0.0, 0.2]))
