"""The contact system the subproblems work on: per contact its wrench matrix, friction and
finger capability set, all in the object frame about the object's centre.

Force variables are each contact's coordinates f = (f_n, f_1, f_2) (see
``robot_models.contact``): the friction cone is ||(f_1, f_2)|| <= mu f_n. The capability set
bounds what the finger can apply:

* ``ellipsoid`` (default): ||A f|| <= 1. From a finger's weighted Principally Conditioned
  Axes it is the ellipsoid with semi-axes f_max W sigma_k / sigma_ref along u_k, the
  paper's reading of the weighted PCAs as the finger's directional effectiveness (axes
  below 1e-3 f_max are held there so A stays finite). Without a finger (object-only
  requests) it is the bound f_n <= f_max: the paper's unit normal force.
* ``torque``: |B f| <= b componentwise, the joint torques J^T F within W tau_max, the
  physically stricter polytope.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from robot_models.conditioning import Conditioning
from robot_models.contact import PointContact
from robot_models.hand import Finger
from solvers.errors import SubproblemError

CAPABILITY_KINDS = ("ellipsoid", "torque")
MIN_AXIS = 1e-3  # smallest ellipsoid semi-axis, as a fraction of f_max


class ShapeKey(NamedTuple):
    """What fixes a subproblem's sparsity pattern: the contact count, the capability kind
    and (torque kind) each contact's polytope rows. A plain tuple equal to it is the same key."""

    n: int
    kind: str
    rows: tuple[int, ...]


def as_shape_key(key: tuple[object, ...]) -> ShapeKey:
    """``key`` (a ShapeKey or an equal plain tuple) as a ShapeKey, checked."""
    if isinstance(key, ShapeKey):
        return key
    if len(key) != 3:
        raise SubproblemError(f"a shape key is (n, kind, rows), got {key!r}")
    n, kind, rows = key
    if not isinstance(n, int) or isinstance(n, bool) or n < 0:
        raise SubproblemError(f"a shape key's contact count must be an int >= 0, got {n!r}")
    if kind not in CAPABILITY_KINDS:
        raise SubproblemError(f"capability kind must be one of {CAPABILITY_KINDS}, got {kind!r}")
    if not isinstance(rows, tuple) or not all(isinstance(r, int) for r in rows):
        raise SubproblemError(f"a shape key's rows must be a tuple of ints, got {rows!r}")
    return ShapeKey(n, str(kind), rows)


@dataclass(frozen=True)
class ContactSystem:
    """n contacts: G (n, 6, 3), friction (n,), and one capability set per contact."""

    G: Array
    friction: Array
    kind: str = "ellipsoid"
    A: Array = field(default_factory=lambda: np.zeros((0, 3, 3)))  # (n, 3, 3) ellipsoid
    B: tuple[Array, ...] = ()  # torque: per contact (r_i, 3)
    b: tuple[Array, ...] = ()  # torque: per contact (r_i,)
    points: Array = field(default_factory=lambda: np.zeros((0, 3)))  # (n, 3) object frame
    torque_scale: float = 1.0

    def __post_init__(self) -> None:
        n = self.n
        if self.G.shape != (n, 6, 3) or self.friction.shape != (n,):
            raise SubproblemError("G must be (n, 6, 3) and friction (n,)")
        if not (np.all(np.isfinite(self.G)) and np.all(np.isfinite(self.friction))):
            raise SubproblemError("contact data must be finite")
        if np.any(self.friction < 0):
            raise SubproblemError("friction must be >= 0")
        if self.kind not in CAPABILITY_KINDS:
            raise SubproblemError(f"capability kind must be one of {CAPABILITY_KINDS}")
        if self.kind == "ellipsoid" and self.A.shape != (n, 3, 3):
            raise SubproblemError("an ellipsoid capability needs A of shape (n, 3, 3)")
        if self.kind == "torque" and (len(self.B) != n or len(self.b) != n):
            raise SubproblemError("a torque capability needs B and b for every contact")

    @property
    def n(self) -> int:
        return int(self.G.shape[0])

    @property
    def shape_key(self) -> ShapeKey:
        """What fixes a subproblem's sparsity pattern."""
        rows = tuple(int(B.shape[0]) for B in self.B) if self.kind == "torque" else ()
        return ShapeKey(self.n, self.kind, rows)

    @property
    def unit_wrenches(self) -> Array:
        """(6, 3n): every contact's unit normal and friction-scaled tangential wrenches."""
        S = (
            np.stack([np.diag([1.0, m, m]) for m in self.friction])
            if self.n
            else np.zeros((0, 3, 3))
        )
        return np.concatenate(list(self.G @ S), axis=1) if self.n else np.zeros((6, 0))

    def wrench(self, forces: ArrayLike) -> Array:
        """Net wrench of contact-coordinate forces (n, 3)."""
        return np.asarray(np.einsum("nij,nj->i", self.G, np.asarray(forces, float)))

    def subset(self, keep: Sequence[int]) -> ContactSystem:
        keep = list(keep)
        return ContactSystem(
            G=self.G[keep],
            friction=self.friction[keep],
            kind=self.kind,
            A=self.A[keep] if self.kind == "ellipsoid" else self.A,
            B=tuple(self.B[i] for i in keep) if self.kind == "torque" else (),
            b=tuple(self.b[i] for i in keep) if self.kind == "torque" else (),
            points=self.points[keep] if len(self.points) else self.points,
            torque_scale=self.torque_scale,
        )


