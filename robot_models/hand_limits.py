"""What a hand may have, checked on its URDF tree (parsed with defusedxml) before any model
is built: counts (fingers, joints per finger, movable joints, links, collision shapes),
finite numbers of sane size, and finger joints whose names follow the name rule.

Pinocchio's data grow with the cube of the joint count (300 joints: about 900 MB per data),
so the counts are what bounds a hand's memory; the kinematics themselves (axes, limits) are
checked by ``KinematicChain`` when the model is built.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

from robot_models.errors import MalformedURDFError, ModelLimitError, SpecError
from robot_models.spec import HandSpec, valid_name


@dataclass(frozen=True)
class HandLimits:
    """The most a hand may have; a hand beyond any is refused naming the limit."""

    fingers: int = 8
    joints_per_finger: int = 8
    movable_joints: int = 32  # in the whole URDF (each Pinocchio data is O(n^3) in it)
    links: int = 64
    collision_shapes: int = 64
    extent: float = 10.0  # [m] the largest |origin| component and geometry size


def _limit(what: str, count: int, limit: str, most: int) -> ModelLimitError:
    return ModelLimitError(
        f"{what} {count}: at most {most} (the limit '{limit}')", limit=limit, most=most
    )


def _numbers(elem: ET.Element, attr: str, n: int, where: str) -> list[float]:
    text = elem.get(attr)
    if text is None:
        return []
    try:
        values = [float(x) for x in text.split()]
    except ValueError:
        raise MalformedURDFError(f"{where}: {attr}={text[:40]!r} is not {n} numbers") from None
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise MalformedURDFError(f"{where}: {attr}={text[:40]!r} is not {n} finite numbers")
    return values


# The primitive shapes' size attributes and how many numbers each holds.
_SHAPES = {"box": {"size": 3}, "sphere": {"radius": 1}, "cylinder": {"radius": 1, "length": 1}}


def _check_sizes(root: ET.Element, extent: float) -> None:
    """Origins and primitive sizes: finite, and no component beyond ``extent``."""
    for parent in root.iter():
        where = f"<{parent.tag} name={parent.get('name', '?')[:40]!r}>"
        for origin in parent.findall("origin"):
            xyz = _numbers(origin, "xyz", 3, where)
            _numbers(origin, "rpy", 3, where)
            if any(abs(v) > extent for v in xyz):
                raise ModelLimitError(
                    f"{where}: an origin beyond {extent:g} m (the limit 'extent')",
                    limit="extent",
                    most=extent,
                )
        for axis in parent.findall("axis"):
            _numbers(axis, "xyz", 3, where)
    for geometry in root.iter("geometry"):
        for shape, attrs in _SHAPES.items():
            for elem in geometry.findall(shape):
                for attr, n in attrs.items():
                    values = _numbers(elem, attr, n, f"<{shape}>")
                    if len(values) != n or any(v <= 0 or v > extent for v in values):
                        raise MalformedURDFError(
                            f"<{shape}>: {attr} must be {n} number(s) in (0, {extent:g}] m"
                        )


def _finger_joints(
    tip: str, palm: str, parent_of: dict[str, ET.Element], joints: dict[str, ET.Element]
) -> list[str]:
    """The movable joints from the palm link to the tip frame (a link, or a joint's
    frame), tip first; [] when the tip is not in the tree (the model build says so)."""
    out: list[str] = []
    link: str | None = tip
    if tip in joints and tip not in parent_of:  # a joint's frame moves with that joint
        j = joints[tip]
        if j.get("type") != "fixed":
            out.append(tip)
        parent = j.find("parent")
        link = None if parent is None else parent.get("link")
    seen: set[str] = set()
    while link is not None and link != palm and link in parent_of:
        if link in seen:
            raise MalformedURDFError(f"the URDF's links form a cycle through {link[:40]!r}")
        seen.add(link)
        j = parent_of[link]
        if j.get("type") != "fixed":
            out.append(j.get("name", ""))
        parent = j.find("parent")
        link = None if parent is None else parent.get("link")
    return out


def check_hand_tree(root: ET.Element, spec: HandSpec, limits: HandLimits | None = None) -> None:
    """Refuse a hand beyond ``limits`` (ModelLimitError naming the limit) or with numbers
    that are not finite or sane (MalformedURDFError), from its URDF tree alone."""
    limits = limits or HandLimits()
    if root.tag != "robot":
        raise MalformedURDFError(f"the URDF's root element is <{root.tag}>, not <robot>")
    if len(spec.fingers) > limits.fingers:
        raise _limit("fingers", len(spec.fingers), "fingers", limits.fingers)
    joint_elems = root.findall("joint")
    movable = [j for j in joint_elems if j.get("type") != "fixed"]
    if len(movable) > limits.movable_joints:
        raise _limit("movable joints", len(movable), "movable_joints", limits.movable_joints)
    links = root.findall("link")
    if len(links) > limits.links:
        raise _limit("links", len(links), "links", limits.links)
    shapes = sum(1 for _ in root.iter("collision"))
    if shapes > limits.collision_shapes:
        raise _limit("collision shapes", shapes, "collision_shapes", limits.collision_shapes)
    _check_sizes(root, limits.extent)
    joints = {j.get("name", ""): j for j in joint_elems}
    parent_of: dict[str, ET.Element] = {}
    for j in joint_elems:
        child = j.find("child")
        if child is not None and child.get("link") is not None:
            parent_of[str(child.get("link"))] = j
    for f in spec.fingers:
        chain = _finger_joints(f.tip_frame, spec.palm_frame, parent_of, joints)
        if len(chain) > limits.joints_per_finger:
            raise _limit(
                f"finger {f.name!r} has joints",
                len(chain),
                "joints_per_finger",
                limits.joints_per_finger,
            )
        _check_names(f.name, chain)


def _check_names(finger: str, joints: Sequence[str]) -> None:
    for name in joints:
        if valid_name(name) != name:
            raise SpecError(
                f"finger {finger!r}: joint {name[:80]!r} breaks the name rule (a letter, then "
                "up to 63 letters, digits, '_', '.' or '-'), so no request could name it"
            )
