"""Parse URDF text into a Pinocchio model, turning every parser failure into a typed error."""

from __future__ import annotations

import hashlib
import xml.etree.ElementTree as ET

import pinocchio as pin
from defusedxml import DTDForbidden, EntitiesForbidden, ExternalReferenceForbidden
from defusedxml.ElementTree import fromstring as defused_fromstring

from robot_models.errors import FrameNotFoundError, MalformedURDFError, UnsafeURDFError

MAX_URDF_BYTES = 4_000_000


def screen_urdf(urdf_xml: str, max_bytes: int = MAX_URDF_BYTES) -> ET.Element:
    """Parse URDF text safely before Pinocchio sees it: no DTD, no entities (so no external
    entity reads and no entity expansion), at most ``max_bytes``. Returns the root."""
    if not isinstance(urdf_xml, str) or not urdf_xml.strip():
        raise MalformedURDFError("the URDF is empty")
    if len(urdf_xml.encode("utf-8")) > max_bytes:
        raise UnsafeURDFError(f"the URDF exceeds {max_bytes} bytes")
    try:
        return defused_fromstring(
            urdf_xml, forbid_dtd=True, forbid_entities=True, forbid_external=True
        )
    except (DTDForbidden, EntitiesForbidden, ExternalReferenceForbidden) as exc:
        raise UnsafeURDFError(f"the URDF declares a DTD or entities, refused: {exc}") from exc
    except ET.ParseError as exc:
        raise MalformedURDFError(f"the URDF is not well-formed XML: {exc}") from exc


def check_mesh_references(root: ET.Element) -> None:
    """Mesh references may only name relative paths inside an upload: no absolute path, no
    '..', no URL scheme (package://, file://)."""
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        parts = name.replace("\\", "/").split("/")
        if (
            not name
            or name.startswith("/")
            or "://" in name
            or ".." in parts
            or (len(name) > 1 and name[1] == ":")
        ):
            raise UnsafeURDFError(f"mesh reference {name!r} points outside the upload")


def load_model(urdf_xml: str) -> pin.Model:
    """A fixed-base Pinocchio model of the URDF text; MalformedURDFError when it is not one
    (UnsafeURDFError for a DTD, entities or an oversized file)."""
    root = screen_urdf(urdf_xml)
    if root.tag != "robot":
        raise MalformedURDFError(f"the URDF's root element is <{root.tag}>, not <robot>")
    if root.find("link") is None:
        raise MalformedURDFError("the URDF has no <link>")
    try:
        return pin.buildModelFromXML(urdf_xml)
    except (RuntimeError, ValueError, IndexError) as exc:
        raise MalformedURDFError(f"Pinocchio cannot build a model from the URDF: {exc}") from exc


def frame_id(model: pin.Model, name: str) -> int:
    """Id of the frame named ``name``; a BODY frame wins over a JOINT frame of the same name."""
    ids = [i for i, f in enumerate(model.frames) if f.name == name]
    if not ids:
        raise FrameNotFoundError(name, [f.name for f in model.frames])
    bodies = [i for i in ids if model.frames[i].type == pin.FrameType.BODY]
    return bodies[0] if bodies else ids[0]


def urdf_digest(urdf_xml: str) -> str:
    """A content hash of the URDF text, used to key caches built from it."""
    return hashlib.sha256(urdf_xml.encode("utf-8")).hexdigest()
