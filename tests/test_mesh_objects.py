"""Mesh objects: loading by content (STL, OBJ, PLY, GLB), scale, centre of mass, repair or
refusal (robot_models.mesh_loading), the registry, the hand's clearance against a mesh,
and plans on a mesh through the library, the command line and the live server."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
import trimesh

from robot_models.mesh_loading import MeshError, MeshLimits, detect_type, load_mesh

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "meshes"
EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "meshes"


def exported(mesh: trimesh.Trimesh, kind: str) -> bytes:
    out = mesh.export(file_type=kind)
    return out if isinstance(out, bytes) else out.encode()


def offset_box() -> trimesh.Trimesh:
    """A 40 x 60 x 80 mm box, in millimetres, whose centre is at (100, 0, 20) mm."""
    box = trimesh.creation.box([40.0, 60.0, 80.0])
    box.apply_translation([100.0, 0.0, 20.0])
    return box


@pytest.mark.parametrize("kind", ["stl", "obj", "ply", "glb"])
def test_each_file_type_loads_by_content(kind: str) -> None:
    """Every type is told by its bytes, scaled to metres and centred at its centroid."""
    data = exported(offset_box(), kind)
    assert detect_type(data) == kind
    m = load_mesh(data, scale=0.001)
    assert m.file_type == kind
    np.testing.assert_allclose(m.centre, [0.1, 0.0, 0.02], atol=1e-9)
    np.testing.assert_allclose(np.sort(m.extents), [0.04, 0.06, 0.08], atol=1e-9)
    assert m.volume == pytest.approx(0.04 * 0.06 * 0.08)
    np.testing.assert_allclose(m.vertices.mean(axis=0), 0, atol=1e-9)  # a box: symmetric
    assert m.repairs == ()
    s = m.surface()
    assert s.signed_distance([0.0, 0.0, 0.05]) == pytest.approx(0.01)  # 40 mm half height


def test_centroid_is_the_volume_centroid_not_the_vertex_mean() -> None:
    """A cone: its centre of mass lies a quarter of its height above the base (analytic),
    where the mean of its vertices (most on the base rim) does not."""
    cone = trimesh.creation.cone(radius=0.03, height=0.08, sections=256)
    m = load_mesh(exported(cone, "stl"))
    np.testing.assert_allclose(m.centre, [0, 0, 0.02], atol=2e-5)
    assert abs(np.mean(cone.vertices[:, 2]) - 0.02) > 0.01
    assert m.volume == pytest.approx(np.pi * 0.03**2 * 0.08 / 3, rel=1e-3)


def test_several_bodies_sum_their_volumes() -> None:
    """Two disjoint boxes in one file: one object, the volume-weighted centroid, reported."""
    a = trimesh.creation.box([0.1, 0.02, 0.02])
    b = trimesh.creation.box([0.02, 0.08, 0.02])
    b.apply_translation([0.04, 0.07, 0.0])
    m = load_mesh(exported(trimesh.util.concatenate([a, b]), "stl"))
    va, vb = 0.1 * 0.02 * 0.02, 0.02 * 0.08 * 0.02
    np.testing.assert_allclose(m.centre, vb * np.array([0.04, 0.07, 0.0]) / (va + vb), atol=1e-9)
    assert m.bodies == 2 and any("2 closed bodies" in r for r in m.repairs)
    assert m.surface().inside(np.array([0.04, 0.07, 0.0]) - m.centre)


def test_a_hole_is_closed_and_reported() -> None:
    """A sphere with two faces cut out (two holes meeting at a vertex): closed again (a fan
    each), reported, and its volume that of the whole sphere within the patches."""
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    holed = trimesh.Trimesh(sphere.vertices, sphere.faces[2:], process=False)
    assert not holed.is_watertight
    m = load_mesh(exported(holed, "ply"))
    assert any(r.startswith("closed 2 holes") for r in m.repairs)
    assert m.volume == pytest.approx(sphere.volume, rel=1e-3)


def test_inverted_winding_is_made_outward() -> None:
    """Faces all wound inward: re-wound, reported, and the normals point out."""
    box = trimesh.creation.box([0.05, 0.05, 0.05])
    inverted = trimesh.Trimesh(box.vertices, box.faces[:, ::-1], process=False)
    m = load_mesh(exported(inverted, "obj"))
    assert any("winding" in r for r in m.repairs)
    sp = m.surface().project(np.array([0.0, 0.0, 0.1]))
    np.testing.assert_allclose(sp.normal, [0, 0, 1], atol=1e-9)


@pytest.mark.skipif(not SHARED.is_dir(), reason="../shared/data/meshes is not here")
def test_an_open_real_mesh_is_refused_or_planned_on_its_hull() -> None:
    """can.stl (robosuite) is open: refused naming its open edges; its convex hull on
    request, reported."""
    data = (SHARED / "can.stl").read_bytes()
    with pytest.raises(MeshError, match=r"boundary edges.*convex_hull"):
        load_mesh(data)
    m = load_mesh(data, hull=True)
    assert m.repairs[0].startswith("replaced by its convex hull")
    assert m.bodies == 1 and m.volume > 0


def test_bad_files_are_refused_with_a_reason() -> None:
    """Not a mesh, too many faces (from the header, before parsing), a wrong scale."""
    with pytest.raises(MeshError, match="not a mesh file"):
        load_mesh(b"<html>hello</html>")
    data = exported(trimesh.creation.icosphere(subdivisions=2, radius=0.05), "stl")
    with pytest.raises(MeshError, match="320 faces, at most 100"):
        load_mesh(data, limits=MeshLimits(max_faces=100))
    with pytest.raises(MeshError, match="bytes, at most"):
        load_mesh(data, limits=MeshLimits(max_bytes=1000))
    with pytest.raises(MeshError, match="scale to metres"):
        load_mesh(data, scale=1000.0)  # 100 m across
    fake_stl = bytearray(84)
    fake_stl[80:84] = (10**9).to_bytes(4, "little")
    with pytest.raises(MeshError, match="not a mesh file"):
        load_mesh(bytes(fake_stl))  # the header's count does not match the length
    with pytest.raises(MeshError, match=r"cannot be read|no triangles"):
        load_mesh(b"ply\nformat ascii 1.0\nelement vertex 3\nend_header\n1 2\n")


def test_detection_ignores_the_name() -> None:
    """An OBJ's text is an OBJ whatever it would be called; a binary STL its header."""
    obj = io.BytesIO(exported(trimesh.creation.box([0.05] * 3), "obj")).getvalue()
    assert detect_type(obj) == "obj"
    assert detect_type(exported(trimesh.creation.box([0.05] * 3), "stl")) == "stl"


