"""A mesh object given by a file on the command line (``--object PATH``, or ``"path"`` in the
request's mesh object): loaded and registered in this process under a name, so the request
names it as the server's requests name a stored mesh (a path is never read over HTTP)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import TypeVar

from pydantic import BaseModel

from robot_models.object_registry import register_file
from schemas.objects import MeshObject

R = TypeVar("R", bound=BaseModel)


def file_object_name(path: Path) -> str:
    """A name by the name rule from a file's stem (other characters become '_')."""
    stem = re.sub(r"[^A-Za-z0-9_.\-]", "_", path.stem)[:60]
    return stem if stem[:1].isalpha() else f"m{stem}"[:64]


def resolve_mesh_file(request: R, object_path: str | None, request_path: str) -> R:
    """The request with its mesh file (``object_path``, relative to the working folder, or
    the object's ``path``, relative to the request file) loaded and named; others as they
    are. The request's ``object`` keeps its pose, mass, scale, density and repair."""
    obj = getattr(request, "object", None)
    if obj is None:
        return request
    if object_path is not None:
        base = obj if isinstance(obj, MeshObject) else None
        obj = MeshObject(
            path=str(Path(object_path).resolve()),
            pose=obj.pose,
            mass=obj.mass,
            scale=base.scale if base is not None else 1.0,
            density=base.density if base is not None else None,
            repair=base.repair if base is not None else "close",
        )
    if not isinstance(obj, MeshObject) or obj.path is None:
        return request
    path = Path(obj.path)
    if not path.is_absolute():
        path = Path(request_path).resolve().parent / path
    name = register_file(
        path,
        scale=obj.scale,
        density=obj.density,
        hull=obj.repair == "convex_hull",
        name=file_object_name(path),
    )
    named = obj.model_copy(update={"name": name, "path": None, "scale": 1.0})
    return request.model_copy(update={"object": named})