def normal_force_bound(f_max: float = 1.0) -> Array:
    """A with ||A f|| <= 1  <=>  f_n <= f_max (inside the cone): the paper's unit normal."""
    return np.diag([1.0 / _positive(f_max, "f_max"), 0.0, 0.0])


def ellipsoid_from_pcas(
    cond: Conditioning, R_object_palm: Array, contact: PointContact, f_max: float, sigma_ref: float
) -> Array:
    """A of the finger's weighted-PCA ellipsoid, in the contact's force coordinates.

    Semi-axes a_k = f_max W sigma_k / sigma_ref along u_k (palm frame), held >= 1e-3 f_max;
    ||A f|| <= 1 with A = diag(1 / a) (R_object_palm U)^T R_contact.
    """
    f_max = _positive(f_max, "f_max")
    a = f_max * max(cond.weight, 0.0) * cond.singular_values / _positive(sigma_ref, "sigma_ref")
    a = np.maximum(a, MIN_AXIS * f_max)
    U = np.asarray(R_object_palm, float) @ cond.directions
    return np.asarray(np.diag(1.0 / a) @ U.T @ contact.force_frame)


def torque_polytope(
    J_palm: Array, weight: float, R_object_palm: Array, contact: PointContact, tau_max: float
) -> tuple[Array, Array]:
    """B, b with |B f| <= b: joint torques J^T F (F in the palm frame) within W tau_max."""
    B = np.asarray(J_palm, float).T @ np.asarray(R_object_palm, float).T @ contact.force_frame
    b = np.full(B.shape[0], max(weight, 0.0) * _positive(tau_max, "tau_max"))
    return B, b


def nominal_sigma(finger: Finger) -> float:
    """sigma_ref: the finger's largest singular value at its nominal configuration."""
    return float(finger.conditioning(finger.nominal).singular_values[0])


def fingertip_system(
    contacts: Sequence[PointContact],
    fingers: Sequence[Finger],
    joints: Sequence[Array],
    R_object_palm: Array,
    f_max: float,
    sigma_refs: Sequence[float],
    kind: str = "ellipsoid",
) -> ContactSystem:
    """Contacts held by fingertips: each capability set from the finger's conditioning at
    its joints (the weighted-PCA ellipsoid; with ``kind="torque"`` the torque polytope with
    tau_max = f_max sigma_ref)."""
    if kind not in CAPABILITY_KINDS:
        raise SubproblemError(f"capability kind must be one of {CAPABILITY_KINDS}")
    A, B, b = [], [], []
    for c, f, q, ref in zip(contacts, fingers, joints, sigma_refs, strict=True):
        cond = f.conditioning(q)
        if kind == "ellipsoid":
            A.append(ellipsoid_from_pcas(cond, R_object_palm, c, f_max, ref))
        else:
            Bi, bi = torque_polytope(f.jacobian(q), cond.weight, R_object_palm, c, f_max * ref)
            B.append(Bi)
            b.append(bi)
    if kind == "torque":
        return from_contacts(contacts, "torque", B=B, b=b)
    return from_contacts(contacts, "ellipsoid", A=np.stack(A))


def object_only_system(contacts: Sequence[PointContact], f_max: float = 1.0) -> ContactSystem:
    """Contacts without a hand: unit-normal-force bounds (the paper's object model)."""
    if not contacts:
        raise SubproblemError("a contact system needs at least one contact")
    A = np.stack([normal_force_bound(f_max) for _ in contacts])
    return from_contacts(contacts, "ellipsoid", A=A)


def from_contacts(
    contacts: Sequence[PointContact],
    kind: str,
    A: Array | None = None,
    B: Sequence[Array] = (),
    b: Sequence[Array] = (),
) -> ContactSystem:
    scales = {c.torque_scale for c in contacts}
    if len(scales) != 1:
        raise SubproblemError("all contacts of a system must share one torque scale")
    return ContactSystem(
        G=np.stack([c.wrench_matrix for c in contacts]),
        friction=np.array([c.friction for c in contacts]),
        kind=kind,
        A=np.zeros((0, 3, 3)) if A is None else np.asarray(A, float),
        B=tuple(np.asarray(x, float) for x in B),
        b=tuple(np.asarray(x, float) for x in b),
        points=np.stack([c.point.position for c in contacts]),
        torque_scale=scales.pop(),
    )


def _positive(x: float, name: str) -> float:
    v = float(x)
    if not np.isfinite(v) or v <= 0:
        raise SubproblemError(f"{name} must be finite and > 0, got {x!r}")
    return v
