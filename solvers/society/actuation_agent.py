"""The Actuation agent (after the Conditioning agent): carries a plan's hand command
packets out in MuJoCo physics and reports whether the grasp holds.

The hand is its own URDF (collision geometry) with its root on a mocap body at the planned
hand pose; the object a free body with the request's mass (``DEFAULT_MASS`` when none) and
friction. The sequence, the controller and the disturbance protocol are in
``solvers.society.physics`` (docs/physics.md). Every outcome is a ``SimulationResult`` with
a status; nothing raises out of ``simulate`` but a bad argument of the caller.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from robot_models.hand import Finger, Hand
from robot_models.spec import resolve_urdf_path
from robot_models.surfaces.base import Surface
from solvers.society.commands import (
    POINT_TIP_RADIUS,
    FingerCommand,
    contact_curvature,
    contact_stiffness,
    stiffness,
)
from solvers.society.physics.control import FingerPlan
from solvers.society.physics.objects import SceneError
from solvers.society.physics.protocol import run
from solvers.society.physics.scene import fingertip_scene, hand_scene
from solvers.society.physics.types import DEFAULT_MASS, SimulationOptions, SimulationResult

GRAVITY = (0.0, 0.0, -9.81)  # [m/s^2] world frame, when the request gives none


def _ik(finger: Finger, target: Array, q0: Array, iterations: int = 60) -> Array:
    """Joints whose fingertip centre is nearest ``target`` (palm frame): damped least
    squares from q0, inside the joint limits."""
    q = q0.copy()
    for _ in range(iterations):
        e = target - finger.fingertip(q)
        if np.linalg.norm(e) < 1e-5:
            break
        J = finger.jacobian(q)
        dq = J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(3), e)
        q = finger.clip(q + dq)
    return q


def finger_plan(hand: Hand, command: FingerCommand, clearance: float) -> FingerPlan:
    """The protocol's view of one packet: its contact, stiffness and x_cmd; the finger's
    controlled point x is its fingertip sphere's point along the contact normal (centre -
    r n: the point that touches, wherever the plan left the tip; plans keep a small
    virtual margin off the surface); a pre-grasp ``clearance`` away from
    the contact along n - x (out of the object along its normal n, and back toward the
    palm along its -x axis: the finger opens), its joints by IK."""
    f = hand.finger(command.name)
    q = np.array([command.joints[j] for j in f.joint_names], dtype=float)
    centre = f.fingertip(q)
    contact = np.asarray(command.contact, float)
    n = centre - contact  # outward: the planned centre lies off the surface (tip + margin)
    n = n / np.linalg.norm(n) if np.linalg.norm(n) > 1e-9 else -contact / np.linalg.norm(contact)
    offset = -f.tip_radius * n  # the fingertip's point that touches: centre - r n
    u = n - np.array([1.0, 0.0, 0.0])  # out of the object and back toward the palm
    u = n if np.linalg.norm(u) < 1e-6 else u / np.linalg.norm(u)
    preshape = contact + clearance * u
    q_pre = _ik(f, preshape - offset, q)
    force = None if command.force is None else np.asarray(command.force, float)
    return FingerPlan(
        command.name,
        contact,
        offset,
        np.asarray(command.stiffness, float),
        np.asarray(command.x_cmd, float),
        f.fingertip(q_pre) + offset,
        q_pre,
        q,
        force,
    )


def _mesh_dir(hand: Hand) -> Path | None:
    try:
        urdf = resolve_urdf_path(hand.spec)
    except Exception:  # an uploaded hand: no folder beside it
        return None
    for d in (urdf.parent.parent / "meshes", urdf.parent / "meshes", urdf.parent):
        if d.is_dir():
            return d
    return None


def simulate(
    hand: Hand,
    surface: Surface,
    T_world_palm: ArrayLike,
    commands: Sequence[FingerCommand],
    friction: float,
    mass: float | None = None,
    gravity: ArrayLike | None = None,
    joints: Mapping[str, ArrayLike] | None = None,
    options: SimulationOptions | None = None,
) -> SimulationResult:
    """Execute the hand packets ``commands`` (palm frame) with the palm at ``T_world_palm``
    on the object ``surface``; ``joints`` (the plan's, finger -> q) are kept by the fingers
    without a site (nominal joints when not given)."""
    o = options or SimulationOptions()
    m = DEFAULT_MASS if mass is None or mass <= 0 else float(mass)
    g = np.asarray(GRAVITY if gravity is None else gravity, float)
    t0 = time.perf_counter()
    base = dict(mass=m, friction=float(friction), timestep=o.timestep)
    if not commands:
        return SimulationResult("error", "no finger packets to execute", **base)  # type: ignore[arg-type]
    for c in commands:  # a contact no fingertip can reach: nothing to close on, no run
        f = hand.finger(c.name)
        far, reach = float(np.linalg.norm(c.contact)), f.chain.reach + f.tip_radius
        if far > reach + o.preshape_clearance:
            why = (
                f"the {c.name} contact is {far:.3g} m from the palm, beyond its finger's "
                f"reach ({reach:.3g} m): the plan cannot be executed"
            )
            return SimulationResult("error", why, **base)  # type: ignore[arg-type]
    try:
        plans = [finger_plan(hand, c, o.preshape_clearance) for c in commands]
        tips = {f: hand.finger(f).spec.tip_frame for f in hand.finger_names}
        fj = {f: hand.finger(f).joint_names for f in hand.finger_names}
        scene = hand_scene(
            hand.urdf_xml,
            hand.spec.palm_frame,
            tips,
            fj,
            plans,
            surface,
            m,
            friction,
            g,
            o,
            _mesh_dir(hand),
        )
    except (SceneError, ValueError) as exc:
        return SimulationResult(
            "error",
            str(exc),
            wall_time=time.perf_counter() - t0,
            **base,  # type: ignore[arg-type]
        )
    used = {c.name for c in commands}
    given = joints or {}
    holds = {
        f: np.asarray(given[f], float) if f in given else hand.finger(f).nominal.copy()
        for f in hand.finger_names
        if f not in used
    }
    return run(scene, plans, np.asarray(T_world_palm, float), o, holds)


def _policy_stiffness(
    surface: Surface, point: Array, normal: Array, force: Array | None, radius: float
) -> tuple[float, float]:
    """(k_n, k_t) of the packets' policy for a free fingertip at world ``point``."""
    fn = 0.0 if force is None else abs(float(force @ normal))
    sp = surface.project(surface.to_object(point))
    return contact_stiffness(fn, contact_curvature(sp.shape_operator), radius)


def simulate_fingertips(
    surface: Surface,
    contacts: ArrayLike,
    normals: ArrayLike,
    forces: ArrayLike | None,
    friction: float,
    mass: float | None = None,
    gravity: ArrayLike | None = None,
    radius: float = POINT_TIP_RADIUS,
    k_normal: ArrayLike | None = None,
    k_tangent: ArrayLike | None = None,
    options: SimulationOptions | None = None,
) -> SimulationResult:
    """A grasp by free fingertip spheres (``radius`` [m], three slide joints each, world
    axes) at world ``contacts`` with outward unit ``normals``, each commanded its force
    (world [N], pressing into the object; None: stiffness only) through the packet's
    stiffness K = k_n n n' + k_t (I - n n') (``k_normal``, ``k_tangent``: one value or one
    per contact; None: the packets' policy, ``contact_stiffness`` from each commanded normal
    force and the surface's curvature there): the known-answer cases, and plans without a
    hand."""
    o = options or SimulationOptions()
    m = DEFAULT_MASS if mass is None or mass <= 0 else float(mass)
    g = np.asarray(GRAVITY if gravity is None else gravity, float)
    P = np.atleast_2d(np.asarray(contacts, float))
    N = np.atleast_2d(np.asarray(normals, float))
    N = N / np.linalg.norm(N, axis=1, keepdims=True)
    F = None if forces is None else np.atleast_2d(np.asarray(forces, float))
    plans, centres = [], {}
    policy = [
        _policy_stiffness(surface, c, n, None if F is None else F[i], radius)
        for i, (c, n) in enumerate(zip(P, N, strict=True))
    ]
    kn = np.broadcast_to(
        np.asarray(k_normal if k_normal is not None else [k[0] for k in policy], float), (len(P),)
    )
    kt = np.broadcast_to(
        np.asarray(k_tangent if k_tangent is not None else [k[1] for k in policy], float), (len(P),)
    )
    for i, (c, n) in enumerate(zip(P, N, strict=True)):
        K = stiffness(n, float(kn[i]), float(kt[i]))
        f = None if F is None else F[i]
        pre = c + o.preshape_clearance * n
        name = f"tip{i}"
        centres[name] = pre + radius * n
        x_cmd = c if f is None else c + np.linalg.solve(K, f)
        plans.append(FingerPlan(name, c, -radius * n, K, x_cmd, pre, np.zeros(3), np.zeros(3), f))
    try:
        scene = fingertip_scene(centres, radius, plans, surface, m, friction, g, o)
    except (SceneError, ValueError) as exc:
        return SimulationResult("error", str(exc), mass=m, friction=float(friction))
    return run(scene, plans, np.eye(4), o)
