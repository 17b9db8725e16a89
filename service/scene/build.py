"""A plan's 3D scene (a trimesh Scene, written as binary glTF): the object, the hand's links
at the planned joints, the arm when the request names one, every contact with its force
arrow and friction cone, the paths of the hand frame and the sites; world frame, metres,
+z up. Node names: ``object``, ``hand`` > ``palm`` | ``<finger>`` > ``<finger>/<part>``,
``hand_frame``, ``arm`` > ``arm/<part>``, ``contacts`` > ``contact/<finger>`` >
``contact/<finger>/site|force|cone``, ``paths`` > ``path/hand_frame``,
``path/contact/<finger>``. The scene's extras (``scene.metadata``) say how the hand was
drawn and carry the trajectory for a viewer: per step, the world transform (row-major,
4 x 4) of every moving node (the hand frame, the hand's parts, the contact nodes); the
fingers of a step reach its sites by fingertip IK from the final joints."""

from __future__ import annotations

import contextlib
from typing import Any

import numpy as np
import trimesh

from robot_models.arm import Arm
from robot_models.arrays import Array
from robot_models.fingertip_ik import reach_points
from robot_models.hand import Hand
from robot_models.registry import load_arm, load_hand
from robot_models.spec import example_robot_data_dir, resolve_urdf_path
from schemas.plan import Plan, PlanRequest
from service.mappers.geometry import pose_out_to_matrix, pose_to_matrix, surface_of
from service.scene.robots import RobotGeometry, robot_geometry
from service.scene.shapes import (
    ARM,
    HAND,
    IDLE,
    SITE,
    arrow,
    frame_axes,
    friction_cone,
    object_mesh,
    painted,
    sphere,
    tube,
)

MAX_STEPS = 120  # trajectory steps kept for the viewer (evenly spaced, first and last kept)
DIGITS = 6  # decimals of the step transforms: 1 um
NO_GEOMETRY = "the hand's URDF has no geometry: fingertip spheres and link segments drawn"


def _folders(model: Hand | Arm) -> list[Any]:
    folders = [resolve_urdf_path(model.spec).parent]
    with contextlib.suppress(Exception):  # example-robot-data absent: bundled models only
        folders.append(example_robot_data_dir().parent.parent)  # package://example-robot-data
    return folders


def _hand_geometry(hand: Hand) -> RobotGeometry:
    tips = {n: (f.spec.tip_frame, f.tip_radius) for n, f in hand.fingers.items()}
    return robot_geometry(hand.model, hand.urdf_xml, _folders(hand), tips)


def _finger_of(hand: Hand) -> dict[int, str]:
    return {j.joint_id: n for n, f in hand.fingers.items() for j in f.chain.joints}


def _label(plan: Plan, k: int) -> str:
    return plan.contacts[k].finger or f"site{k}"


def _matrix(T: Array) -> list[float]:
    return [round(float(x), DIGITS) + 0.0 for x in np.asarray(T).reshape(-1)]


def _translation(p: Any) -> Array:
    T = np.eye(4)
    T[:3, 3] = np.asarray(p, float)
    return T


class _Builder:
    def __init__(self, req: PlanRequest, plan: Plan) -> None:
        self.req, self.plan = req, plan
        self.scene = trimesh.Scene(base_frame="world")
        self.size = surface_of(req.object).bounding_radius  # [m] scale of the markers

    def group(self, name: str, parent: str = "world") -> None:
        self.scene.graph.update(frame_from=parent, frame_to=name, matrix=np.eye(4))

    def add(self, name: str, mesh: trimesh.Trimesh | None, parent: str, T: Any = None) -> None:
        if mesh is not None:
            T = np.eye(4) if T is None else T
            self.scene.add_geometry(
                mesh, node_name=name, geom_name=name, parent_node_name=parent, transform=T
            )


