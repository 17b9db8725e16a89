"""The hand kept clear of the object: distances between the hand's collision geometry
(Pinocchio's geometry model of the URDF) and the object, computed by coal.

Geometry is grouped by finger (bodies on the finger's chain) and ``palm`` (the rest). The
distal body of a finger that holds a contact (the links on its last joint: the fingertip
sphere and the distal phalanx) is where it is meant to touch, so it is left out of that
finger's clearance. A rounded box is checked as its enclosing box (conservative). A mesh
is its BVH (OBBRSS): a geometry that overlaps its triangles has a negative distance (the
depth against the triangle), and one wholly inside it (no triangle touched) its distance
to the surface negated.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import coal
import numpy as np
import pinocchio as pin

from robot_models.arrays import Array
from robot_models.hand import Hand
from robot_models.spec import ERD_PREFIX, example_robot_data_dir
from robot_models.surfaces import Surface
from robot_models.surfaces.mesh import MeshSurface
from robot_models.transforms import inverse
from solvers.errors import SubproblemError
from solvers.society.collision_shapes import bounding_sphere, mesh_sign, object_shape
from solvers.society.state import GraspState

# a surface, its coal shape and pose, its bounding sphere's world centre and radius [m]
_ObjectModel = tuple[Surface, coal.CollisionGeometry, coal.Transform3s, Array, float]

PLACEMENTS_KEPT = 1024  # (finger, joints) placements kept for ``farthest``
DISTAL_TOLERANCE = 0.0005  # [m] how much nearer than the fingertip a distal link may be


def _held(state: GraspState) -> tuple[Array, Surface, Mapping[str, Array], set[str]]:
    """A state's hand pose, object, joints and the fingers holding its sites."""
    if state.T_world_palm is None:
        raise SubproblemError("clearance needs the hand pose")
    return state.T_world_palm, state.surface, state.joints, {s.finger for s in state.sites}


