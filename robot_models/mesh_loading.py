"""Object meshes from STL, OBJ, PLY or GLB bytes (trimesh), checked, repaired and centred.

The file type is told by content, never by the name: a GLB's ``glTF`` magic, a PLY's
``ply`` line, a binary STL's header whose face count matches its length, an ASCII STL's
``solid``/``facet``, an OBJ's ``v``/``f`` lines. Caps (``MeshLimits``) on the bytes, the
vertices and the faces are checked from the header or a line count before anything is
parsed, and again after.

Repairs, each reported in ``LoadedMesh.repairs``: duplicate vertices merged; in a mesh
that is not closed, degenerate (zero-area) and duplicate faces removed and unused vertices
dropped, then holes closed where it is safe (every boundary loop a simple cycle, the
patches together at most ``MAX_FILL_AREA`` of the surface; each loop fanned from its
centroid); face winding made consistent and outward. A mesh that is still not closed
(boundary or non-manifold edges) is refused with a ``MeshError`` that says how many edges
are open, unless the caller asks for its convex hull instead (``hull=True``: an explicit,
reported approximation); so is one with a vertex or face count beyond the caps, no volume,
or a size out of range. Self-intersections between closed bodies are accepted (inside is
inside any body: the winding number); within one body they are not looked for.

The object frame is the file's axes, scaled to metres, with its origin moved to the centre
of mass: the volume centroid of a uniform solid. A file of several closed bodies (convex
pieces, as V-HACD writes them) is the union of the bodies; its centroid and volume are
those of the bodies summed, so where bodies overlap that volume counts twice (reported).
"""

from __future__ import annotations

import io
import re
import struct
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array, IntArray
from robot_models.errors import ShapeError
from robot_models.surfaces.mesh import MeshSurface

if TYPE_CHECKING:  # trimesh (~0.3 s to import) is loaded by the functions that read a mesh
    import trimesh

MAX_FILL_AREA = 0.05  # holes closed only if their patches are at most this share of the area
MIN_SIZE, MAX_SIZE = 0.005, 2.0  # [m] the largest extent of an object after scaling
FILE_TYPES = ("stl", "obj", "ply", "glb")


class MeshError(ShapeError):
    """A mesh file that cannot be used as an object: the message names what is wrong."""


@dataclass(frozen=True)
class MeshLimits:
    """What one object mesh may be."""

    max_bytes: int = 20_000_000
    max_vertices: int = 200_000
    max_faces: int = 200_000


@dataclass(frozen=True)
class LoadedMesh:
    """A closed mesh in its object frame [m] (origin at the centre of mass)."""

    vertices: Array  # (n, 3) [m]
    faces: IntArray  # (m, 3)
    file_type: str
    centre: Array  # (3,) [m] the centre of mass in the file's (scaled) frame
    volume: float  # [m^3]
    bodies: int
    repairs: tuple[str, ...]
    base: MeshSurface = field(repr=False, compare=False)  # at the identity pose

    @property
    def extents(self) -> Array:
        out: Array = np.ptp(self.vertices, axis=0)
        return out

    def surface(self, pose: ArrayLike | None = None) -> MeshSurface:
        """The mesh's surface at ``pose`` (T_world_object), sharing one BVH."""
        return self.base.posed(pose)


def detect_type(data: bytes) -> str:
    """The mesh's file type from its content (one of ``FILE_TYPES``); MeshError if none."""
    if data[:4] == b"glTF":
        return "glb"
    if re.match(rb"ply\r?\n", data[:5]):
        return "ply"
    if len(data) >= 84:
        (n,) = struct.unpack_from("<I", data, 80)
        if len(data) == 84 + 50 * n:
            return "stl"
    head = data[:4096].lstrip().lower()
    if head.startswith(b"solid") and (b"facet" in head or b"endsolid" in head):
        return "stl"
    if b"\0" not in data[:4096] and re.search(rb"(?m)^v\s", data) and re.search(rb"(?m)^f\s", data):
        return "obj"
    raise MeshError(f"not a mesh file: its content is none of {', '.join(FILE_TYPES)}")


