"""The hands and arms this project knows by name: bundled specs plus example-robot-data's."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from robot_models.arm import Arm
from robot_models.errors import ModelUnavailableError, RobotModelError, UnknownModelError
from robot_models.hand import Hand
from robot_models.spec import ERD_PREFIX, ArmSpec, HandSpec, load_spec, resolve_urdf_path

log = logging.getLogger(__name__)
_HERE = Path(__file__).resolve().parent
SPEC_DIRS = (_HERE / "urdf", _HERE / "specs")
_EXTRA_DIRS: list[Path] = []  # folders of uploaded hands (spec JSON beside its URDF)
_FROM_FILES: dict[str, ModelEntry] = {}  # hands loaded from files by this process (add_hand)


def add_spec_dir(folder: Path) -> None:
    """Also know the models whose specs lie in ``folder`` (``*.json``); rescans."""
    folder = Path(folder)
    if folder not in _EXTRA_DIRS:
        _EXTRA_DIRS.append(folder)
    refresh()


def refresh() -> None:
    """Forget the scanned entries (after a spec was written or removed) and the hands
    loaded from uploaded specs (a name may now be another hand's)."""
    uploaded = [n for n, e in _entries().items() if e.source == "uploaded"]
    _entries.cache_clear()
    for name in uploaded:
        _hands.pop(name, None)


@dataclass(frozen=True)
class ModelEntry:
    """A named model: its spec, where its URDF comes from, and whether it is installed."""

    spec: HandSpec | ArmSpec
    source: str  # "bundled", "example-robot-data", "uploaded" or "files"

    @property
    def available(self) -> bool:
        try:
            return resolve_urdf_path(self.spec).is_file()
        except ModelUnavailableError:
            return False


@cache
def _entries() -> dict[str, ModelEntry]:
    out: dict[str, ModelEntry] = {}
    for folder in SPEC_DIRS:
        for path in sorted(folder.glob("*.toml")):
            spec = load_spec(path)
            source = "example-robot-data" if spec.urdf.startswith(ERD_PREFIX) else "bundled"
            out[spec.name] = ModelEntry(spec, source)
    for folder in _EXTRA_DIRS:
        for path in sorted(folder.glob("*.json")):
            try:
                spec = load_spec(path)
            except RobotModelError as exc:  # e.g. a name written before the name rule
                log.warning("uploaded spec %s skipped: %s", path.name, exc)
                continue
            if path.stem != spec.name or not isinstance(spec, HandSpec):
                log.warning("uploaded spec %s skipped: not the hand %r", path.name, spec.name)
                continue
            if spec.name not in out:  # an upload never shadows a bundled model
                out[spec.name] = ModelEntry(spec, "uploaded")
    out.update(_FROM_FILES)
    return out


def hand_entries() -> dict[str, ModelEntry]:
    return {k: e for k, e in _entries().items() if isinstance(e.spec, HandSpec)}


def arm_entries() -> dict[str, ModelEntry]:
    return {k: e for k, e in _entries().items() if isinstance(e.spec, ArmSpec)}


def hand_spec(name: str) -> HandSpec:
    entry = hand_entries().get(name)
    if entry is None:
        raise UnknownModelError("hand", name, list(hand_entries()))
    assert isinstance(entry.spec, HandSpec)
    return entry.spec


def arm_spec(name: str) -> ArmSpec:
    entry = arm_entries().get(name)
    if entry is None:
        raise UnknownModelError("arm", name, list(arm_entries()))
    assert isinstance(entry.spec, ArmSpec)
    return entry.spec


_hands: dict[str, Hand] = {}


def add_hand(hand: Hand) -> None:
    """Know ``hand`` (built from files, e.g. by the CLI) by its name in this process; it
    wins over a model of the same name."""
    _FROM_FILES[hand.name] = ModelEntry(hand.spec, "files")
    _entries.cache_clear()
    _hands[hand.name] = hand


def load_hand(name: str) -> Hand:
    """The named hand, loaded once per process (an uploaded one again after ``refresh``)."""
    hand = _hands.get(name)
    if hand is None:
        hand = _hands[name] = Hand.from_spec(hand_spec(name))
    return hand


@cache
def load_arm(name: str) -> Arm:
    """The named arm, loaded once per process."""
    return Arm.from_spec(arm_spec(name))
