"""A robot's links as meshes at a configuration: each link's visual geometry where the URDF
has it (and its mesh files exist), its collision geometry otherwise; a link with neither is
drawn as segments to its child joints, a fingertip as a sphere of its radius. Pinocchio
builds the geometry models (its URDF parser, coal's mesh loader); each ``Part`` is rigid in
its parent joint's frame, so a configuration only moves the parts."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import trimesh

from robot_models.arrays import Array
from robot_models.urdf import urdf_digest
from service.scene.shapes import join

SEGMENT_RADIUS = 0.004  # [m] a link drawn without geometry
_CACHE: dict[tuple[object, ...], RobotGeometry] = {}  # per process (a model pool's)


@dataclass(frozen=True)
class Part:
    name: str  # the glTF node's name below the robot's group
    joint: int  # the Pinocchio joint it is fixed to
    placement: Array  # T_joint_part (4, 4)
    mesh: trimesh.Trimesh  # in the part's frame [m]
    link: str


@dataclass(frozen=True)
class RobotGeometry:
    parts: tuple[Part, ...]
    source: str  # "visual", "collision", "visual+collision", or "none"

    def poses(self, model: pin.Model, q: Array, T_world_root: Array) -> list[Array]:
        """T_world_part (4, 4) of every part at configuration ``q``."""
        data = model.createData()
        pin.forwardKinematics(model, data, q)
        return [
            T_world_root @ np.asarray(data.oMi[p.joint].homogeneous) @ p.placement
            for p in self.parts
        ]


def _mesh_of(geometry: object) -> trimesh.Trimesh | None:
    """A coal shape as a trimesh in its own frame; None for a kind with no mesh here."""
    import coal

    if isinstance(geometry, coal.Box):
        return trimesh.creation.box(extents=2 * np.asarray(geometry.halfSide))
    if isinstance(geometry, coal.Cylinder):
        return trimesh.creation.cylinder(
            radius=geometry.radius, height=2 * geometry.halfLength, sections=24
        )
    if isinstance(geometry, coal.Sphere):
        return trimesh.creation.icosphere(subdivisions=2, radius=geometry.radius)
    if isinstance(geometry, coal.Capsule):
        return trimesh.creation.capsule(height=2 * geometry.halfLength, radius=geometry.radius)
    if isinstance(geometry, coal.BVHModelBase) and geometry.num_tris > 0:
        v = np.asarray(geometry.vertices(), float)
        tris = (geometry.tri_indices(i) for i in range(geometry.num_tris))
        f = np.array([(t[0], t[1], t[2]) for t in tris], int)
        return trimesh.Trimesh(v, f, process=False)
    return None


def _geometry(
    model: pin.Model, urdf_xml: str, kind: pin.GeometryType, dirs: list[str]
) -> list[tuple[pin.GeometryObject, trimesh.Trimesh]]:
    try:
        gm = pin.buildGeomFromUrdfString(model, urdf_xml, kind, package_dirs=dirs)
    except (RuntimeError, ValueError, OSError):  # a mesh file missing or unreadable
        return []
    out = []
    for g in gm.geometryObjects:
        mesh = _mesh_of(g.geometry)
        if mesh is not None:
            out.append((g, mesh))
    return out


def _link(model: pin.Model, g: pin.GeometryObject) -> str:
    return str(model.frames[g.parentFrame].name)


def _segments(model: pin.Model, joint: int, tips: dict[int, list[Array]]) -> trimesh.Trimesh:
    """Segments from joint ``joint``'s origin to its children's origins and to its tips."""
    ends = [np.asarray(model.jointPlacements[c].translation) for c in model.children[joint]]
    ends += tips.get(joint, [])
    parts = [trimesh.creation.icosphere(subdivisions=1, radius=1.5 * SEGMENT_RADIUS)]
    parts += [
        trimesh.creation.cylinder(radius=SEGMENT_RADIUS, segment=[np.zeros(3), e], sections=8)
        for e in ends
        if np.linalg.norm(e) > 1e-6
    ]
    return join(parts)


def robot_geometry(
    model: pin.Model,
    urdf_xml: str,
    folders: list[Path],
    tips: dict[str, tuple[str, float]],
) -> RobotGeometry:
    """The parts of a robot (unpainted), built once per URDF digest and tips. ``tips``:
    fingertip frame and radius [m] by finger (spheres where a tip frame's link has no
    geometry)."""
    key = (urdf_digest(urdf_xml), tuple(sorted(tips.items())))
    if key not in _CACHE:
        _CACHE[key] = _build(model, urdf_xml, folders, tips)
    return _CACHE[key]


def _build(
    model: pin.Model, urdf_xml: str, folders: list[Path], tips: dict[str, tuple[str, float]]
) -> RobotGeometry:
    dirs = [str(f) for f in folders]
    visual = _geometry(model, urdf_xml, pin.GeometryType.VISUAL, dirs)
    collision = _geometry(model, urdf_xml, pin.GeometryType.COLLISION, dirs)
    has_visual = {g.parentJoint for g, _ in visual}
    chosen = visual + [(g, m) for g, m in collision if g.parentJoint not in has_visual]
    used = {"visual": bool(visual), "collision": len(chosen) > len(visual)}
    source = "+".join(k for k, v in used.items() if v) or "none"
    parts = [
        Part(
            g.name,
            g.parentJoint,
            np.asarray(g.placement.homogeneous),
            m,
            _link(model, g),
        )
        for g, m in chosen
    ]
    with_geometry = {g.parentJoint for g, _ in chosen}
    tip_points: dict[int, list[Array]] = {}
    for finger, (frame, radius) in tips.items():
        f = model.frames[model.getFrameId(frame)]
        tip_points.setdefault(f.parentJoint, []).append(np.asarray(f.placement.translation))
        if f.parentJoint not in with_geometry:
            ball = trimesh.creation.icosphere(subdivisions=2, radius=radius)
            ball.apply_translation(np.asarray(f.placement.translation))
            name = f"{finger}_tip"
            parts.append(Part(name, f.parentJoint, np.eye(4), ball, frame))
    for j in range(model.njoints):
        if j not in with_geometry:
            joint = str(model.names[j])
            mesh = _segments(model, j, tip_points)
            parts.append(Part(f"{joint}_segments", j, np.eye(4), mesh, joint))
    return RobotGeometry(tuple(parts), source)