def _declared_counts(data: bytes, kind: str) -> tuple[int, int]:
    """Vertex and face counts as the file declares them, before parsing (0: unknown)."""
    if kind == "stl" and data[:4096].lstrip()[:5].lower() != b"solid":
        (n,) = struct.unpack_from("<I", data, 80)
        return 3 * n, n
    if kind == "stl":
        n = data.count(b"facet normal")
        return 3 * n, n
    if kind == "ply":
        header = data[: data.find(b"end_header")] if b"end_header" in data else data[:4096]
        counts = dict(re.findall(rb"element\s+(\w+)\s+(\d+)", header))
        return int(counts.get(b"vertex", 0)), int(counts.get(b"face", 0))
    if kind == "obj":
        return len(re.findall(rb"(?m)^v\s", data)), len(re.findall(rb"(?m)^f\s", data))
    return 0, 0


def _check_counts(vertices: int, faces: int, limits: MeshLimits) -> None:
    if vertices > limits.max_vertices:
        raise MeshError(f"the mesh has {vertices} vertices, at most {limits.max_vertices}")
    if faces > limits.max_faces:
        raise MeshError(f"the mesh has {faces} faces, at most {limits.max_faces}")


def _boundary_loops(F: IntArray) -> list[list[int]] | None:
    """The mesh's boundary as simple vertex cycles (a path that meets itself is split there,
    so holes that share a vertex come apart), or None if the open edges do not close."""
    directed = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    present = {(int(a), int(b)) for a, b in directed}
    out: dict[int, list[int]] = {}
    for a, b in sorted(present):
        if (b, a) not in present:
            out.setdefault(a, []).append(b)
    loops: list[list[int]] = []
    while out:
        start = next(iter(out))
        path, where, v = [start], {start: 0}, start
        while path:
            nexts = out.get(v)
            if not nexts:
                return None  # an open edge that leads nowhere
            b = nexts.pop()
            if not nexts:
                del out[v]
            if b in where:  # a cycle closes at b: split it off
                k = where[b]
                loops.append(path[k:])
                for u in path[k + 1 :]:
                    del where[u]
                path = path[: k + 1]
                if k == 0 and b not in out:
                    break
                v = b
                continue
            where[b] = len(path)
            path.append(b)
            v = b
    return loops


def _fill_holes(mesh: trimesh.Trimesh) -> str | None:
    """Close the boundary loops (a fan from each loop's centroid) if that is safe; a report
    of what was done, or None when nothing was (the caller then refuses the mesh)."""
    F = np.asarray(mesh.faces, dtype=np.int64)
    loops = _boundary_loops(F)
    if not loops:
        return None
    V = np.asarray(mesh.vertices, dtype=float)
    new_V, new_F, area = [V], [F], 0.0
    nv = len(V)
    for loop in loops:
        c = V[loop].mean(axis=0)
        idx = np.array(loop)
        nxt = np.roll(idx, -1)
        new_V.append(c[None])
        tri = np.column_stack([nxt, idx, np.full(len(idx), nv)])
        new_F.append(tri)
        area += float(np.linalg.norm(np.cross(V[idx] - c, V[nxt] - c), axis=1).sum() / 2)
        nv += 1
    if area > MAX_FILL_AREA * float(mesh.area):
        return None
    import trimesh

    filled = trimesh.Trimesh(np.vstack(new_V), np.vstack(new_F), process=False)
    if not filled.is_watertight:
        return None
    mesh.vertices, mesh.faces = filled.vertices, filled.faces
    share = 100 * area / float(filled.area)
    return f"closed {len(loops)} holes ({share:.2g} % of the surface)"


def _open_edges(mesh: trimesh.Trimesh) -> str:
    _, counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    return (
        f"{int((counts == 1).sum())} boundary edges and {int((counts > 2).sum())} "
        "non-manifold edges"
    )


