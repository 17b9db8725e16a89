"""The object meshes this process knows by name: stored ones (a folder of ``<name>.json``
specs beside their mesh files, e.g. the service's uploads) and files registered in-process
(the command line's ``--object PATH``). A mesh is loaded, checked and centred once
(``robot_models.mesh_loading``) and shared: each request gets a posed view of it.

Mass, in order: the spec's ``mass`` [kg], else its ``density`` [kg/m^3] times the mesh's
volume, else none (the grip carries no weight).
"""

from __future__ import annotations

import hashlib
import json
import logging
import threading
from dataclasses import asdict, dataclass
from pathlib import Path

from numpy.typing import ArrayLike

from robot_models import registry as hand_registry
from robot_models.errors import UnknownModelError
from robot_models.memo import remember
from robot_models.mesh_loading import LoadedMesh, MeshError, MeshLimits, load_mesh
from robot_models.surfaces.mesh import MeshSurface

log = logging.getLogger(__name__)
MAX_CACHED = 32  # loaded meshes kept (each with its BVH)
OBJECTS_SUBDIR = "objects"


@dataclass(frozen=True)
class ObjectSpec:
    """A stored object: its mesh file (beside the spec, or a path), scale to metres, and
    its mass [kg] or density [kg/m^3] (at most one)."""

    name: str
    file: str
    scale: float = 1.0
    mass: float | None = None
    density: float | None = None
    hull: bool = False  # planned on its convex hull (an open mesh, by request)

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> ObjectSpec:
        data = json.loads(text)
        if not isinstance(data, dict):
            raise MeshError("an object spec must be a JSON object")
        try:
            return cls(**data)
        except TypeError as exc:
            raise MeshError(f"invalid object spec: {exc}") from exc


@dataclass(frozen=True)
class StoredObject:
    spec: ObjectSpec
    source: str  # "uploaded" or "file"
    mesh: LoadedMesh

    @property
    def mass(self) -> float | None:
        """[kg] the spec's mass, else density times volume, else None."""
        if self.spec.mass is not None:
            return self.spec.mass
        if self.spec.density is not None:
            return self.spec.density * self.mesh.volume
        return None

    def surface(self, pose: ArrayLike | None = None) -> MeshSurface:
        return self.mesh.surface(pose)


_dirs: list[Path] = []
_files: dict[str, tuple[ObjectSpec, Path]] = {}
# (name, file, its size and mtime, scale, hull): a file replaced under the same name (an
# object deleted and uploaded again) is loaded again, not served from here
_loaded: dict[tuple[str, str, int, int, float, bool], StoredObject] = {}
_digests: dict[tuple[str, int, int, str], str] = {}  # (file, size, mtime, spec) -> digest
_lock = threading.Lock()


def add_object_dir(folder: Path) -> None:
    """Also know the objects whose specs lie in ``folder`` (``<name>.json``)."""
    folder = Path(folder)
    with _lock:
        if folder not in _dirs:
            _dirs.append(folder)


def object_dirs() -> list[Path]:
    """Where stored objects are looked for: the folders added, and an ``objects`` folder in
    each uploads folder the hand registry knows (so every process that knows the uploaded
    hands, a planning worker too, knows the uploaded objects)."""
    extra = [d / OBJECTS_SUBDIR for d in hand_registry._EXTRA_DIRS]
    return [*_dirs, *(d for d in extra if d not in _dirs)]


def _specs() -> dict[str, tuple[ObjectSpec, Path, str]]:
    out: dict[str, tuple[ObjectSpec, Path, str]] = {}
    for folder in object_dirs():
        for path in sorted(folder.glob("*.json")) if folder.is_dir() else []:
            try:
                spec = ObjectSpec.from_json(path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                log.warning("object spec %s skipped: %s", path.name, exc)
                continue
            if spec.name != path.stem or Path(spec.file).name != spec.file:
                log.warning("object spec %s skipped: not the object %r", path.name, spec.name)
                continue
            out.setdefault(spec.name, (spec, folder / spec.file, "uploaded"))
    for name, (spec, path) in _files.items():
        out.setdefault(name, (spec, path, "file"))
    return out


def object_specs() -> dict[str, tuple[ObjectSpec, str]]:
    """Every known object's spec and source, by name."""
    return {k: (s, src) for k, (s, _, src) in sorted(_specs().items())}


def register_file(
    path: Path,
    scale: float = 1.0,
    mass: float | None = None,
    density: float | None = None,
    hull: bool = False,
    name: str | None = None,
) -> str:
    """Know the mesh file at ``path`` by a name (default: the file's stem) in this process;
    it is loaded and checked now (MeshError otherwise). The name."""
    path = Path(path).resolve()
    name = name or path.stem
    spec = ObjectSpec(name, str(path), scale, mass, density, hull)
    with _lock:
        _files[name] = (spec, path)
        for key in [k for k in _loaded if k[0] == name]:
            del _loaded[key]
    load_object(name)
    return name


def forget(name: str) -> None:
    """Drop a loaded object (after its files were removed or replaced)."""
    with _lock:
        _files.pop(name, None)
        for key in [k for k in _loaded if k[0] == name]:
            del _loaded[key]


def _entry(name: str) -> tuple[ObjectSpec, Path, str]:
    entry = _specs().get(name)
    if entry is None:
        raise UnknownModelError("object", name, list(_specs()))
    return entry


def _stamp(name: str, path: Path) -> tuple[int, int]:
    """The mesh file's size and modification time [ns] (MeshError when it is gone)."""
    try:
        st = path.stat()
    except OSError as exc:
        raise _unreadable(name, exc) from exc
    return st.st_size, st.st_mtime_ns


def _read(name: str, path: Path) -> bytes:
    try:
        return path.read_bytes()
    except OSError as exc:
        raise _unreadable(name, exc) from exc


def _unreadable(name: str, exc: OSError) -> MeshError:
    return MeshError(f"the mesh of object {name!r} cannot be read: {exc.strerror}")


def object_digest(name: str) -> str:
    """The named object's identity: the SHA-256 of its spec and its mesh file's bytes, so
    that the name given to another mesh (deleted and uploaded again) has another digest
    (UnknownModelError for an unknown name). Hashed once per file version."""
    spec, path, _ = _entry(name)
    size, mtime = _stamp(name, path)
    key = (str(path), size, mtime, spec.to_json())
    with _lock:
        found = _digests.get(key)
    if found is not None:
        return found
    data = _read(name, path)
    digest = hashlib.sha256(spec.to_json().encode() + b"\0" + data).hexdigest()
    with _lock:
        return remember(_digests, key, digest, 4 * MAX_CACHED)


def load_object(
    name: str, scale: float = 1.0, limits: MeshLimits | None = None, hull: bool = False
) -> StoredObject:
    """The named object, its mesh times ``scale`` more (its spec's scale first), its convex
    hull with ``hull`` (or a spec's); loaded once per (name, file, scale, hull)."""
    spec, path, source = _entry(name)
    hull = hull or spec.hull
    size, mtime = _stamp(name, path)
    key = (name, str(path), size, mtime, float(scale), hull)
    with _lock:
        found = _loaded.get(key)
    if found is not None:
        return found
    data = _read(name, path)
    mesh = load_mesh(data, spec.scale * float(scale), limits, name=name, hull=hull)
    obj = StoredObject(spec, source, mesh)
    with _lock:
        return remember(_loaded, key, obj, MAX_CACHED)