# --- the planner on meshes ------------------------------------------------------------------


def fine_cylinder_stl(path: Path, radius: float = 0.0508, height: float = 0.2) -> Path:
    """The paper's 4 in cylinder as a 128-section, 20-ring STL (metres)."""
    from tests.test_mesh_surface import cylinder_mesh

    s = cylinder_mesh(radius, height, 128, 20)
    path.write_bytes(exported(trimesh.Trimesh(s.vertices, s.faces, process=False), "stl"))
    return path


def test_hand_clearance_of_a_mesh_matches_the_analytic_shape(utah, tmp_path) -> None:
    """The hand's clearance from a tessellated cylinder (coal BVH) equals its clearance
    from the analytic cylinder within the tessellation error; wholly inside a mesh box the
    hand's clearance is negative (no triangle touched, the inside told by the mesh)."""
    from robot_models.surfaces import Cylinder
    from solvers.society.clearance import hand_clearance
    from solvers.society.state import GraspState

    mesh = load_mesh(fine_cylinder_stl(tmp_path / "cyl.stl").read_bytes()).surface()
    clear = hand_clearance(utah)
    q = {name: f.nominal for name, f in utah.fingers.items()}
    for dx in (0.09, 0.12, 0.15):
        T = np.eye(4)
        T[:3, 3] = [dx, 0.0, 0.0]
        a = clear.clearances(GraspState(Cylinder(), (), T, q))
        m = clear.clearances(GraspState(mesh, (), T, q))
        assert a.keys() == m.keys()
        for group in a:
            assert m[group] == pytest.approx(a[group], abs=5e-4), (dx, group)
    box = load_mesh(exported(trimesh.creation.box([0.6, 0.6, 0.6]), "stl")).surface()
    inside = clear.clearances(GraspState(box, (), np.eye(4), q))
    assert max(inside.values()) < -0.05