def _hand(b: _Builder, hand: Hand) -> tuple[RobotGeometry, dict[str, Any]]:
    plan = b.plan
    geometry = _hand_geometry(hand)
    finger_of = _finger_of(hand)
    holding = {c.finger for c in plan.contacts}
    b.group("hand")
    b.group("palm", "hand")
    for name in hand.fingers:
        b.group(name, "hand")
    T_final = pose_out_to_matrix(plan.hand_pose) if plan.hand_pose else np.eye(4)
    poses = geometry.poses(hand.model, _final_q(hand, plan), T_final @ _T_palm_root(hand))
    for part, T in zip(geometry.parts, poses, strict=True):
        finger = finger_of.get(part.joint)
        colour = IDLE if finger is not None and finger not in holding else HAND
        parent = finger or "palm"
        b.add(f"{parent}/{part.name}", painted(part.mesh.copy(), colour), parent, T)
    b.scene.graph.update(frame_from="world", frame_to="hand_frame", matrix=T_final)
    for axis, mesh in frame_axes(0.3 * b.size).items():
        b.add(f"hand_frame/{axis}", mesh, "hand_frame")
    info = {"hand": hand.name, "hand_geometry": geometry.source}
    if geometry.source == "none":
        info["note"] = NO_GEOMETRY
    return geometry, info


def _T_palm_root(hand: Hand) -> Array:
    """T_palm_root: the palm frame is fixed to the root, so any configuration gives it."""
    import pinocchio as pin

    data = hand.model.createData()
    pin.framesForwardKinematics(hand.model, data, hand.q_nominal)
    return np.linalg.inv(np.asarray(data.oMf[hand.palm_frame_id].homogeneous))


def _final_q(hand: Hand, plan: Plan) -> Array:
    return hand.configuration({k: v for fo in plan.fingers for k, v in fo.joints.items()})


def _arm(b: _Builder, arm: Arm, T_world_palm: Array) -> dict[str, Any]:
    """The arm at the IK of the final hand pose, on its mounting (the request's frames:
    its base in the world, the hand on its flange; defaults otherwise)."""
    import pinocchio as pin

    from service.mappers.grasp import mounting_of
    from solvers.society.commands import mounted_arm_command

    mounting = mounting_of(getattr(b.req, "frames", None))  # frames: requests since issue 17
    ac = mounted_arm_command(arm, T_world_palm, mounting)
    q = arm.q_full_nominal.copy()
    q[arm.chain.q_indices] = [ac.joints[n] for n in arm.joint_names]
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, q)
    base = arm.model.getFrameId(arm.spec.base_frame)
    T_world_root = mounting.T_world_base @ np.linalg.inv(np.asarray(data.oMf[base].homogeneous))
    geometry = robot_geometry(arm.model, arm.urdf_xml, _folders(arm), {})
    b.group("arm")
    for part, T in zip(geometry.parts, geometry.poses(arm.model, q, T_world_root), strict=True):
        b.add(f"arm/{part.name}", painted(part.mesh.copy(), ARM), "arm", T)
    return {"arm": arm.name, "arm_geometry": geometry.source, "arm_reachable": ac.reachable}


def _contacts(b: _Builder) -> None:
    plan, size = b.plan, b.size
    forces = [np.array(c.force, float) for c in plan.contacts if None not in c.force]
    largest = max((float(np.linalg.norm(f)) for f in forces), default=0.0)
    b.group("contacts")
    for k, c in enumerate(plan.contacts):
        node = f"contact/{_label(plan, k)}"
        b.group(node, "contacts")
        b.scene.graph.update(frame_from="contacts", frame_to=node, matrix=_translation(c.position))
        b.add(f"{node}/site", sphere(np.zeros(3), 0.04 * size, SITE), node)
        n = np.asarray(c.normal, float)
        if b.req.friction > 0:
            cone = friction_cone(np.zeros(3), n, b.req.friction, 0.25 * size)
            b.add(f"{node}/cone", cone, node)
        if None not in c.force and largest > 0:
            f = np.array(c.force, float)
            if np.linalg.norm(f) > 1e-9 * largest:  # the force on the object ends at the site
                tail = -0.6 * size * f / largest
                b.add(f"{node}/force", arrow(tail, np.zeros(3), 0.015 * size), node)


def _paths(b: _Builder) -> None:
    steps = b.plan.trajectory
    b.group("paths")
    hand = [s.hand_pose.position for s in steps if s.hand_pose is not None]
    if len(hand) > 1:
        b.add("path/hand_frame", tube(hand, 0.006 * b.size), "paths")
    for k in range(len(b.plan.contacts)):
        sites = [s.contacts[k] for s in steps if k < len(s.contacts)]
        if len(sites) > 1:
            path = tube(sites, 0.008 * b.size, SITE)
            b.add(f"path/contact/{_label(b.plan, k)}", path, "paths")


def kept_steps(n: int) -> list[int]:
    """At most MAX_STEPS indices of n steps, evenly spaced, the first and the last kept."""
    return sorted({round(float(x)) for x in np.linspace(0, n - 1, min(n, MAX_STEPS))}) if n else []


