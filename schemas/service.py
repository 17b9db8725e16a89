"""Wire types of the service itself: jobs, problems (RFC 9457), model and solver listings."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from schemas.common import MAX_CONTACTS, MAX_JOINTS, ForceLimit, JointPosition, Name, WireModel


class Job(WireModel):
    """An asynchronous plan: poll ``location`` until ``state`` is done (then it is the plan)."""

    id: str
    state: Literal["queued", "running", "done", "failed", "cancelled"]
    location: str
    detail: str | None = None


class InvalidParam(WireModel):
    name: str
    reason: str


class Problem(WireModel):
    """RFC 9457 problem details (``application/problem+json``)."""

    type: str = "about:blank"
    title: str
    status: int
    detail: str | None = None
    instance: str | None = None
    invalid_params: list[InvalidParam] | None = None


class FingerInfo(WireModel):
    name: str
    tip_frame: str
    tip_radius: float
    joints: list[str]


class HandInfo(WireModel):
    name: str
    source: str
    available: bool
    description: str
    palm_frame: str
    force_limit: float
    fingers: list[FingerInfo] | None = None


class ArmInfo(WireModel):
    name: str
    source: str
    available: bool
    description: str
    joints: list[str] | None = None


class SolverInfo(WireModel):
    name: str
    paths: list[Literal["direct", "cvxpy"]]
    problems: list[Literal["socp", "qp"]]


class Health(WireModel):
    status: Literal["ok", "warming"]  # warming: the bundled workspace models are being built
    version: str


class FingerUpload(WireModel):
    """One finger of an uploaded hand: the frame at its fingertip sphere's centre and the
    sphere's radius [m]."""

    tip_frame: Name
    tip_radius: Annotated[float, Field(gt=0, le=0.1, allow_inf_nan=False)]


class HandUpload(WireModel):
    """The spec of an uploaded hand (``POST /v1/models/hands``, form field ``spec``, JSON):
    what its URDF alone does not say. Every name follows the name rule."""

    name: Name
    kind: Literal["hand"] = "hand"
    palm_frame: Name
    fingers: Annotated[dict[Name, FingerUpload], Field(min_length=1, max_length=MAX_CONTACTS)]
    nominal: Annotated[dict[Name, JointPosition], Field(max_length=MAX_JOINTS)] = Field(
        default_factory=dict
    )  # per joint [rad or m]; default mid-range
    force_limit: ForceLimit = 10.0  # [N] per fingertip
    description: Annotated[str, Field(max_length=1000)] = ""
    urdf: Annotated[str | None, Field(min_length=1, max_length=255)] = Field(
        default=None,
        description="archive uploads only: the URDF's path inside the archive "
        "(default: the archive's only .urdf file)",
    )