def test_object_only_migration_on_a_mesh_matches_the_cylinder(tmp_path) -> None:
    """The paper's Fig. 4 (two sites, one migrating) on the tessellated cylinder ends with
    the task error of the analytic cylinder's plan (contacts given by points)."""
    from robot_models.object_registry import register_file
    from schemas.plan import PlanRequest
    from service.planning import run_plan

    name = register_file(fine_cylinder_stl(tmp_path / "cyl4in.stl"), name="cyl4in")
    r = 0.0508
    doc = {
        "hand": None,
        "fingers": ["fixed", "migrating"],
        "fixed_contacts": ["fixed"],
        "task": {"stability": [1, 1, 1, 1, 1, 1]},
        "friction": 0.5,
        "initial": {
            "contacts": {
                "fixed": {"position": [r, 0.0, 0.0]},
                "migrating": {"position": [r * np.cos(0.6), r * np.sin(0.6), 0.006]},
            }
        },
    }
    plans = {}
    for label, obj in (
        ("cylinder", {"type": "cylinder"}),
        ("mesh", {"type": "mesh", "name": name}),
    ):
        plans[label] = run_plan(PlanRequest.model_validate({**doc, "object": obj}), None)
    a, m = plans["cylinder"], plans["mesh"]
    assert m.status == a.status
    assert len(m.trajectory) > 1  # the migrating site moved
    assert m.metrics.task_error == pytest.approx(a.metrics.task_error, rel=0.05, abs=1e-3)
    p = np.array(m.contacts[1].position)  # the object at the origin: object frame
    assert abs(np.hypot(p[0], p[1]) - r) < 1e-3  # still on the side


@pytest.mark.slow
@pytest.mark.skipif(not SHARED.is_dir(), reason="../shared/data/meshes is not here")
def test_the_utah_hand_grasps_a_real_milk_carton(workspace_cache, tmp_path) -> None:
    """grasp-society plan --object milk.stl (robosuite, scale 0.9 in the request): force
    closure, the hand clear of the carton, the carton's mass from its density."""
    import json
    import subprocess
    import sys

    cache, params = workspace_cache
    request = {
        "hand": "utah_mit",
        "object": {"type": "mesh", "path": "x.stl", "scale": 0.9, "density": 400.0},
        "fingers": ["thumb", "index", "middle", "ring"],
        "friction": 0.5,
    }
    (tmp_path / "req.json").write_text(json.dumps(request))
    env = {
        **__import__("os").environ,
        "GRASP_SOCIETY_CACHE_DIR": str(cache),
        "GRASP_SOCIETY_WORKSPACE_SAMPLES": str(params.samples),
    }
    out = tmp_path / "plan.json"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "service.cli",
            "plan",
            str(tmp_path / "req.json"),
            "--object",
            str(SHARED / "milk.stl"),
            "--out",
            str(out),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr
    plan = json.loads(out.read_text())
    assert plan["metrics"]["force_closure"], plan["status"]
    assert plan["metrics"]["epsilon"] > 0
    assert plan["forces"]["holds"]


# --- the live server ------------------------------------------------------------------------


