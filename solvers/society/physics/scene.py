"""The scene: the hand's own URDF compiled by MuJoCo (its collision geometry; visuals
dropped), its root a mocap body placed at the hand pose, and the object as a free body; or,
for known-answer cases, free fingertip spheres (three slide joints each) around the object.

Every hand body is gravity compensated (MuJoCo's body ``gravcomp``), every hand joint has
damping and armature (below); the controller adds J^T K (x_cmd - x) on top.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from robot_models.arrays import Array, IntArray
from robot_models.surfaces.base import Surface
from solvers.society.physics.control import TIP_SITE, FingerPlan, add_actuators
from solvers.society.physics.objects import OBJECT_BODY, SceneError, add_object, quaternion_wxyz
from solvers.society.physics.types import SimulationOptions

JOINT_DAMPING = 0.02  # [N m s / rad] on every hand joint ([N s / m] on fingertip slides)
JOINT_ARMATURE = 1e-5  # [kg m^2] reflected rotor inertia, keeps light links stable
TIP_DAMPING = 4.0  # [N s / m] on fingertip slides: about critical for 400 N/m and 20 g
# Frictional to normal impedance of elliptic cones: 1 (the default) lets a held object creep
# under a steady tangential load; 10 is what MuJoCo advises for grasping.
IMPRATIO = 10.0
# A few noslip iterations remove the slow creep soft contacts allow below the friction
# limit (DexGraspBench uses 2), so an object slips only where friction is exceeded.
NOSLIP_ITERATIONS = 2


@dataclass
class FingerHandle:
    name: str
    site: int  # the fingertip-centre site
    dofs: IntArray  # qvel addresses of the finger's joints, in chain order
    qpos: IntArray  # qpos addresses, same order
    geoms: frozenset[int]  # every geom of the finger's bodies
    tip_geoms: frozenset[int]  # the last phalange's: from the last joint's body to the tip


@dataclass
class Scene:
    model: mujoco.MjModel
    data: mujoco.MjData
    fingers: dict[str, FingerHandle]
    object_body: int
    object_geoms: frozenset[int]
    hand_geoms: frozenset[int]
    mocap: int | None  # the hand root's mocap index; None: fingertips in the world
    T_root_palm: Array = field(default_factory=lambda: np.eye(4))
    weld: int = -1  # the equality holding the object until the squeeze is on
    mass: float = 0.0

    def set_palm_pose(self, T_world_palm: Array) -> None:
        """Place the hand root so that its palm frame is at ``T_world_palm``."""
        if self.mocap is None:
            return
        T = np.asarray(T_world_palm, float) @ np.linalg.inv(self.T_root_palm)
        self.data.mocap_pos[self.mocap] = T[:3, 3]
        self.data.mocap_quat[self.mocap] = quaternion_wxyz(T[:3, :3])


def _damp(joint: mujoco.MjsJoint, damping: float, armature: float) -> None:
    """Joint damping (a scalar before MuJoCo 4, a 3-vector of polynomial terms since) and
    armature; the URDF's own <dynamics> are replaced and dry friction dropped (the
    Allegro URDF's, 3-10 N m s/rad and 5-12 N m, would hold its fingers against any
    torque the packets command)."""
    if np.ndim(joint.damping) == 0:
        joint.damping = damping
    else:
        joint.damping = [damping, 0.0, 0.0]
    joint.armature = armature
    joint.frictionloss = 0.0


def _no_self_collision(spec: mujoco.MjSpec) -> None:
    """Hand geoms collide with the object only (contype 1, conaffinity 0; the object's are
    1 and 1): links of a URDF often overlap the palm by design."""
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = 1, 0


def _options(spec: mujoco.MjSpec, gravity: Array, options: SimulationOptions) -> None:
    spec.option.timestep = options.timestep
    spec.option.gravity = np.asarray(gravity, float)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    spec.option.iterations = options.solver_iterations
    spec.option.tolerance = 1e-10
    spec.option.impratio = IMPRATIO
    spec.option.noslip_iterations = NOSLIP_ITERATIONS


def _hold_object(spec: mujoco.MjSpec) -> None:
    """A weld of the object to the world at its initial pose, released at the squeeze."""
    spec.add_equality(
        name="object_hold",
        type=mujoco.mjtEq.mjEQ_WELD,
        objtype=mujoco.mjtObj.mjOBJ_BODY,
        name1="world",  # world first: the compiler's relative pose is then the object's
        name2=OBJECT_BODY,
        # anchor 0, relative pose all zeros: the compiler takes it from the initial pose
        data=np.array([0.0] * 10 + [1.0] + [0.0] * (mujoco.mjNEQDATA - 11)),
    )


def _finish(
    spec: mujoco.MjSpec, finger_joints: dict[str, tuple[str, ...]]
) -> tuple[mujoco.MjModel, dict[str, FingerHandle], frozenset[int], frozenset[int]]:
    model = spec.compile()
    fingers = {}
    owner: dict[int, str] = {}
    for name, joints in finger_joints.items():
        for jn in joints:
            owner[int(model.joint(jn).bodyid[0])] = name
    geoms_of: dict[str, set[int]] = {n: set() for n in finger_joints}
    hand: set[int] = set()
    obj = int(model.body(OBJECT_BODY).id)
    for g in range(model.ngeom):
        b = int(model.geom_bodyid[g])
        if b == obj or b == 0:
            continue
        hand.add(g)
        while b != 0 and b not in owner:
            b = int(model.body_parentid[b])
        if b in owner:
            geoms_of[owner[b]].add(g)
    for name, joints in finger_joints.items():
        ids = [int(model.joint(jn).id) for jn in joints]
        site = int(model.site(TIP_SITE.format(name)).id)
        last, b = int(model.jnt_bodyid[ids[-1]]), int(model.site_bodyid[site])
        phalange = {b}
        while b not in (last, 0):
            b = int(model.body_parentid[b])
            phalange.add(b)
        fingers[name] = FingerHandle(
            name,
            site,
            np.array([model.jnt_dofadr[j] for j in ids], dtype=np.int64),
            np.array([model.jnt_qposadr[j] for j in ids], dtype=np.int64),
            frozenset(geoms_of[name]),
            frozenset(g for g in geoms_of[name] if int(model.geom_bodyid[g]) in phalange),
        )
    objg = frozenset(g for g in range(model.ngeom) if model.geom_bodyid[g] == obj)
    if not hand:
        raise SceneError("the hand has no collision geometry: nothing can touch the object")
    return model, fingers, objg, frozenset(hand)


def _prepare_urdf(urdf_xml: str, mesh_dir: Path | None) -> str:
    """The URDF with a MuJoCo compiler block: keep fixed links (tip frames), drop visuals,
    balance inertias, look for meshes in ``mesh_dir``; collision meshes that are not there
    are removed (the hand keeps its primitives)."""
    xml = re.sub(r"<mujoco>.*?</mujoco>", "", urdf_xml, flags=re.S)

    def keep(m: re.Match[str]) -> str:
        name = Path(m.group(1).split("://")[-1]).name
        ok = mesh_dir is not None and (mesh_dir / name).is_file()
        return m.group(0) if ok else ""

    xml = re.sub(
        r"<collision>(?:(?!</collision>).)*?<mesh\s+filename=\"([^\"]+)\"(?:(?!</collision>).)*?"
        r"</collision>",
        keep,
        xml,
        flags=re.S,
    )
    meshdir = f' meshdir="{mesh_dir}"' if mesh_dir is not None else ""
    block = (
        '<mujoco><compiler fusestatic="false" discardvisual="true" balanceinertia="true"'
        f' strippath="true"{meshdir}/></mujoco>'
    )
    return re.sub(r"(<robot\b[^>]*>)", lambda m: m.group(1) + block, xml, count=1)


def hand_scene(
    urdf_xml: str,
    palm_frame: str,
    tips: dict[str, str],  # finger -> tip frame (a URDF link)
    finger_joints: dict[str, tuple[str, ...]],
    plans: list[FingerPlan],
    surface: Surface,
    mass: float,
    friction: float,
    gravity: Array,
    options: SimulationOptions,
    mesh_dir: Path | None = None,
) -> Scene:
    """The hand of ``urdf_xml`` (root on a mocap body) with the stiffness actuators of the
    ``plans``' fingers (the others keep their joints), and the object, compiled."""
    try:
        spec = mujoco.MjSpec.from_string(_prepare_urdf(urdf_xml, mesh_dir))
    except ValueError as exc:
        raise SceneError(f"MuJoCo cannot load the hand's URDF: {exc}") from exc
    root = spec.worldbody.first_body()
    if root is None:
        raise SceneError("the hand's URDF has no links")
    root.mocap = True
    for body in spec.bodies:
        if body.name != "world":
            body.gravcomp = 1.0
    for joint in spec.joints:
        _damp(joint, JOINT_DAMPING, JOINT_ARMATURE)
    _no_self_collision(spec)
    for name, tip in tips.items():
        body = spec.body(tip)
        if body is None:
            raise SceneError(f"the tip frame {tip!r} of finger {name!r} is no URDF link")
        body.add_site(name=TIP_SITE.format(name), size=[0.002, 0, 0])
    palm_body = spec.body(palm_frame)
    if palm_body is None:
        raise SceneError(f"the palm frame {palm_frame!r} is no URDF link")
    planned = {p.name for p in plans}
    idle = {f: j for f, j in finger_joints.items() if f not in planned}
    add_actuators(spec, palm_body, plans, idle, mass, options.damping_ratio)
    add_object(spec, surface, mass, friction)
    _hold_object(spec)
    _options(spec, gravity, options)
    try:
        model, handles, objg, handg = _finish(spec, finger_joints)
    except ValueError as exc:
        raise SceneError(f"MuJoCo cannot compile the scene: {exc}") from exc
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    palm = int(model.body(palm_frame).id)
    rootid = int(model.body(root.name).id)
    T_w_root, T_w_palm = np.eye(4), np.eye(4)
    T_w_root[:3, :3], T_w_root[:3, 3] = data.xmat[rootid].reshape(3, 3), data.xpos[rootid]
    T_w_palm[:3, :3], T_w_palm[:3, 3] = data.xmat[palm].reshape(3, 3), data.xpos[palm]
    scene = Scene(
        model,
        data,
        handles,
        int(model.body(OBJECT_BODY).id),
        objg,
        handg,
        int(model.body_mocapid[rootid]),
        np.linalg.inv(T_w_root) @ T_w_palm,
        int(model.equality("object_hold").id),
        mass,
    )
    return scene