def _steps(b: _Builder, hand: Hand | None, geometry: RobotGeometry | None) -> list[Any]:
    """Per kept step: its numbers and the world transforms of the moving nodes."""
    plan = b.plan
    idx = kept_steps(len(plan.trajectory))
    steps = [plan.trajectory[i] for i in idx]
    qs: list[Array] = []
    if hand is not None and geometry is not None and plan.hand_pose is not None:
        qs = _step_configurations(b, hand, idx)
    out = []
    T_palm_root = _T_palm_root(hand) if hand is not None else np.eye(4)
    finger_of = _finger_of(hand) if hand is not None else {}
    for s_i, (i, s) in enumerate(zip(idx, steps, strict=True)):
        nodes: dict[str, list[float]] = {}
        for k, p in enumerate(s.contacts[: len(plan.contacts)]):
            nodes[f"contact/{_label(plan, k)}"] = _matrix(_translation(p))
        if qs and s.hand_pose is not None and hand is not None and geometry is not None:
            T = pose_out_to_matrix(s.hand_pose)
            nodes["hand_frame"] = _matrix(T)
            poses = geometry.poses(hand.model, qs[s_i], T @ T_palm_root)
            for part, P in zip(geometry.parts, poses, strict=True):
                nodes[f"{finger_of.get(part.joint, 'palm')}/{part.name}"] = _matrix(P)
        e = s.task_error
        out.append(
            {"iteration": s.iteration, "agent": s.agent, "task_error": e, "step": i, "nodes": nodes}
        )
    return out


def _step_configurations(b: _Builder, hand: Hand, idx: list[int]) -> list[Array]:
    """The hand's q at each kept step: each holding finger's tip centre on its site (offset
    by the tip radius along the outward normal) by fingertip IK from the final joints; the
    last step is the plan's own joints."""
    plan = b.plan
    if not idx:  # no steps (a plan unreachable from its start): no configurations
        return []
    surface = surface_of(b.req.object)
    R = pose_to_matrix(b.req.object.pose)[:3, :3]
    q_final = _final_q(hand, plan)
    Q = np.repeat(q_final[None, :], len(idx), axis=0)
    T_steps = [pose_out_to_matrix(plan.trajectory[i].hand_pose or plan.hand_pose) for i in idx]  # type: ignore[arg-type]
    for k, c in enumerate(plan.contacts):
        if c.finger is None or c.finger not in hand.fingers:
            continue
        f = hand.fingers[c.finger]
        X = []
        for i, T in zip(idx, T_steps, strict=True):
            p = np.asarray(plan.trajectory[i].contacts[k], float)
            n = R @ surface.project_world(p).normal
            x = p + f.tip_radius * n
            X.append((np.linalg.inv(T) @ np.append(x, 1.0))[:3])
        qi = f.chain.q_indices
        Q[:, qi] = reach_points(f, Q[:, qi].copy(), np.array(X), iterations=40, tol=1e-5)
    Q[-1] = q_final
    return list(Q)


def scene_of(
    req: PlanRequest, plan: Plan, hand: Hand | None = None, arm: Arm | None = None
) -> trimesh.Scene:
    """The plan's scene; ``hand`` and ``arm`` default to the request's (loaded by name)."""
    b = _Builder(req, plan)
    b.add("object", object_mesh(req.object), "world")
    info: dict[str, Any] = {"units": "m", "frame": "world", "up": [0, 0, 1], "plan": plan.id}
    geometry = None
    if plan.hand_pose is not None and (hand is not None or plan.hand is not None):
        hand = hand or load_hand(plan.hand)  # type: ignore[arg-type]
        geometry, more = _hand(b, hand)
        info.update(more)
        if arm is None and req.arm is not None:
            arm = load_arm(req.arm)
        if arm is not None and plan.hand_pose is not None:
            info.update(_arm(b, arm, pose_out_to_matrix(plan.hand_pose)))
    else:
        hand = None
    _contacts(b)
    _paths(b)
    info["steps"] = _steps(b, hand, geometry)
    b.scene.metadata.update(info)
    return b.scene


def scene_glb(req: PlanRequest, plan: Plan, hand: Hand | None = None) -> bytes:
    """The plan's scene as binary glTF (``scene_of``)."""
    return bytes(scene_of(req, plan, hand).export(file_type="glb"))