def start_patiently(s, seconds: float = 300.0) -> None:
    """tests.server.Server.start with a longer wait: on a loaded 2-core machine loading the
    bundled models took over its minute."""
    import subprocess
    import sys
    import time

    import httpx

    cmd = [sys.executable, "-m", "service.cli", "serve", "--port", str(s.port)]
    s.proc = subprocess.Popen(
        [*cmd, "--log-level", "warning"],
        env=s.env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            if httpx.get(s.url + "/healthz", timeout=1).status_code == 200:
                return
        except httpx.HTTPError:
            time.sleep(0.2)
    s.stop()
    raise RuntimeError("the server did not start")


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    from tests.server import Server

    d = tmp_path_factory.mktemp("mesh-server")
    s = Server(d / "plans.sqlite3", d / "cache", 2**10)
    s.env["GRASP_SOCIETY_UPLOADS_DIR"] = str(d / "uploads")
    s.env["GRASP_SOCIETY_WARM_UP"] = "false"
    start_patiently(s)
    s.uploads = d / "uploads"  # type: ignore[attr-defined]
    yield s
    s.stop()


def _upload(server, data: bytes, spec: str, filename: str = "thing.bin"):
    import httpx

    return httpx.post(
        server.url + "/v1/models/objects",
        files={"mesh": (filename, data, "application/octet-stream")},
        data={"spec": spec},
        timeout=60,
    )


def two_site_plan(name: str, a: list[float], b: list[float], iterations: int) -> dict:
    """A handless plan request on the stored mesh ``name`` at (0.5, 0, 0.3): site a fixed
    at ``a``, site b starting at ``b`` (initial contact positions [m], as a request gives them)."""
    return {
        "hand": None,
        "object": {"type": "mesh", "name": name, "pose": {"position": [0.5, 0, 0.3]}},
        "fingers": ["a", "b"],
        "fixed_contacts": ["a"],
        "task": {"stability": [1, 1, 1, 1, 1, 1]},
        "initial": {"contacts": {"a": {"position": a}, "b": {"position": b}}},
        "options": {"max_iterations": iterations},
    }


def test_upload_plan_and_delete_a_mesh_over_http(server, tmp_path) -> None:
    """POST a mesh (a PLY named .stl: told by content), GET it, plan on it by name, DELETE
    it; the centre of mass and mass as loaded."""
    import json

    import httpx

    box = offset_box()
    r = _upload(
        server,
        exported(box, "ply"),
        json.dumps({"name": "crate", "scale": 0.001, "density": 1000.0}),
        "crate.stl",
    )
    assert r.status_code == 201, r.text
    info = r.json()
    assert info["file_type"] == "ply" and info["faces"] == 12
    np.testing.assert_allclose(info["centre"], [0.1, 0.0, 0.02], atol=1e-9)
    assert info["mass"] == pytest.approx(1000 * 0.04 * 0.06 * 0.08)
    listed = httpx.get(server.url + "/v1/models/objects").json()
    assert [o["name"] for o in listed] == ["crate"]
    assert httpx.get(server.url + "/v1/models/objects/crate").json()["volume"] == info["volume"]
    plan = two_site_plan("crate", [0.52, 0, 0.3], [-0.02, 0.01, 0.01], 20)
    p = httpx.post(server.url + "/v1/plans", json=plan, timeout=120)
    assert p.status_code == 201, p.text
    contact = np.array(p.json()["contacts"][0]["position"])
    np.testing.assert_allclose(contact, [0.52, 0, 0.3], atol=1e-9)  # its centre at the pose
    assert p.json()["metrics"]["wrench_rank"] <= 6
    assert _upload(server, exported(box, "stl"), '{"name": "CRATE"}').status_code == 409
    d = httpx.delete(server.url + "/v1/models/objects/crate")
    assert d.status_code == 204
    assert httpx.get(server.url + "/v1/models/objects/crate").status_code == 404
    assert list((server.uploads / "objects").iterdir()) == []
    plan["options"] = {"max_iterations": 21}  # a new request (the same one is the same plan)
    gone = httpx.post(server.url + "/v1/plans", json=plan, timeout=60)
    assert gone.status_code == 422 and "unknown object" in gone.json()["detail"]


def test_bad_uploads_and_paths_are_problems(server) -> None:
    """Not a mesh, an open mesh, a bad name, a path over HTTP: 422 problems that say why,
    nothing stored."""
    import httpx

    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.05)
    open_mesh = trimesh.Trimesh(sphere.vertices, sphere.faces[:-40], process=False)
    cases = [
        (b"solid nothing here", '{"name": "a"}', "not a mesh file"),
        (exported(open_mesh, "stl"), '{"name": "b"}', "not closed"),
        (exported(sphere, "stl"), '{"name": "../etc"}', "name"),
        (exported(sphere, "stl"), '{"name": "c", "mass": 1, "density": 2}', "not both"),
    ]
    for data, spec, words in cases:
        r = _upload(server, data, spec)
        assert r.status_code == 422, r.text
        assert r.headers["content-type"] == "application/problem+json"
        assert words in r.text, r.text
    r = _upload(server, exported(open_mesh, "stl"), '{"name": "b", "repair": "convex_hull"}')
    assert r.status_code == 201 and r.json()["convex_hull"]
    assert httpx.delete(server.url + "/v1/models/objects/b").status_code == 204
    path_plan = {
        "object": {"type": "mesh", "path": "/etc/passwd"},
        "fingers": ["a", "b"],
        "hand": None,
    }
    r = httpx.post(server.url + "/v1/plans", json=path_plan, timeout=60)
    assert r.status_code == 422 and "command line" in r.json()["detail"], r.text