def _repair(mesh: trimesh.Trimesh, hull: bool) -> list[str]:
    """Make the mesh closed and consistently wound, or raise MeshError (module docstring).
    Zero-area faces of a closed mesh are kept (they close T-junctions; the surface never
    puts a contact on them)."""
    repairs = []
    if hull:
        n_faces = len(mesh.faces)
        try:
            H = mesh.convex_hull
        except Exception as exc:  # Qhull: too few points, or all in a plane or a line
            raise MeshError(
                "the mesh has no convex hull with a volume (its points lie in a plane or a "
                "line, or are too few)"
            ) from exc
        if len(H.faces) < 4 or not H.is_volume:
            raise MeshError("the mesh's convex hull has no volume (its points lie in a plane)")
        mesh.vertices, mesh.faces = H.vertices, H.faces
        return [f"replaced by its convex hull ({len(H.faces)} faces for {n_faces})"]
    if not mesh.is_watertight:
        n_faces = len(mesh.faces)
        mesh.update_faces(mesh.nondegenerate_faces() & mesh.unique_faces())
        if len(mesh.faces) < n_faces:
            repairs.append(f"removed {n_faces - len(mesh.faces)} degenerate or duplicate faces")
        mesh.remove_unreferenced_vertices()
    if not mesh.is_watertight:
        filled = _fill_holes(mesh)
        if filled is None:
            raise MeshError(
                f"the mesh is not closed ({_open_edges(mesh)}) and its holes cannot be "
                "closed safely: export it as a closed (watertight) solid, or ask for its "
                'convex hull ("repair": "convex_hull")'
            )
        repairs.append(filled)
    import trimesh

    before = np.asarray(mesh.faces).copy()
    trimesh.repair.fix_normals(mesh, multibody=True)
    if not np.array_equal(before, mesh.faces):
        repairs.append("made the face winding consistent and outward")
    return repairs


def load_mesh(
    data: bytes,
    scale: float = 1.0,
    limits: MeshLimits | None = None,
    name: str = "",
    hull: bool = False,
) -> LoadedMesh:
    """The closed, centred object mesh of a file's bytes, its vertices times ``scale``
    (to metres), or with ``hull`` its convex hull; MeshError saying what is wrong
    otherwise."""
    limits = limits or MeshLimits()
    if len(data) > limits.max_bytes:
        raise MeshError(f"the mesh file has {len(data)} bytes, at most {limits.max_bytes}")
    if not (np.isfinite(scale) and scale > 0):
        raise MeshError(f"a mesh's scale must be finite and > 0, got {scale!r}")
    kind = detect_type(data)
    _check_counts(*_declared_counts(data, kind), limits)
    import trimesh

    try:
        loaded = trimesh.load(io.BytesIO(data), file_type=kind, force="mesh", process=True)
    except Exception as exc:  # trimesh's parsers raise what they raise
        raise MeshError(f"the {kind.upper()} file cannot be read: {exc}"[:300]) from exc
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise MeshError(f"the {kind.upper()} file holds no triangles")
    mesh = loaded
    _check_counts(len(mesh.vertices), len(mesh.faces), limits)
    if not np.all(np.isfinite(mesh.vertices)):
        raise MeshError("the mesh has non-finite vertex coordinates")
    mesh.apply_scale(float(scale))
    size = float(mesh.extents.max())
    if not MIN_SIZE <= size <= MAX_SIZE:
        raise MeshError(
            f"the object is {size:.4g} m across after scale {scale:g}; it must be "
            f"{MIN_SIZE} to {MAX_SIZE} m (is the scale to metres right?)"
        )
    repairs = _repair(mesh, hull)
    bodies = int(mesh.body_count)
    volume = float(mesh.volume)
    if not (mesh.is_volume and volume > 0):
        raise MeshError("the mesh does not bound a volume (inconsistent or inverted faces)")
    centre = np.asarray(mesh.center_mass, dtype=float)
    if bodies > 1:
        repairs.append(
            f"{bodies} closed bodies: volume and centre of mass are the bodies' summed "
            "(overlaps counted twice)"
        )
    V = np.asarray(mesh.vertices, dtype=float) - centre
    F = np.asarray(mesh.faces, dtype=np.int64)
    try:
        base = MeshSurface(V, F, name=name)
    except ShapeError as exc:
        raise MeshError(str(exc)) from exc
    return LoadedMesh(V, F, kind, centre, volume, bodies, tuple(repairs), base)
