"""The object in MuJoCo (solvers/society/physics/objects.py): a mesh of several closed bodies
is simulated as their union, each body its own convex geom with its share of the mass."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import trimesh

from robot_models.surfaces.mesh import MeshSurface
from solvers.society.physics.objects import (
    MAX_PIECES,
    OBJECT_BODY,
    SceneError,
    add_object,
    mesh_pieces,
)

A_SIZE, A_AT = np.array([0.08, 0.02, 0.02]), np.array([0.0, 0.0, 0.0])  # [m]
B_SIZE, B_AT = np.array([0.02, 0.06, 0.02]), np.array([-0.03, 0.04, 0.0])


def _l_shape() -> MeshSurface:
    """Two boxes touching along a face: an L, whose notch lies inside the L's hull."""
    a = trimesh.creation.box(A_SIZE, trimesh.transformations.translation_matrix(A_AT))
    b = trimesh.creation.box(B_SIZE, trimesh.transformations.translation_matrix(B_AT))
    m = trimesh.util.concatenate([a, b])
    return MeshSurface(m.vertices, m.faces)


def _spec(surface: MeshSurface, probe_at: np.ndarray, mass: float) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.option.gravity = [0.0, 0.0, 0.0]
    add_object(spec, surface, mass, 0.5)
    probe = spec.worldbody.add_body(name="probe", pos=probe_at, mocap=True)
    probe.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.004, 0, 0])
    return spec


def _scene(surface: MeshSurface, probe_at: np.ndarray, mass: float = 0.3) -> mujoco.MjData:
    model = _spec(surface, probe_at, mass).compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return data


def test_a_mesh_of_two_bodies_is_two_geoms_with_the_mass_shared_by_volume() -> None:
    surface = _l_shape()
    va, vb = np.prod(A_SIZE), np.prod(B_SIZE)
    volumes = [v for _, _, v in mesh_pieces(surface)]
    assert np.allclose(sorted(volumes), sorted([va, vb]), rtol=1e-9)
    spec = _spec(surface, np.array([0.0, 0.0, 0.5]), 0.3)
    geoms = spec.body(OBJECT_BODY).geoms
    assert len(geoms) == 2
    shares = sorted(g.mass for g in geoms)
    assert np.allclose(shares, sorted([0.3 * va / (va + vb), 0.3 * vb / (va + vb)]), rtol=1e-9)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    body = model.body(OBJECT_BODY).id
    assert np.isclose(model.body_mass[body], 0.3, rtol=1e-9)
    # the body's centre of mass: the volume-weighted centre of the two boxes
    assert np.allclose(data.xipos[body], (va * A_AT + vb * B_AT) / (va + vb), atol=1e-9)


def test_the_notch_of_the_union_is_free_and_its_bodies_are_solid() -> None:
    """A probe in the L's notch (inside its hull, outside both boxes) touches nothing; one
    inside a box touches it. As one mesh geom (MuJoCo's hull of it) the notch was solid."""
    surface = _l_shape()
    notch = np.array([0.0, 0.03, 0.0])  # x beyond box B, y beyond box A
    hull = trimesh.Trimesh(surface.vertices, surface.faces).convex_hull
    below = np.einsum("fj,fj->f", hull.face_normals, notch - hull.triangles[:, 0])
    assert np.all(below < -0.004)  # the probe (4 mm) wholly inside the hull
    assert surface.signed_distance(notch) > 0.004  # and wholly outside the L
    assert _scene(surface, notch).ncon == 0
    assert _scene(surface, np.array([0.03, 0.0, 0.0])).ncon > 0  # inside box A
    assert _scene(surface, np.array([-0.03, 0.05, 0.0])).ncon > 0  # inside box B


def test_a_mesh_of_one_body_is_one_geom_with_all_the_mass() -> None:
    box = trimesh.creation.box([0.04, 0.05, 0.06])
    data = _scene(MeshSurface(box.vertices, box.faces), np.array([0.0, 0.0, 0.5]))
    model = data.model
    body = model.body(OBJECT_BODY).id
    assert sum(1 for g in range(model.ngeom) if model.geom_bodyid[g] == body) == 1
    assert np.isclose(model.body_mass[body], 0.3, rtol=1e-9)
    assert np.allclose(data.xipos[body], 0.0, atol=1e-9)


def test_a_mesh_of_more_bodies_than_the_simulation_takes_is_a_scene_error() -> None:
    """MAX_PIECES + 1 separate little cubes: refused with the count, not compiled."""
    cubes = []
    for k in range(MAX_PIECES + 1):
        c = trimesh.creation.box([0.004] * 3)
        c.apply_translation([0.005 * (k % 16), 0.005 * (k // 16), 0.0])
        cubes.append(c)
    m = trimesh.util.concatenate(cubes)
    with pytest.raises(SceneError, match=f"{MAX_PIECES + 1} closed bodies"):
        add_object(mujoco.MjSpec(), MeshSurface(m.vertices, m.faces), 0.1, 0.5)
