"""Hand and arm specs: what a URDF alone does not say (fingers, tip frames, palm, nominal joints).

A spec is a small TOML file (or the same data as a mapping, for uploads). A hand spec::

    name = "utah_mit"
    kind = "hand"
    urdf = "utah_mit_hand.urdf"        # relative to the spec's folder, or
                                       # "example-robot-data:<path below robots/>"
    palm_frame = "palm"
    force_limit = 10.0                 # [N] per fingertip
    [fingers.index]
    tip_frame = "index_tip"            # frame at the centre of the fingertip sphere
    tip_radius = 0.0095                # [m]
    [nominal]                          # optional, per joint [rad]; default: mid-range
    index_abduction = 0.0

An arm spec has ``kind = "arm"``, ``base_frame`` and ``flange_frame`` instead of fingers.
The kinematic chains are found from the URDF tree, never listed here.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
import unicodedata
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from robot_models.errors import SpecError

ERD_PREFIX = "example-robot-data:"
# The one name rule of the API (schemas.common.NAME_PATTERN, the same pattern): after NFC,
# an ASCII letter then up to 63 letters, digits, '_', '.', '-'. Spec, finger, frame and
# nominal joint names follow it, so every name a spec gives can be named in a request.
NAME_PATTERN = r"^[A-Za-z][A-Za-z0-9_.\-]{0,63}$"
_NAME = re.compile(NAME_PATTERN.replace("$", r"\Z"))
MAX_TIP_RADIUS = 0.1  # [m]
MAX_FORCE_LIMIT = 1e4  # [N]
MAX_DESCRIPTION = 1000  # [characters]


@dataclass(frozen=True)
class FingerSpec:
    """One finger: the frame at its fingertip sphere's centre and the sphere's radius [m]."""

    name: str
    tip_frame: str
    tip_radius: float


@dataclass(frozen=True)
class HandSpec:
    """A hand: palm (hand) frame, fingers, nominal joints [rad], fingertip force limit [N]."""

    name: str
    urdf: str
    palm_frame: str
    fingers: tuple[FingerSpec, ...]
    nominal: Mapping[str, float] = field(default_factory=dict)
    force_limit: float = 10.0
    description: str = ""
    source_dir: Path | None = None

    @property
    def finger_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fingers)

    def finger(self, name: str) -> FingerSpec:
        for f in self.fingers:
            if f.name == name:
                return f
        raise SpecError(f"hand {self.name!r} has no finger {name!r}; fingers: {self.finger_names}")


@dataclass(frozen=True)
class ArmSpec:
    """An arm: base frame, flange frame (where the hand mounts) and nominal joints [rad]."""

    name: str
    urdf: str
    base_frame: str
    flange_frame: str
    nominal: Mapping[str, float] = field(default_factory=dict)
    description: str = ""
    source_dir: Path | None = None


def valid_name(value: object) -> str | None:
    """``value`` in NFC when it follows the name rule, else None."""
    if not isinstance(value, str):
        return None
    name = unicodedata.normalize("NFC", value)
    return name if _NAME.match(name) else None


def _name(value: object, what: str, where: str) -> str:
    name = valid_name(value)
    if name is None:
        shown = repr(value)[:80] if isinstance(value, str) else type(value).__name__
        raise SpecError(
            f"{where}: {what} {shown} breaks the name rule: a letter, then up to 63 "
            "letters, digits, '_', '.' or '-'"
        )
    return name


def _text(data: Mapping[str, Any], key: str, where: str) -> str:
    value = data.get(key)
    if not isinstance(value, str) or not value:
        raise SpecError(f"{where}: {key!r} must be a non-empty string")
    return value


def _positive(value: Any, key: str, where: str, most: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SpecError(f"{where}: {key!r} must be a number")
    x = float(value)
    if not math.isfinite(x) or x <= 0 or x > most:
        raise SpecError(f"{where}: {key!r} must be finite, > 0 and <= {most:g}, got {value!r}")
    return x


def _description(data: Mapping[str, Any], where: str) -> str:
    value = data.get("description", "")
    if not isinstance(value, str) or len(value) > MAX_DESCRIPTION:
        raise SpecError(f"{where}: 'description' must be text of at most {MAX_DESCRIPTION}")
    return value


def _nominal(data: Mapping[str, Any], where: str) -> dict[str, float]:
    raw = data.get("nominal", {})
    if not isinstance(raw, Mapping):
        raise SpecError(f"{where}: 'nominal' must be a table of joint name -> angle")
    out: dict[str, float] = {}
    for k, v in raw.items():
        name = _name(k, "nominal joint", where)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise SpecError(f"{where}: nominal[{name!r}] must be a finite number")
        out[name] = float(v)
    return out


_HAND_KEYS = {
    "name",
    "kind",
    "urdf",
    "palm_frame",
    "fingers",
    "nominal",
    "force_limit",
    "description",
}
_ARM_KEYS = {"name", "kind", "urdf", "base_frame", "flange_frame", "nominal", "description"}


def parse_spec(data: Mapping[str, Any], source_dir: Path | None = None) -> HandSpec | ArmSpec:
    """Build a spec from its mapping; raises SpecError naming the offending key."""
    if not isinstance(data, Mapping):
        raise SpecError("a spec must be a table (mapping)")
    kind = data.get("kind", "hand")
    name = _name(data.get("name"), "name", "spec")
    where = f"spec {name!r}"
    if kind == "hand":
        unknown = set(data) - _HAND_KEYS
        if unknown:
            raise SpecError(
                f"{where}: unknown keys {sorted(unknown)}; allowed {sorted(_HAND_KEYS)}"
            )
        raw_fingers = data.get("fingers")
        if not isinstance(raw_fingers, Mapping) or not raw_fingers:
            raise SpecError(f"{where}: 'fingers' must name at least one finger")
        fingers = []
        for raw_name, f in raw_fingers.items():
            fname = _name(raw_name, "finger name", where)
            if not isinstance(f, Mapping):
                raise SpecError(f"{where}: finger {fname!r} must be a table")
            extra = set(f) - {"tip_frame", "tip_radius"}
            if extra:
                raise SpecError(f"{where}: finger {fname!r} has unknown keys {sorted(extra)}")
            fw = f"{where}, finger {fname!r}"
            fingers.append(
                FingerSpec(
                    name=fname,
                    tip_frame=_name(f.get("tip_frame"), "tip_frame", fw),
                    tip_radius=_positive(f.get("tip_radius"), "tip_radius", fw, MAX_TIP_RADIUS),
                )
            )
        force_limit = data.get("force_limit", 10.0)
        return HandSpec(
            name=name,
            urdf=_text(data, "urdf", where),
            palm_frame=_name(data.get("palm_frame"), "palm_frame", where),
            fingers=tuple(fingers),
            nominal=_nominal(data, where),
            force_limit=_positive(force_limit, "force_limit", where, MAX_FORCE_LIMIT),
            description=_description(data, where),
            source_dir=source_dir,
        )
    if kind == "arm":
        unknown = set(data) - _ARM_KEYS
        if unknown:
            raise SpecError(f"{where}: unknown keys {sorted(unknown)}; allowed {sorted(_ARM_KEYS)}")
        return ArmSpec(
            name=name,
            urdf=_text(data, "urdf", where),
            base_frame=_name(data.get("base_frame"), "base_frame", where),
            flange_frame=_name(data.get("flange_frame"), "flange_frame", where),
            nominal=_nominal(data, where),
            description=_description(data, where),
            source_dir=source_dir,
        )
    raise SpecError(f"{where}: kind must be 'hand' or 'arm', got {kind!r}")


def load_spec(path: str | Path) -> HandSpec | ArmSpec:
    """Read a spec from a TOML (or JSON) file; its relative ``urdf`` resolves beside it."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
        data = json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
    except (OSError, tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise SpecError(f"cannot read spec {path}: {exc}") from exc
    return parse_spec(data, source_dir=path.parent)


def resolve_urdf_path(spec: HandSpec | ArmSpec) -> Path:
    """Where the spec's URDF lies: beside the spec, or inside example-robot-data's robots/."""
    from robot_models.errors import ModelUnavailableError

    if spec.urdf.startswith(ERD_PREFIX):
        return example_robot_data_dir() / spec.urdf[len(ERD_PREFIX) :]
    if spec.source_dir is None:
        raise ModelUnavailableError(f"spec {spec.name!r} has a relative URDF path and no folder")
    return spec.source_dir / spec.urdf


def example_robot_data_dir() -> Path:
    """The ``robots`` folder of the installed example-robot-data (data-only since version 6)."""
    import importlib.metadata

    from robot_models.errors import ModelUnavailableError

    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise ModelUnavailableError(
            "example-robot-data is not installed (pip install 'grasp-society[test]')"
        ) from exc
    robots = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    if not robots.is_dir():
        raise ModelUnavailableError(f"example-robot-data has no robots folder at {robots}")
    return robots
