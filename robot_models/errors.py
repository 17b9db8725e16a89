"""Typed errors of the model layer: one base, one subclass per way a model can be wrong."""

from __future__ import annotations


class RobotModelError(Exception):
    """Base of every error raised by ``robot_models``."""


class MalformedURDFError(RobotModelError):
    """The URDF text could not be parsed into a kinematic model."""


class UnsafeURDFError(MalformedURDFError):
    """The URDF was refused before parsing: a DTD, entities, a path outside, or its size."""


class SpecError(RobotModelError):
    """A hand or arm spec is malformed or does not match its URDF."""


class FrameNotFoundError(SpecError):
    """A spec names a frame that the URDF lacks."""

    def __init__(self, frame: str, available: list[str]) -> None:
        shown = ", ".join(sorted(available)[:20])
        more = "" if len(available) <= 20 else f", ... ({len(available)} in all)"
        super().__init__(f"frame {frame!r} is not in the URDF; frames: {shown}{more}")
        self.frame = frame
        self.available = available


class UnknownModelError(RobotModelError):
    """No bundled or registered hand or arm has this name."""

    def __init__(self, kind: str, name: str, known: list[str]) -> None:
        super().__init__(f"unknown {kind} {name!r}; known: {', '.join(sorted(known))}")
        self.kind = kind
        self.name = name
        self.known = known


class ModelUnavailableError(RobotModelError):
    """A known model whose URDF is not installed (e.g. example-robot-data missing)."""


class ConfigurationError(RobotModelError, ValueError):
    """A joint configuration of the wrong size or with non-finite entries."""


class ShapeError(RobotModelError):
    """An object shape was given invalid parameters (non-positive sizes, bad pose)."""


class ModelLimitError(UnsafeURDFError):
    """A hand beyond what this installation takes (fingers, joints, links, collision
    shapes, sizes): refused before any model is built. ``limit`` names the limit."""

    def __init__(self, message: str, limit: str, most: float) -> None:
        super().__init__(message)
        self.limit = limit
        self.most = most
