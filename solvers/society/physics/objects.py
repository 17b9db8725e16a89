"""The object as a MuJoCo free body: one geom per analytic shape, at the surface's pose, with
the request's mass (inertia of the solid shape, uniform density) and friction.

Shapes: sphere, ellipsoid and cylinder are MuJoCo primitives (the cylinder's caps are flat,
as the planner's); the rounded box is the convex hull of eight corner spheres (a mesh, exact
up to the sampling of the corners), which MuJoCo collides as the convex set it is. A
triangle mesh (a surface with ``vertices`` and ``faces``) is one mesh geom per closed body
(``MeshSurface.body_faces``: a V-HACD file's convex pieces), each with its share of the mass
by volume, so the object collides as the union of its pieces, the shape the planner plans
on. MuJoCo collides each mesh geom as its convex hull: a single non-convex body is simulated
as its hull (decompose it first for more).
"""

from __future__ import annotations

import mujoco
import numpy as np

from robot_models.surfaces import Cylinder, Ellipsoid, RoundedBox, Sphere
from robot_models.surfaces.base import Surface
from solvers.errors import SolversError

OBJECT_BODY = "object"
OBJECT_GEOM = "object_geom"
# Contact parameters of every hand-object contact (the object's geom has priority, so its
# values are used): condim 4, sliding friction mu from the request (elliptic cones:
# scene.py) and a torsional friction of TORSIONAL [m] (a fingertip's contact patch: the
# spin torque it resists is TORSIONAL f_n; about (2/3) mu a for a patch of radius a, 2 mm
# for a = 6 mm at mu 0.5), as DexGraspBench simulates (condim 4). The planner's point contact
# ignores that torque, so it is a margin the plans do not count on. Without it a sphere
# held by three fingertips spins about a contact normal under a push (condim 3 lost 3 of
# the suite's 48 holds). solref a 5 ms time constant, critically damped, solimp MuJoCo's
# defaults.
CONDIM = 4
SOLREF = (0.005, 1.0)
SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)
TORSIONAL, ROLLING = 0.002, 0.0001  # [m]; ROLLING is unused by condim 4
# A mesh's closed bodies simulated at most (one geom each): V-HACD writes up to 64 by
# default; thousands of tiny ones would make the scene's compile and collisions the cost.
MAX_PIECES = 256


class SceneError(SolversError):
    """The scene cannot be built (an unknown shape, a hand without collision geometry)."""


def quaternion_wxyz(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).reshape(9))
    return q


def _rounded_box_vertices(e: np.ndarray, rho: float, n: int = 6) -> np.ndarray:
    """Points on the eight corner spheres (their hull is the rounded box, to sampling)."""
    inner = e - rho
    t = np.linspace(0.0, np.pi / 2, n)
    pts = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            for sz in (-1, 1):
                s = np.array([sx, sy, sz], float)
                for a in t:
                    for b in t:
                        d = np.array([np.cos(a) * np.cos(b), np.sin(a) * np.cos(b), np.sin(b)])
                        pts.append(s * (inner + rho * d))
    return np.unique(np.round(np.array(pts), 12), axis=0)


def add_object(spec: mujoco.MjSpec, surface: Surface, mass: float, friction: float) -> None:
    """The object body (free joint) with its geom, at ``surface.pose``."""
    if not (mass > 0 and np.isfinite(mass)):
        raise SceneError(f"the object's mass must be > 0, not {mass}")
    T = np.asarray(surface.pose, float)
    body = spec.worldbody.add_body(name=OBJECT_BODY, pos=T[:3, 3], quat=quaternion_wxyz(T[:3, :3]))
    body.add_freejoint(name="object_free")
    geom = body.add_geom(name=OBJECT_GEOM)
    if isinstance(surface, Sphere):
        geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
        geom.size = [surface.radius, 0, 0]
    elif isinstance(surface, Ellipsoid):
        geom.type = mujoco.mjtGeom.mjGEOM_ELLIPSOID
        geom.size = list(surface.semi_axes)
    elif isinstance(surface, Cylinder):
        geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER
        geom.size = [surface.radius, surface.height / 2, 0]
    elif isinstance(surface, RoundedBox):
        verts = _rounded_box_vertices(surface.half_extents, float(surface.edge_radius))
        spec.add_mesh(name="object_mesh", uservert=verts.reshape(-1).tolist())
        geom.type = mujoco.mjtGeom.mjGEOM_MESH
        geom.meshname = "object_mesh"
    elif hasattr(surface, "vertices") and hasattr(surface, "faces"):  # a triangle mesh
        pieces = mesh_pieces(surface)
        total = sum(volume for _, _, volume in pieces)
        for j, (V, F, volume) in enumerate(pieces):
            g = geom if j == 0 else body.add_geom(name=f"{OBJECT_GEOM}_{j}")
            spec.add_mesh(
                name=f"object_mesh_{j}",
                uservert=V.reshape(-1).tolist(),
                userface=F.reshape(-1).tolist(),
            )
            g.type = mujoco.mjtGeom.mjGEOM_MESH
            g.meshname = f"object_mesh_{j}"
            _object_contact(g, mass * volume / total, friction)
        return
    else:
        raise SceneError(f"no MuJoCo geometry for a {type(surface).__name__}")
    _object_contact(geom, mass, friction)


def mesh_pieces(surface: Surface) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """A triangle mesh's closed bodies (``body_faces``; the whole mesh when it has none), each
    as its own vertices, its faces into them and its volume [m^3] (divergence theorem)."""
    V = np.asarray(surface.vertices, dtype=np.float64)  # type: ignore[attr-defined]
    F = np.asarray(surface.faces, dtype=np.int64)  # type: ignore[attr-defined]
    bodies = getattr(surface, "body_faces", None) or [np.arange(len(F))]
    if len(bodies) > MAX_PIECES:
        raise SceneError(
            f"the mesh has {len(bodies)} closed bodies; the simulation takes at most "
            f"{MAX_PIECES} (merge or decompose it into fewer pieces)"
        )
    out = []
    for faces in bodies:
        used, local = np.unique(F[faces], return_inverse=True)
        Fb = local.reshape(-1, 3)
        Vb = V[used]
        a, b, c = Vb[Fb[:, 0]], Vb[Fb[:, 1]], Vb[Fb[:, 2]]
        volume = abs(float(np.einsum("ij,ij->", a, np.cross(b, c)))) / 6.0
        out.append((Vb, Fb, volume))
    if sum(v for _, _, v in out) <= 0:
        raise SceneError("the mesh encloses no volume")
    return out


def _object_contact(geom: mujoco.MjsGeom, mass: float, friction: float) -> None:
    """An object geom's mass and its contact with the fingers."""
    geom.mass = float(mass)
    geom.friction = [float(friction), TORSIONAL, ROLLING]
    geom.condim = CONDIM
    geom.priority = 1
    geom.solref = list(SOLREF)
    geom.solimp = list(SOLIMP)
    geom.rgba = [0.8, 0.6, 0.2, 1.0]