def test_analysis_on_a_mesh_carries_its_weight_from_its_density(tmp_path) -> None:
    """Two opposed points on a mesh box: the normals of the box's faces, and a density of
    500 kg/m^3 is the same load as the mass 500 * volume given outright."""
    from robot_models.object_registry import register_file
    from schemas.analysis import AnalysisRequest
    from service.planning import run_analysis

    path = tmp_path / "brick.stl"
    path.write_bytes(exported(trimesh.creation.box([0.04, 0.06, 0.08]), "stl"))
    name = register_file(path, name="brick")
    doc = {
        "contacts": [{"position": [0.03, 0.0, 0.0]}, {"position": [-0.03, 0.0, 0.0]}],
        "friction": 0.8,
        "force_limit": 10.0,
    }
    volume = 0.04 * 0.06 * 0.08
    out = {}
    for label, extra in (("density", {"density": 500.0}), ("mass", {"mass": 500.0 * volume})):
        obj = {"type": "mesh", "name": name, **extra}
        out[label] = run_analysis(AnalysisRequest.model_validate({**doc, "object": obj}))
    a, b = out["density"], out["mass"]
    np.testing.assert_allclose(a.contacts[0].normal, [1, 0, 0], atol=1e-9)
    np.testing.assert_allclose(a.contacts[1].normal, [-1, 0, 0], atol=1e-9)
    np.testing.assert_allclose(a.contacts[0].position, [0.02, 0, 0], atol=1e-9)
    assert a.forces.holds and b.forces.holds
    total = sum(np.array(c.force) for c in a.contacts)
    np.testing.assert_allclose(total, [0, 0, 500.0 * volume * 9.81], atol=1e-4)
    for ca, cb in zip(a.contacts, b.contacts, strict=True):
        np.testing.assert_allclose(ca.force, cb.force, atol=1e-6)


def test_a_path_in_a_request_file_is_relative_to_that_file(tmp_path) -> None:
    """``"path"`` in a request resolves against the request's folder, ``--object`` against
    the working folder; the object is then named, its scale applied once, its pose kept."""
    from schemas.plan import PlanRequest
    from service.cli.mesh_files import resolve_mesh_file
    from service.mappers.geometry import surface_of

    (tmp_path / "meshes").mkdir()
    box = trimesh.creation.box([40.0, 60.0, 80.0])  # millimetres
    (tmp_path / "meshes" / "my box.stl").write_bytes(exported(box, "stl"))
    pose = {"position": [0.5, 0.0, 0.3]}
    mesh = {"type": "mesh", "path": "meshes/my box.stl", "scale": 0.001, "pose": pose}
    doc = {"object": mesh, "fingers": ["a", "b"], "hand": None}
    req = resolve_mesh_file(PlanRequest.model_validate(doc), None, str(tmp_path / "req.json"))
    assert req.object.name == "my_box" and req.object.path is None and req.object.scale == 1
    s = surface_of(req.object)
    np.testing.assert_allclose(np.ptp(s.vertices, axis=0), [0.04, 0.06, 0.08], atol=1e-9)
    np.testing.assert_allclose(s.pose[:3, 3], [0.5, 0.0, 0.3])
    cyl = PlanRequest.model_validate(
        {**doc, "object": {"type": "cylinder", "pose": pose, "mass": 0.2}}
    )
    box.apply_scale(0.001)
    (tmp_path / "box_m.stl").write_bytes(exported(box, "stl"))  # metres: no scale given
    other = resolve_mesh_file(cyl, str(tmp_path / "box_m.stl"), "unused.json")
    assert other.object.type == "mesh" and other.object.mass == 0.2
    assert other.object.pose == cyl.object.pose


