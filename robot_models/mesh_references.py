"""Where a URDF's mesh references point, checked before any mesh is read.

A reference (``<mesh filename=...>``) is one of: a path relative to the URDF's folder, or
``package://<pkg>/<path>``. Anything else (an absolute path, a drive letter, ``file://``,
``http://`` or any other URL) is refused: a hand's files come with it.

- In an archive (``archive_member``), a relative reference resolves against the URDF's
  folder and must stay inside the archive; ``package://<pkg>/<path>`` is the archive member
  whose path is the longest tail of ``<pkg>/<path>`` (so a ROS package zipped from its own
  folder, or from the folder above, resolves as it is).
- On disk (``localize``), a relative reference resolves against the URDF's folder and
  ``package://<pkg>/<path>`` in the package folders given (``DIR/<pkg>/<path>``, or
  ``DIR/<path>`` where ``DIR`` is named ``<pkg>``); without package folders it is left for
  whoever loads the geometry (example-robot-data's hands). The text that comes back names
  every mesh by its absolute path, so Pinocchio, coal and MuJoCo need no search folders.
"""

from __future__ import annotations

import hashlib
import posixpath
import re
import xml.etree.ElementTree as ET
from collections.abc import Collection, Sequence
from pathlib import Path
from xml.sax.saxutils import quoteattr

from robot_models.errors import MalformedURDFError, UnsafeURDFError
from robot_models.urdf import screen_urdf

PACKAGE = "package://"
MESH_SUFFIXES = (".stl", ".dae", ".obj")
_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.\-]*:")


def mesh_references(root: ET.Element) -> list[str]:
    """The distinct mesh references of the URDF tree, in document order."""
    return list(dict.fromkeys(m.get("filename", "") for m in root.iter("mesh")))


def _parts(reference: str) -> tuple[str, list[str]]:
    """(package or "", the path's parts) of an allowed reference; UnsafeURDFError else."""
    shown = repr(reference[:120])
    if not reference or "\\" in reference or "\x00" in reference:
        raise UnsafeURDFError(f"mesh reference {shown} is not a plain path")
    if not reference.lower().endswith(MESH_SUFFIXES) and "://" not in reference:
        raise UnsafeURDFError(f"mesh reference {shown}: only STL, DAE and OBJ meshes")
    if reference.startswith(PACKAGE):
        pkg, _, rest = reference[len(PACKAGE) :].partition("/")
        parts = rest.split("/")
        if not pkg or not rest or ".." in parts or pkg in (".", ".."):
            raise UnsafeURDFError(f"mesh reference {shown} is not package://<pkg>/<path>")
        if not rest.lower().endswith(MESH_SUFFIXES):
            raise UnsafeURDFError(f"mesh reference {shown}: only STL, DAE and OBJ meshes")
        return pkg, [p for p in parts if p not in ("", ".")]
    if reference.startswith("/") or _SCHEME.match(reference):
        raise UnsafeURDFError(
            f"mesh reference {shown} is an absolute path or a URL: only paths relative to "
            "the URDF and package:// references are taken"
        )
    return "", reference.split("/")


def archive_member(reference: str, urdf_member: str, members: Collection[str]) -> str:
    """The archive member a mesh reference of the URDF at ``urdf_member`` names."""
    pkg, parts = _parts(reference)
    if not pkg:
        path = posixpath.normpath(posixpath.join(posixpath.dirname(urdf_member), *parts))
        if path.startswith("../") or path == ".." or path.startswith("/"):
            raise UnsafeURDFError(f"mesh reference {reference[:120]!r} leaves the archive")
        if path not in members:
            raise MalformedURDFError(f"mesh reference {reference[:120]!r}: no {path} in it")
        return path
    whole = [pkg, *parts]
    for k in range(len(whole)):
        tail = "/".join(whole[k:])
        if tail in members:
            return tail
        for m in members:  # the archive's one top folder above the package's files
            if m.endswith("/" + tail) and m.count("/") == tail.count("/") + 1:
                return m
    raise MalformedURDFError(f"mesh reference {reference[:120]!r}: no such file in the archive")


def relative_reference(urdf_member: str, member: str) -> str:
    """The path of ``member`` relative to the folder of ``urdf_member`` (both archive paths)."""
    return posixpath.relpath(member, posixpath.dirname(urdf_member) or ".")


_FILENAME = re.compile(r"(<mesh\b[^>]*?\bfilename\s*=\s*)([\"'])(.*?)\2", re.S)


def rewrite(urdf_xml: str, new: dict[str, str]) -> str:
    """The URDF text with each mesh reference ``r`` in ``new`` replaced by ``new[r]``, the
    rest of the text as it was (re-serialized only where an attribute is escaped)."""

    def sub(m: re.Match[str]) -> str:
        value = new.get(m.group(3), m.group(3))
        return m.group(1) + quoteattr(value)

    text = _FILENAME.sub(sub, urdf_xml)
    wanted = [new.get(r, r) for r in mesh_references(screen_urdf(urdf_xml))]
    if mesh_references(screen_urdf(text)) == list(dict.fromkeys(wanted)):
        return text
    return _tree(urdf_xml, new)  # escaped references: the tree written out instead


def _tree(urdf_xml: str, new: dict[str, str]) -> str:
    """The URDF re-serialized with its mesh references replaced (comments dropped)."""
    root = screen_urdf(urdf_xml)
    for mesh in root.iter("mesh"):
        ref = mesh.get("filename", "")
        mesh.set("filename", new.get(ref, ref))
    return ET.tostring(root, encoding="unicode")


def _on_disk(reference: str, urdf_dir: Path, package_dirs: Sequence[Path]) -> Path | None:
    pkg, parts = _parts(reference)
    if not pkg:
        return urdf_dir.joinpath(*parts)
    if not package_dirs:
        return None  # left to the loader's own package folders
    for d in package_dirs:
        for cand in (d.joinpath(pkg, *parts), d.joinpath(*parts) if d.name == pkg else None):
            if cand is not None and cand.is_file():
                return cand
    raise MalformedURDFError(
        f"mesh reference {reference[:120]!r} is in none of the package folders "
        f"{[str(d) for d in package_dirs]}"
    )


def localize(
    urdf_xml: str, urdf_dir: Path, package_dirs: Sequence[Path] = ()
) -> tuple[str, str, list[Path]]:
    """(the URDF with absolute mesh paths, a digest of its text and mesh files, the mesh
    files). A URDF with nothing to resolve comes back unchanged, digest of its text alone."""
    root = screen_urdf(urdf_xml)
    found: dict[str, Path] = {}
    for ref in mesh_references(root):
        path = _on_disk(ref, urdf_dir, package_dirs)
        if path is None:
            continue
        if not path.is_file():
            raise MalformedURDFError(f"mesh reference {ref[:120]!r}: no file {path}")
        found[ref] = path.resolve()
    if not found:
        return urdf_xml, hashlib.sha256(urdf_xml.encode("utf-8")).hexdigest(), []
    # The digest: the text with each mesh named by its content, so a hand is the same
    # wherever its files lie and however its references are written.
    content = {r: "sha256:" + hashlib.sha256(p.read_bytes()).hexdigest() for r, p in found.items()}
    digest = hashlib.sha256(rewrite(urdf_xml, content).encode("utf-8")).hexdigest()
    text = rewrite(urdf_xml, {r: str(p) for r, p in found.items()})
    return text, digest, list(found.values())
