"""A plan's 3D scene (service/scene): the GLB parses back with trimesh, its nodes are named,
it is in the world frame in metres (contact nodes at the plan's contacts, fingertips where
Pinocchio's kinematics put them at the planned joints, the object its own size), the viewer's
steps end at the plan's final state, and a hand with no geometry still gets fingertip
spheres and link segments and says so."""

from __future__ import annotations

import io
import json
import re

import numpy as np
import pytest
import trimesh

from robot_models.hand import Hand
from schemas.objects import BoxObject, EllipsoidObject, SphereObject
from schemas.plan import Plan, PlanRequest
from service.examples import examples_dir
from service.planning import run_plan
from service.scene import NO_GEOMETRY, object_mesh, scene_glb, scene_of
from service.scene.build import MAX_STEPS, kept_steps


@pytest.fixture(scope="module")
def planned(workspace_cache) -> tuple[PlanRequest, Plan]:
    """The paper's three-finger Fig. 7 grasp with the PUMA 560, a few iterations."""
    cache, params = workspace_cache
    text = (examples_dir() / "fig7_three_fingers.json").read_text(encoding="utf-8")
    req = PlanRequest.model_validate_json(text)
    req = req.model_copy(update={"options": req.options.model_copy(update={"max_iterations": 8})})
    return req, run_plan(req, cache, params)


@pytest.fixture(scope="module")
def loaded(planned) -> trimesh.Scene:
    req, plan = planned
    return trimesh.load(io.BytesIO(scene_glb(req, plan)), file_type="glb")


def world(scene: trimesh.Scene, node: str) -> np.ndarray:
    return np.asarray(scene.graph.get(node)[0])


def tip_in_world(hand: Hand, plan: Plan, finger: str) -> np.ndarray:
    """The fingertip centre at the plan's joints, by the hand model's own chain evaluator."""
    f = hand.finger(finger)
    joints = next(fo.joints for fo in plan.fingers if fo.name == finger)
    T = np.array(plan.hand_pose.matrix).reshape(4, 4)
    return T[:3, :3] @ f.fingertip([joints[j] for j in f.joint_names]) + T[:3, 3]


def test_the_glb_has_named_nodes_in_the_world_frame(planned, loaded, utah) -> None:
    """Every finger, the palm, the hand frame, the arm, each contact with its site, force
    and cone, and the hand frame's path are named nodes; each contact node sits at the
    plan's contact position [m]; the hand frame node is the plan's hand pose."""
    _, plan = planned
    names = set(loaded.graph.nodes)
    assert {"object", "hand", "palm", "hand_frame", "arm", "contacts", *utah.fingers} <= names
    for c in plan.contacts:
        node = f"contact/{c.finger}"
        assert {node, f"{node}/site", f"{node}/cone"} <= names
        np.testing.assert_allclose(world(loaded, node)[:3, 3], c.position, atol=1e-9)
        if None not in c.force:
            assert f"{node}/force" in names
    np.testing.assert_allclose(
        world(loaded, "hand_frame"), np.array(plan.hand_pose.matrix).reshape(4, 4), atol=1e-9
    )
    if len({tuple(s.hand_pose.position) for s in plan.trajectory}) > 1:
        assert "path/hand_frame" in names
    assert any(n.startswith("arm/") for n in names)
    meta = loaded.metadata
    assert meta["units"] == "m" and meta["frame"] == "world" and meta["hand_geometry"] == "visual"
    assert meta["arm"] == "puma560"


def test_fingertips_and_force_arrows_where_the_plan_puts_them(planned, loaded, utah) -> None:
    """Each finger's tip link (its sphere, radius = the spec's tip radius) is centred where
    the hand model puts the fingertip at the planned joints, in the world; each force arrow
    ends at its site and points along the plan's force."""
    _, plan = planned
    for name, f in utah.fingers.items():
        node = f"{name}/{name}_tip_0"
        mesh = loaded.geometry[loaded.graph.get(node)[1]]
        T = world(loaded, node)
        centre = T[:3, :3] @ mesh.bounding_box.centroid + T[:3, 3]
        np.testing.assert_allclose(centre, tip_in_world(utah, plan, name), atol=1e-6)
        np.testing.assert_allclose(mesh.extents, 2 * f.tip_radius, rtol=0.05)
    for c in plan.contacts:
        if None in c.force:
            continue
        node = f"contact/{c.finger}/force"
        verts = trimesh.transform_points(
            loaded.geometry[loaded.graph.get(node)[1]].vertices, world(loaded, node)
        )
        f = np.array(c.force) / np.linalg.norm(c.force)
        along = (verts - np.array(c.position)) @ f
        assert along.max() <= 1e-9 and along.min() < -0.01  # ends at the site, behind it


def test_the_object_is_in_metres_at_its_pose(planned, loaded) -> None:
    """The object mesh's bounds are the cylinder's, at its pose (0.0508 m radius, 0.2 m)."""
    req, _ = planned
    lo, hi = loaded.geometry[loaded.graph.get("object")[1]].bounds
    centre = np.array(req.object.pose.position)
    r, h = req.object.radius, req.object.height  # type: ignore[union-attr]
    half = np.array([r, r, h / 2])
    np.testing.assert_allclose(lo, centre - half, atol=1e-3 * r)
    np.testing.assert_allclose(hi, centre + half, atol=1e-3 * r)


