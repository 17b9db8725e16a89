"""What a hand's mesh file may be, read cheaply before any mesh library sees it: its size,
and its vertex and face counts as the file states them (binary STL: the header's triangle
count, which must match the file's size; ASCII STL, OBJ: the lines; COLLADA: the
``count`` attributes of its arrays and primitives, parsed with defusedxml, no DTD)."""

from __future__ import annotations

import re
import struct
import xml.etree.ElementTree as ET
from dataclasses import dataclass

from defusedxml import DTDForbidden, EntitiesForbidden, ExternalReferenceForbidden
from defusedxml.ElementTree import fromstring as defused_fromstring

from robot_models.errors import MalformedURDFError, ModelLimitError, UnsafeURDFError


@dataclass(frozen=True)
class MeshLimits:
    """The most one mesh file may hold, and all of a hand's together."""

    mesh_bytes: int = 4_000_000
    faces: int = 50_000  # per mesh
    vertices: int = 150_000  # per mesh (an STL stores 3 per face)
    hand_faces: int = 200_000  # all meshes of a hand


@dataclass(frozen=True)
class MeshCounts:
    vertices: int
    faces: int


def _stl(data: bytes) -> MeshCounts:
    if len(data) >= 84:
        (n,) = struct.unpack_from("<I", data, 80)
        if len(data) == 84 + 50 * n:  # binary, whatever its header says
            return MeshCounts(3 * n, n)
    if data.lstrip()[:5].lower() != b"solid":
        raise MalformedURDFError("an STL mesh is neither binary (size 84 + 50 n) nor ASCII")
    n = len(re.findall(rb"\bfacet\b", data))
    return MeshCounts(len(re.findall(rb"\bvertex\b", data)), n)


def _obj(data: bytes) -> MeshCounts:
    lines = data.splitlines()
    return MeshCounts(
        sum(1 for x in lines if x.startswith(b"v ")), sum(1 for x in lines if x.startswith(b"f "))
    )


def _count(elem: ET.Element) -> int:
    try:
        return max(0, int(elem.get("count", "0")))
    except ValueError:
        raise MalformedURDFError("a COLLADA mesh has a count that is not a number") from None


def _dae(data: bytes) -> MeshCounts:
    try:
        root = defused_fromstring(data, forbid_dtd=True, forbid_entities=True)
    except (DTDForbidden, EntitiesForbidden, ExternalReferenceForbidden) as exc:
        raise UnsafeURDFError(f"a COLLADA mesh declares a DTD or entities: {exc}") from exc
    except ET.ParseError as exc:
        raise MalformedURDFError(f"a COLLADA mesh is not well-formed XML: {exc}") from exc
    floats = sum(_count(e) for e in root.iter() if e.tag.endswith("float_array"))
    faces = sum(
        _count(e)
        for e in root.iter()
        if e.tag.rsplit("}", 1)[-1] in ("triangles", "polylist", "polygons", "trifans")
    )
    return MeshCounts(floats // 3, faces)


_READERS = {".stl": _stl, ".obj": _obj, ".dae": _dae}


def _limit(what: str, count: int, limit: str, most: int) -> ModelLimitError:
    return ModelLimitError(f"{what} {count}: at most {most} (the limit '{limit}')", limit, most)


def check_mesh(name: str, data: bytes, limits: MeshLimits | None = None) -> MeshCounts:
    """The counts of the mesh file ``name`` (its suffix says the format); ModelLimitError
    naming the limit it passes, MalformedURDFError when it is not such a file."""
    limits = limits or MeshLimits()
    shown = repr(name[-120:])
    if len(data) > limits.mesh_bytes:
        raise _limit(f"mesh {shown} has bytes", len(data), "mesh_bytes", limits.mesh_bytes)
    suffix = name[name.rfind(".") :].lower()
    reader = _READERS.get(suffix)
    if reader is None:
        raise UnsafeURDFError(f"mesh {shown}: only STL, DAE and OBJ meshes")
    try:
        counts = reader(data)
    except MalformedURDFError as exc:
        raise MalformedURDFError(f"mesh {shown}: {exc}") from exc
    if counts.faces > limits.faces:
        raise _limit(f"mesh {shown} has faces", counts.faces, "faces", limits.faces)
    if counts.vertices > limits.vertices:
        raise _limit(f"mesh {shown} has vertices", counts.vertices, "vertices", limits.vertices)
    return counts
