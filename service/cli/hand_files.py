"""A hand from files for ``plan --hand-urdf FILE --hand-spec FILE``: screened as an upload
is (the URDF's size; defusedxml, no DTD or entities; the hand's limits; mesh references
relative to the URDF's folder or ``package://`` ones in ``--package-dir`` folders, no
absolute path or URL; each mesh file's size and faces), then known by its spec's name."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

from service.cli.common import UsageError


def _spec_mapping(path: Path) -> dict[str, object]:
    try:
        text = path.read_text(encoding="utf-8")
        data = json.loads(text) if path.suffix.lower() == ".json" else tomllib.loads(text)
    except OSError as exc:
        raise UsageError(f"cannot read {path}: {exc.strerror}") from exc
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise UsageError(f"{path} is not a TOML or JSON spec: {exc}") from exc
    if not isinstance(data, dict):
        raise UsageError(f"{path}: a spec is a table of keys")
    return data


def load_hand_files(urdf: str, spec: str, package_dirs: list[str]) -> str:
    """Screen and load the hand of ``urdf`` and ``spec``; the name plans know it by."""
    from robot_models.hand import Hand
    from robot_models.hand_limits import check_hand_tree
    from robot_models.mesh_files import MeshLimits, check_mesh
    from robot_models.mesh_references import localize
    from robot_models.registry import add_hand
    from robot_models.spec import HandSpec, parse_spec
    from robot_models.urdf import screen_urdf
    from service.limits import UploadLimits

    limits = UploadLimits()
    urdf_path, spec_path = Path(urdf), Path(spec)
    dirs = tuple(Path(d) for d in package_dirs)
    for d in dirs:
        if not d.is_dir():
            raise UsageError(f"--package-dir {d}: not a folder")
    mapping = {**_spec_mapping(spec_path), "urdf": str(urdf_path.resolve())}
    hand_spec = parse_spec(mapping, source_dir=spec_path.parent)
    if not isinstance(hand_spec, HandSpec):
        raise UsageError(f"{spec_path} is not a hand's spec (kind = 'hand')")
    try:
        data = urdf_path.read_bytes()
        if len(data) > limits.urdf_bytes:
            raise UsageError(f"{urdf_path} exceeds {limits.urdf_bytes} bytes")
        text = data.decode("utf-8")
    except OSError as exc:
        raise UsageError(f"cannot read {urdf_path}: {exc.strerror}") from exc
    except UnicodeDecodeError as exc:
        raise UsageError(f"{urdf_path} is not UTF-8 text") from exc
    check_hand_tree(screen_urdf(text, limits.urdf_bytes), hand_spec, limits.hand)
    mesh_limits, faces = MeshLimits(), 0
    for mesh in localize(text, urdf_path.parent, dirs)[2]:
        faces += check_mesh(str(mesh), mesh.read_bytes(), mesh_limits).faces
        if faces > mesh_limits.hand_faces:
            raise UsageError(f"the hand's meshes have over {mesh_limits.hand_faces} faces")
    add_hand(Hand.from_urdf_file(urdf_path, hand_spec, dirs))
    return hand_spec.name
