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