class HandClearance:
    def __init__(self, hand: Hand) -> None:
        self.hand = hand
        dirs = []
        if hand.spec.urdf.startswith(ERD_PREFIX):
            dirs = [str(example_robot_data_dir().parent.parent)]
        self.geom = pin.buildGeomFromUrdfString(
            hand.model, hand.urdf_xml, pin.GeometryType.COLLISION, package_dirs=dirs
        )
        self.gdata = self.geom.createData()
        self.data = hand.model.createData()
        pin.framesForwardKinematics(hand.model, self.data, hand.q_nominal)
        T_root_palm = np.asarray(self.data.oMf[hand.palm_frame_id].homogeneous)
        self._T_palm_root = inverse(T_root_palm)
        joint_group = {}
        self._tip_joint = {}
        for name, f in hand.fingers.items():
            for j in f.chain.joints:
                joint_group[j.joint_id] = name
            self._tip_joint[name] = f.chain.joints[-1].joint_id
        self.groups = [joint_group.get(o.parentJoint, "palm") for o in self.geom.geometryObjects]
        # Per finger whose fingertip is a collision sphere, the rest of its distal body and
        # each geometry's placement in the fingertip frame (a finger whose fingertip is a mesh
        # has none: its fingertip is not told from its link).
        pin.updateGeometryPlacements(hand.model, self.data, self.geom, self.gdata, hand.q_nominal)
        self._distal: dict[str, list[tuple[int, Array]]] = {}
        objects = list(self.geom.geometryObjects)
        for name, tip in self._tip_joint.items():
            on_tip = [k for k, o in enumerate(objects) if o.parentJoint == tip]
            if not any(isinstance(objects[k].geometry, coal.Sphere) for k in on_tip):
                continue
            T_root_tip = np.asarray(self.data.oMf[hand.finger(name).chain.tip_frame_id].homogeneous)
            self._distal[name] = [
                (k, inverse(T_root_tip) @ np.asarray(self.gdata.oMg[k].homogeneous))
                for k in on_tip
                if not isinstance(objects[k].geometry, coal.Sphere)
            ]
        self._req = coal.DistanceRequest()
        self._res = coal.DistanceResult()
        # Copies made once: the geometry objects (pinocchio's list is rebuilt on each access),
        # each geometry's bounding sphere in its own frame, each group's geometries and each
        # finger's joint indices.
        self._geometries = [o.geometry for o in objects]
        self._parents = [o.parentJoint for o in objects]
        bounds = [bounding_sphere(g) for g in self._geometries]
        self._centres = np.array([c for c, _ in bounds]).reshape(-1, 3)
        self._radii = np.array([r for _, r in bounds])
        self._members: dict[str, list[int]] = {}
        for k, g in enumerate(self.groups):
            self._members.setdefault(g, []).append(k)
        self._q_index = {name: f.chain.q_indices for name, f in hand.fingers.items()}
        self._object: _ObjectModel | None = None  # the last surface's (``_object_model``)
        # per (finger, joints): its geometries and their palm-frame placements
        self._finger_placements: dict[tuple[str, bytes], tuple[list[int], Array]] = {}

    def clearances(self, state: GraspState) -> dict[str, float]:
        """Per group, the least distance [m] from its geometry to the object (< 0: inside)."""
        groups = list(self._members)
        least = self._least(*_held(state), groups, per_group=True)
        return {g: d for g, d in zip(groups, least, strict=True) if np.isfinite(d)}

    def minimum(self, state: GraspState) -> float:
        """The least distance [m] of the hand's geometry to the object (inf: none counts)."""
        return self.minimum_at(*_held(state))

    def minimum_at(
        self, T_world_palm: Array, surface: Surface, joints: Mapping[str, Array], holding: set[str]
    ) -> float:
        """``minimum`` of the hand at ``T_world_palm`` and ``joints``, the fingers ``holding``
        holding sites (their distal bodies left out): no state (nor its sites) needed."""
        return self._least(T_world_palm, surface, joints, holding, list(self._members), False)[0]

    def _least(
        self,
        T_world_palm: Array,
        surface: Surface,
        joints: Mapping[str, Array],
        holding: set[str],
        groups: list[str],
        per_group: bool,
    ) -> list[float]:
        """The least distance per group (``per_group``) or over all of ``groups`` (a list of
        one). Exact: a geometry is skipped only when its bounding sphere is farther from the
        object's than the least distance found so far (its distance cannot be lower)."""
        hand = self.hand
        q = hand.q_nominal.copy()
        for finger, qf in joints.items():
            q[self._q_index[finger]] = qf
        pin.updateGeometryPlacements(hand.model, self.data, self.geom, self.gdata, q)
        T_world_root = T_world_palm @ self._T_palm_root
        touching = {self._tip_joint[f] for f in holding}
        placements = self.gdata.oMg
        lists = [self._members.get(g, []) for g in groups]
        if not per_group:
            lists = [[k for members in lists for k in members]]
        out = []
        for members in lists:
            ks = [k for k in members if self._parents[k] not in touching]
            M = T_world_root @ np.array([placements[k].homogeneous for k in ks]).reshape(-1, 4, 4)
            out.append(self._least_of(ks, M, surface, -np.inf))
        return out

    def farthest(
        self, T_world_palm: Array, surface: Surface, finger: str, candidates: Sequence[Array]
    ) -> tuple[int, float]:
        """Which of ``candidates`` (joint sets of ``finger``, holding no site) keeps it
        farthest from the object, the first of equals, and its least distance [m]: the
        choice of trying them in turn (each trial stops at its first geometry at or below
        the best so far, so it is exact where it could win), bit for bit, with every
        candidate's bounding spheres placed in one array pass instead of one per trial. The
        placements at each joint set are found once (parking tries the same few at every
        hand pose), so the call needs no kinematics."""
        if not candidates:
            raise SubproblemError("no joint sets to choose from")
        placed = [self._placements(finger, q) for q in candidates]
        ks = placed[0][0]
        if not ks:
            return 0, np.inf
        _, shape, T_obj, centre, radius = self._object_model(surface)
        M = T_world_palm @ np.stack([H for _, H in placed])  # (candidates, k, 4, 4)
        gaps = M[:, :, :3, :3] @ self._centres[ks][:, :, None]
        gaps = gaps[..., 0] + M[:, :, :3, 3] - centre
        b = np.sqrt(np.einsum("cij,cij->ci", gaps, gaps)) - self._radii[ks] - radius
        orders = np.argsort(b, axis=1, kind="stable").tolist()
        best, best_c = 0, -np.inf
        for j, (bounds, order) in enumerate(zip(b.tolist(), orders, strict=True)):
            least = np.inf
            for i in order:  # as ``_least_of`` with the floor best_c
                if bounds[i] >= least or least <= best_c:
                    break
                least = min(least, self._distance(ks[i], M[j, i], surface, shape, T_obj))
            if least > best_c:
                best, best_c = j, least
        return best, float(best_c)

    def _placements(self, finger: str, q: Array) -> tuple[list[int], Array]:
        """``finger``'s geometries and their palm-frame placements (k, 4, 4) at joints
        ``q``, found once per joint set."""
        key = (finger, np.asarray(q, float).tobytes())
        found = self._finger_placements.get(key)
        if found is None:
            if len(self._finger_placements) >= PLACEMENTS_KEPT:
                self._finger_placements.clear()
            hand = self.hand
            qq = hand.q_nominal.copy()
            qq[self._q_index[finger]] = q
            pin.updateGeometryPlacements(hand.model, self.data, self.geom, self.gdata, qq)
            ks = self._members.get(finger, [])
            placed = [self._T_palm_root @ np.asarray(self.gdata.oMg[k].homogeneous) for k in ks]
            found = self._finger_placements[key] = (ks, np.array(placed).reshape(-1, 4, 4))
        return found

    def _least_of(self, ks: list[int], M: Array, surface: Surface, floor: float) -> float:
        """The least distance of geometries ``ks`` at world poses ``M`` (k, 4, 4), nearest
        bounding sphere first, skipping those whose sphere is farther than the least found
        (and stopping at the first at or below ``floor``); inf for none."""
        if not ks:
            return np.inf
        _, shape, T_obj, centre, radius = self._object_model(surface)
        c, r = self._centres[ks], self._radii[ks]
        gaps = M[:, :3, :3] @ c[:, :, None]
        gaps = gaps[:, :, 0] + M[:, :3, 3] - centre
        b = np.sqrt(np.einsum("ij,ij->i", gaps, gaps)) - r - radius
        bounds, least = b.tolist(), np.inf
        for i in np.argsort(b, kind="stable").tolist():  # Python scalars: a short loop
            if bounds[i] >= least or least <= floor:
                break
            least = min(least, self._distance(ks[i], M[i], surface, shape, T_obj))
        return least

    def _object_model(self, surface: Surface) -> _ObjectModel:
        """The object's coal shape, its coal pose and its bounding sphere (world centre,
        radius), made once per surface."""
        found = self._object
        if found is None or found[0] is not surface:
            shape = object_shape(surface)
            P = surface.pose
            c, r = bounding_sphere(shape)
            T_obj = coal.Transform3s(P[:3, :3], P[:3, 3])
            found = self._object = (surface, shape, T_obj, P[:3, :3] @ c + P[:3, 3], r)
        return found

    def _distance(
        self,
        k: int,
        M: Array,
        surface: Surface,
        shape: coal.CollisionGeometry,
        T_obj: coal.Transform3s,
    ) -> float:
        """Geometry k at world pose M to the object (negative inside, a mesh's sign fixed)."""
        self._res.clear()
        d = coal.distance(
            self._geometries[k],
            coal.Transform3s(M[:3, :3], M[:3, 3]),
            shape,
            T_obj,
            self._req,
            self._res,
        )
        if d > 0 and isinstance(surface, MeshSurface):
            d = mesh_sign(surface, self._res, d)
        return float(d)

    def distal(
        self, T_world_palm: Array, surface: Surface, finger: str, T_palm_tip: Array
    ) -> float:
        """The least distance [m] from ``finger``'s distal body, its fingertip sphere left
        out, to the object, the fingertip frame at ``T_palm_tip`` (``Finger.tip_pose``); inf
        when the fingertip is no collision sphere (a mesh fingertip is not told from its
        link)."""
        geoms = self._distal.get(finger, [])
        if not geoms:
            return np.inf
        _, shape, T_obj, _, _ = self._object_model(surface)
        T_world_tip = T_world_palm @ T_palm_tip
        out = np.inf
        for k, T_tip_geom in geoms:
            out = min(out, self._distance(k, T_world_tip @ T_tip_geom, surface, shape, T_obj))
        return out

    def distal_first(
        self, state: GraspState, gaps: Mapping[str, float], tolerance: float = DISTAL_TOLERANCE
    ) -> tuple[str, ...]:
        """The fingers holding a site whose distal body (``distal``) is nearer the object
        than their fingertip sphere (``gaps``: finger -> its gap [m]) by more than
        ``tolerance`` [m]: closing the last millimetres onto the site, that link, not the
        fingertip, meets the object."""
        T = state.T_world_palm
        if T is None:
            return ()
        out = []
        for site in state.sites:
            T_palm_tip = self.hand.finger(site.finger).tip_pose(state.joints[site.finger])
            link = self.distal(T, state.surface, site.finger, T_palm_tip)
            if link < gaps[site.finger] - tolerance:
                out.append(site.finger)
        return tuple(out)


_CLEARANCE: dict[str, HandClearance] = {}


def hand_clearance(hand: Hand) -> HandClearance:
    """The hand's clearance model, built once per hand (URDF content and name) per process."""
    key = hand.digest + hand.name
    if key not in _CLEARANCE:
        _CLEARANCE[key] = HandClearance(hand)
    return _CLEARANCE[key]
