"""Grip forces that hold: the load (Omega_T and the weight) and, with the object's mass, a
push of ``push_acceleration`` times the mass along each of the world's +-x, +-y, +-z.

The fingers are commanded as stiffnesses (the hand packets: K = k_n n n' + k_t (I - n n')
about x_cmd), so a push does not get the forces an optimizer would pick: the object moves
until the fingers' springs balance it, and contact i's force changes by the stiffness
response dF_i = K_i G_i' K_g^+ dw (``grasp_stiffness``). The grip is sized so that the
nominal forces f and every f + dF_j keep the minimum normal force and stay inside the
safety cones and the capability sets (``grasp_forces`` with load cases). The stiffness the
packets command depends on the normal force (``commands.contact_stiffness``: a fingertip
rolling on a curved surface loses f_n / (R + r) of it), so the sizing iterates: forces ->
stiffness -> increments -> forces, and the final forces are checked against the
increments of their own stiffness (``pushes_held``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from robot_models.arrays import Array
from robot_models.contact import PointContact
from robot_models.hand import Hand
from solvers.errors import SubproblemError
from solvers.programs.status import SolveInfo, SolverOptions
from solvers.society.commands import POINT_TIP_RADIUS, contact_curvature, contact_stiffness
from solvers.subproblems.contact_system import ContactSystem
from solvers.subproblems.grasp_forces import GraspForceOptimization, GraspForces
from solvers.subproblems.grasp_stiffness import contact_stiffnesses, stiffness_response

PUSH_DIRECTIONS = np.vstack([np.eye(3), -np.eye(3)])  # world +x, +y, +z, -x, -y, -z
ITERATIONS = 4  # forces -> stiffness -> forces rounds at most
CONVERGED = 1e-3  # relative change of the normal forces that ends the rounds
CASE_TOLERANCE = 1e-6  # [N] a case's margin above -this holds ...
CASE_SLACK = 0.02  # ... plus this fraction of the largest force
BISECTIONS = 6  # halvings of the push fraction when the whole push cannot be held (1/64)


@dataclass(frozen=True)
class GripSpec:
    """What grip forces must do besides balancing the load: press every contact with at
    least ``min_normal_force`` [N], stay inside the friction cone of mu /
    ``friction_safety``, and hold so through a push of ``push_acceleration`` [m/s^2] times
    the object's mass along each world axis, both ways (0: the load alone; no mass: no
    push)."""

    min_normal_force: float = 1.0  # [N]
    friction_safety: float = 1.5
    push_acceleration: float = 10.0  # [m/s^2], the Actuation agent's default push

    def __post_init__(self) -> None:
        if not (np.isfinite(self.min_normal_force) and self.min_normal_force >= 0):
            raise SubproblemError("the minimum normal force must be finite and >= 0")
        if not (np.isfinite(self.friction_safety) and self.friction_safety >= 1):
            raise SubproblemError("the friction safety factor must be >= 1")
        if not (np.isfinite(self.push_acceleration) and self.push_acceleration >= 0):
            raise SubproblemError("the push acceleration must be finite and >= 0")


@dataclass(frozen=True)
class Grip:
    forces: GraspForces  # sized for push_fraction of the push (0: the load alone)
    pushes: int  # the push cases asked (0: none: no mass or no push acceleration)
    pushes_held: bool  # every push case holds with the forces' own stiffness
    stiffness: Array  # (n, 3, 3) contact coordinates [N/m]: what the packets command
    push_fraction: float = 1.0  # of the asked push the forces are sized for (1: all of it)
    infos: tuple[SolveInfo, ...] = ()  # every grip solve, in order


def push_loads(mass: float | None, acceleration: float, R_world_object: Array) -> Array:
    """The extra wrenches (object frame, through the centre) of the six pushes; (0, 6)
    without a mass or a push."""
    if mass is None or mass <= 0 or acceleration <= 0:
        return np.zeros((0, 6))
    out = np.zeros((6, 6))
    out[:, :3] = mass * acceleration * PUSH_DIRECTIONS @ np.asarray(R_world_object, float)
    return out


def stiffnesses(
    contacts: Sequence[PointContact],
    holders: Sequence[str | None],
    hand: Hand | None,
    normal_forces: Array,
) -> Array:
    """Per contact the packets' stiffness in contact coordinates for these normal forces
    (a point contact without a finger: a free fingertip of ``POINT_TIP_RADIUS``)."""
    kn, kt = [], []
    for c, name, fn in zip(contacts, holders, normal_forces, strict=True):
        radius = POINT_TIP_RADIUS
        if hand is not None and name is not None:
            radius = hand.finger(name).tip_radius
        curvature = contact_curvature(c.point.shape_operator)
        k_n, k_t = contact_stiffness(float(fn), curvature, radius)
        kn.append(k_n)
        kt.append(k_t)
    return contact_stiffnesses(kn, kt)


def grip_forces(
    system: ContactSystem,
    contacts: Sequence[PointContact],
    holders: Sequence[str | None],
    hand: Hand | None,
    load: Array,
    pushes: Array,
    grip: GripSpec,
    options: SolverOptions | None = None,
) -> Grip:
    """The grip forces on ``system`` (capability sets in newtons) for ``load`` and the
    ``pushes`` (``push_loads``). Where the whole push cannot be held, the forces are sized
    for the largest fraction of it that can (``Grip.push_fraction``, by bisection)."""
    plain = GraspForceOptimization(system.shape_key, "grip", options).solve(
        system, load, grip.min_normal_force, grip.friction_safety
    )
    K0 = stiffnesses(contacts, holders, hand, _normals(plain.forces, grip))
    usable = plain.info.status.usable
    infos = [plain.info]
    if not usable or len(pushes) == 0:
        return Grip(plain, len(pushes), usable, K0, 1.0 if usable else 0.0, tuple(infos))
    robust = GraspForceOptimization(system.shape_key, "grip", options, cases=len(pushes))

    def solve(increments: Array) -> GraspForces | None:
        res = robust.solve(system, load, grip.min_normal_force, grip.friction_safety, increments)
        infos.append(res.info)
        return res if res.info.status.usable else None

    best: GraspForces | None = None
    K, fn = K0, _normals(plain.forces, grip)
    for _ in range(ITERATIONS):  # forces -> stiffness -> increments -> forces
        response = stiffness_response(system, K, pushes)
        res = solve(response.increments) if response.balanced else None
        if res is None:  # some push cannot be resisted, or not within the cones
            break
        best, new = res, _normals(res.forces, grip)
        K = stiffnesses(contacts, holders, hand, new)
        if np.max(np.abs(new - fn)) <= CONVERGED * max(1.0, float(np.max(np.abs(new)))):
            break
        fn = new
    if best is not None:
        held = _holds_through(system, best.forces, K, pushes, grip)
        return Grip(best, len(pushes), held, K, 1.0, tuple(infos))
    response = stiffness_response(system, K0, pushes)
    lo, hi = 0.0, 1.0
    if response.balanced:  # the largest fraction of the push the fingers can hold
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            res = solve(mid * response.increments)
            if res is None:
                hi = mid
            else:
                lo, best = mid, res
    if best is None:
        return Grip(plain, len(pushes), False, K0, 0.0, tuple(infos))
    K = stiffnesses(contacts, holders, hand, _normals(best.forces, grip))
    return Grip(best, len(pushes), False, K, lo, tuple(infos))


def _normals(forces: Array, grip: GripSpec) -> Array:
    """The normal forces the stiffness is sized for (NaN iterates: the minimum)."""
    fn = np.asarray(forces, float)[:, 0]
    return np.where(np.isfinite(fn), np.maximum(fn, grip.min_normal_force), grip.min_normal_force)


def _holds_through(
    system: ContactSystem, forces: Array, K: Array, pushes: Array, grip: GripSpec
) -> bool:
    """Whether f + dF_j (the increments of stiffness K) keeps every case inside the safety
    cones with the minimum normal force: the check of the final forces."""
    response = stiffness_response(system, K, pushes)
    if not response.balanced:
        return False
    F = forces[None] + response.increments
    mu = system.friction / grip.friction_safety
    margin = mu * F[..., 0] - np.linalg.norm(F[..., 1:], axis=2)
    floor = F[..., 0] - grip.min_normal_force
    # the forces were sized for the previous round's stiffness: a small relative slack
    tol = CASE_TOLERANCE + CASE_SLACK * float(np.max(np.abs(F)))
    return bool(np.all(margin >= -tol) and np.all(floor >= -tol))
