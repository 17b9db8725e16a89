"""Parse URDF text into a Pinocchio model, turning every parser failure into a typed error."""

from __future__ import annotations

import hashlib
import xml.etree.ElementTree as ET

import pinocchio as pin

from robot_models.errors import FrameNotFoundError, MalformedURDFError


def load_model(urdf_xml: str) -> pin.Model:
    """A fixed-base Pinocchio model of the URDF text; MalformedURDFError when it is not one."""
    if not isinstance(urdf_xml, str) or not urdf_xml.strip():
        raise MalformedURDFError("the URDF is empty")
    try:
        root = ET.fromstring(urdf_xml)
    except ET.ParseError as exc:
        raise MalformedURDFError(f"the URDF is not well-formed XML: {exc}") from exc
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