@pytest.mark.parametrize(
    "obj",
    [
        SphereObject(radius=0.04),
        EllipsoidObject(semi_axes=[0.05, 0.03, 0.02]),
        BoxObject(half_extents=[0.05, 0.03, 0.02], edge_radius=0.01),
    ],
    ids=["sphere", "ellipsoid", "box"],
)
def test_every_analytic_shape_meshes_onto_its_surface(obj) -> None:
    """Each vertex of the object's mesh lies on the analytic surface (signed distance ~ 0)
    and the mesh spans the shape's extents."""
    from service.mappers.geometry import surface_of

    mesh, surface = object_mesh(obj), surface_of(obj)
    d = [surface.signed_distance(v) for v in mesh.vertices[::7]]
    assert max(abs(x) for x in d) < 1e-9
    half = {"sphere": [0.04] * 3}.get(obj.type, getattr(obj, "semi_axes", None))
    half = half or obj.half_extents
    np.testing.assert_allclose(mesh.extents, 2 * np.array(half), rtol=1e-3)


def test_the_last_step_is_the_final_state(planned, loaded) -> None:
    """The viewer's steps: at most MAX_STEPS, the first and last kept; the last step's
    transforms are those of the scene's nodes (the plan's final hand pose and joints)."""
    _, plan = planned
    steps = loaded.metadata["steps"]
    assert len(steps) == min(len(plan.trajectory), MAX_STEPS)
    assert kept_steps(1000)[0] == 0 and kept_steps(1000)[-1] == 999
    assert len(kept_steps(1000)) == MAX_STEPS
    for name, m in steps[-1]["nodes"].items():
        np.testing.assert_allclose(np.reshape(m, (4, 4)), world(loaded, name), atol=2e-6)


def test_a_hand_with_no_geometry_gets_spheres_and_segments(planned, utah) -> None:
    """The same hand with its <visual> and <collision> removed: each fingertip is a sphere
    of the tip radius at the planned fingertip, the links are segments, and the scene's
    extras say the hand had no geometry."""
    req, plan = planned
    bare = re.sub(r"<(visual|collision)>.*?</\1>", "", utah.urdf_xml, flags=re.S)
    assert "<visual>" not in bare
    hand = Hand(bare, utah.spec)
    scene = scene_of(req, plan, hand=hand)
    assert scene.metadata["hand_geometry"] == "none"
    assert scene.metadata["note"] == NO_GEOMETRY
    loaded = trimesh.load(io.BytesIO(scene.export(file_type="glb")), file_type="glb")
    assert loaded.metadata["note"] == NO_GEOMETRY
    for name, f in hand.fingers.items():
        node = f"{name}/{name}_tip"
        mesh = loaded.geometry[loaded.graph.get(node)[1]]
        T = world(loaded, node)
        centre = T[:3, :3] @ mesh.bounding_box.centroid + T[:3, 3]
        np.testing.assert_allclose(centre, tip_in_world(utah, plan, name), atol=1e-6)
        np.testing.assert_allclose(mesh.extents, 2 * f.tip_radius, rtol=0.05)
        assert any(n.startswith(f"{name}/") and n.endswith("_segments") for n in loaded.graph.nodes)


def test_mesh_geometry_of_a_urdf_loads(allegro) -> None:
    """The Allegro hand's visual geometry is STL meshes (read by coal): every moving joint
    of the hand carries a part with triangles, and every part's vertices lie within the
    hand's reach of its joint (a mesh in metres, not millimetres)."""
    from service.scene.build import _hand_geometry

    g = _hand_geometry(allegro)
    assert g.source == "visual"
    joints = {p.joint for p in g.parts if len(p.mesh.faces) > 0}
    assert set(range(1, allegro.model.njoints)) <= joints
    for p in g.parts:
        local = trimesh.transform_points(p.mesh.vertices, p.placement)
        assert np.linalg.norm(local, axis=1).max() < 0.2


def test_the_plan_command_writes_the_scene(tmp_path) -> None:
    """``grasp-society plan REQUEST --out PLAN --scene FILE.glb`` writes the plan's scene:
    a GLB whose contact nodes sit at the written plan's contacts (the paper's Fig. 4: two
    sites, no hand)."""
    from tests.test_cli import run

    out, glb = tmp_path / "plan.json", tmp_path / "plan.glb"
    request = str(examples_dir() / "fig4_two_sites.json")
    r = run("plan", request, "--out", str(out), "--scene", str(glb))
    assert r.returncode == 0, r.stderr
    plan = Plan.model_validate_json(out.read_text(encoding="utf-8"))
    scene = trimesh.load(glb, file_type="glb")
    assert "hand" not in scene.graph.nodes
    for c in plan.contacts:
        T = world(scene, f"contact/{c.finger}")
        np.testing.assert_allclose(T[:3, 3], c.position, atol=1e-9)


def test_a_plan_with_no_steps_has_a_scene_and_a_figure(workspace_cache) -> None:
    """A plan unreachable from its start (its thumb's site far off the object's surface
    coordinates) has no trajectory steps: its scene and its figure are still made, the
    scene with no steps to play and the hand where the plan leaves it."""
    from service.figures import render

    cache, params = workspace_cache
    body = json.loads((examples_dir() / "fig7_thumb_index.json").read_text())
    body["initial"] = {"contacts": {"thumb": {"u": 10000.0, "v": 10000.0}}}
    req = PlanRequest.model_validate(body)
    plan = run_plan(req, cache, params)
    assert plan.status == "unreachable" and plan.trajectory == []
    scene = trimesh.load(io.BytesIO(scene_glb(req, plan)), file_type="glb")
    assert scene.metadata["steps"] == []
    assert np.allclose(world(scene, "hand_frame"), np.array(plan.hand_pose.matrix).reshape(4, 4))
    png = render(req, plan)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