def fingertip_scene(
    centres: dict[str, Array],  # world [m]
    radius: float,
    plans: list[FingerPlan],
    surface: Surface,
    mass: float,
    friction: float,
    gravity: Array,
    options: SimulationOptions,
    tip_mass: float = 0.02,
) -> Scene:
    """Free fingertip spheres (x, y, z slide joints, world axes) and the object."""
    spec = mujoco.MjSpec()
    for name, c in centres.items():
        body = spec.worldbody.add_body(name=f"{name}_tip", pos=np.asarray(c, float))
        body.gravcomp = 1.0
        for axis, a in zip("xyz", np.eye(3), strict=True):
            j = body.add_joint(name=f"{name}_{axis}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=a)
            _damp(j, TIP_DAMPING, 0.0)
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0], mass=tip_mass)
        body.add_site(name=TIP_SITE.format(name), size=[0.002, 0, 0])
    add_actuators(spec, spec.worldbody, plans, {}, mass, options.damping_ratio)
    add_object(spec, surface, mass, friction)
    _hold_object(spec)
    _options(spec, gravity, options)
    joints = {n: tuple(f"{n}_{a}" for a in "xyz") for n in centres}
    model, handles, objg, handg = _finish(spec, joints)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return Scene(
        model,
        data,
        handles,
        int(model.body(OBJECT_BODY).id),
        objg,
        handg,
        None,
        np.eye(4),
        int(model.equality("object_hold").id),
        mass,
    )