def test_a_plan_on_a_mesh_deleted_or_replaced_since_is_refused_not_redrawn(server) -> None:
    """A plan keeps the mesh it was made on: once its stored mesh is deleted, its figure,
    scene, grasp export and simulation are 409 problems (not 500s), the same request is
    refused before any worker (unknown object), and after another mesh is uploaded under
    the name the same request is a new plan on the new mesh, not the old plan served from
    the store."""
    import json

    import httpx

    from tests.test_hostile_inputs import refused

    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    assert _upload(server, exported(ball, "stl"), json.dumps({"name": "ball"})).status_code == 201
    plan = two_site_plan("ball", [0.6, 0, 0.3], [0.4, 0.01, 0.3], 5)
    first = httpx.post(server.url + "/v1/plans", json=plan, timeout=120)
    assert first.status_code == 201, first.text
    url = server.url + first.headers["location"]
    assert httpx.get(url + "/figure.png", timeout=120).status_code == 200
    assert httpx.delete(server.url + "/v1/models/objects/ball").status_code == 204
    for r in (
        httpx.get(url + "/figure.png", timeout=60),
        httpx.get(url + "/scene.glb", timeout=60),
        httpx.post(url + "/simulations", json={}, timeout=60),
    ):
        assert refused(r, 409)["type"].endswith("/problems/object-changed")
    again = httpx.post(server.url + "/v1/plans", json=plan, timeout=60)
    assert refused(again, 422)["type"].endswith("/problems/unknown-model")
    # another mesh under the same name: a cube 8 cm wide, its faces 4 cm from its centre
    cube = trimesh.creation.box(extents=[0.08, 0.08, 0.08])
    assert _upload(server, exported(cube, "stl"), json.dumps({"name": "ball"})).status_code == 201
    second = httpx.post(server.url + "/v1/plans", json=plan, timeout=120)
    assert second.status_code == 201, second.text
    assert second.json()["id"] != first.json()["id"]
    a = np.array(second.json()["contacts"][0]["position"])  # the fixed site, on the cube
    np.testing.assert_allclose(a, [0.54, 0.0, 0.3], atol=1e-6)
    np.testing.assert_allclose(first.json()["contacts"][0]["position"], [0.55, 0.0, 0.3], atol=2e-3)
    assert httpx.delete(server.url + "/v1/models/objects/ball").status_code == 204


def test_a_flat_mesh_has_no_hull_and_a_qp_solver_plans_nothing(server) -> None:
    """One triangle asked for its convex hull, and a plan with a solver that solves no
    cones: 422 problems that say why, before any worker."""
    import httpx

    from tests.test_hostile_inputs import refused

    tri = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
    tri += "endloop\nendfacet\nendsolid t\n"
    r = _upload(server, tri.encode(), '{"name": "trih", "repair": "convex_hull"}')
    assert "convex hull" in refused(r, 422)["detail"]
    doc = {
        "hand": None,
        "object": {"type": "sphere", "radius": 0.05},
        "fingers": ["a", "b"],
        "options": {"solver": "osqp"},
    }
    r = httpx.post(server.url + "/v1/plans", json=doc, timeout=60)
    assert "second-order cone" in refused(r, 422)["detail"]
