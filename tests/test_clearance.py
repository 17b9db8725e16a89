"""The hand's clearance (solvers.society.clearance) against a brute-force loop over every
collision geometry with coal: the bounding-sphere pruning of ``clearances``, ``minimum`` and
parking's trials change no distance."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest
import trimesh

from robot_models.surfaces import Cylinder, RoundedBox, Sphere
from robot_models.surfaces.mesh import MeshSurface
from solvers.society.clearance import hand_clearance
from solvers.society.collision_shapes import mesh_sign, object_shape
from solvers.society.state import GraspState, Site


def _brute_force(cl, state: GraspState) -> dict[str, float]:
    """Per group, the least coal distance over all its geometries (no pruning; a mesh's
    sign fixed as the clearance fixes it: a geometry wholly inside, no triangle touched)."""
    hand = cl.hand
    q = hand.q_nominal.copy()
    for finger, qf in state.joints.items():
        q[hand.finger(finger).chain.q_indices] = qf
    pin.updateGeometryPlacements(hand.model, cl.data, cl.geom, cl.gdata, q)
    T_root = state.T_world_palm @ cl._T_palm_root
    P = state.surface.pose
    shape = object_shape(state.surface)
    touching = {hand.finger(s.finger).chain.joints[-1].joint_id for s in state.sites}
    out: dict[str, float] = {}
    for k, obj in enumerate(cl.geom.geometryObjects):
        if obj.parentJoint in touching:
            continue
        M = T_root @ np.asarray(cl.gdata.oMg[k].homogeneous)
        res = coal.DistanceResult()
        d = coal.distance(
            obj.geometry,
            coal.Transform3s(M[:3, :3], M[:3, 3]),
            shape,
            coal.Transform3s(P[:3, :3], P[:3, 3]),
            coal.DistanceRequest(),
            res,
        )
        if d > 0 and isinstance(state.surface, MeshSurface):
            d = mesh_sign(state.surface, res, d)
        out[cl.groups[k]] = min(out.get(cl.groups[k], np.inf), d)
    return out


def _finger_minimum(cl, T, surface, name: str, q, floor: float = -np.inf) -> float:
    """One idle finger's least distance from its palm-frame placements, as parking tries
    it: exact, or, once one of its geometries is at or below ``floor``, that distance."""
    members, H = cl._placements(name, q)
    return cl._least_of(members, T @ H, surface, floor)


def _states(hand, surface, seed: int) -> list[GraspState]:
    """Hand poses about the object (palm 3-12 cm off its centre, facing it roughly), the
    fingers at random joints within their limits, some holding a site."""
    rng = np.random.default_rng(seed)
    out = []
    names = list(hand.fingers)
    for i in range(30):
        T = np.eye(4)
        axis = rng.normal(size=3)
        T[:3, :3] = pin.exp3(axis / np.linalg.norm(axis) * rng.uniform(0, np.pi))
        T[:3, 3] = surface.pose[:3, 3] + rng.normal(size=3) * 0.04
        joints = {
            n: f.lower + rng.uniform(size=f.chain.dof) * (f.upper - f.lower)
            for n, f in hand.fingers.items()
        }
        point = surface.project(np.array([0.0, 0.0, 1.0]))
        sites = tuple(Site(n, point, False) for n in names[: i % 3])
        out.append(GraspState(surface, sites, T, joints))
    return out


def _surfaces() -> list:
    T = np.eye(4)
    T[:3, 3] = [0.1, 0.0, 0.05]
    m = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    return [
        Sphere(0.04, T),
        Cylinder(0.03, 0.12, T),
        RoundedBox([0.04, 0.03, 0.05], 0.005, T),
        MeshSurface(m.vertices, m.faces, T),
    ]


@pytest.mark.parametrize("which", ["utah_mit", "allegro"])
def test_pruned_clearances_equal_the_brute_force(which: str, request) -> None:
    hand = request.getfixturevalue("utah" if which == "utah_mit" else "allegro")
    cl = hand_clearance(hand)
    near = 0
    for surface in _surfaces():
        for state in _states(hand, surface, 5):
            want = _brute_force(cl, state)
            got = cl.clearances(state)
            assert set(got) == set(want)
            for g, d in want.items():
                assert got[g] == pytest.approx(d, abs=1e-12)
            assert cl.minimum(state) == pytest.approx(min(want.values()), abs=1e-12)
            near += min(want.values()) < 0.01
            # an idle finger from its palm-frame placements, as parking tries it
            holding = {site.finger for site in state.sites}
            for name in hand.fingers:
                if name in holding or name not in want:
                    continue
                T, q, d = state.T_world_palm, state.joints[name], want[name]
                assert _finger_minimum(cl, T, surface, name, q) == pytest.approx(d, abs=1e-12)
                # with a floor: exact above it, at or below it once the least is
                low = _finger_minimum(cl, T, surface, name, q, d + 0.002)
                assert d - 1e-12 <= low <= d + 0.002
                assert _finger_minimum(cl, T, surface, name, q, d - 0.002) == pytest.approx(
                    d, abs=1e-12
                )
    assert near > 20  # states that test the near field, where pruning matters least


def _in_turn(cl, T, surface, name, candidates) -> tuple[int, float]:
    """Parking's choice tried candidate by candidate, the best so far as the floor."""
    best, best_c = 0, -np.inf
    for j, q in enumerate(candidates):
        c = _finger_minimum(cl, T, surface, name, q, best_c)
        if c > best_c:
            best, best_c = j, c
    return best, best_c


@pytest.mark.parametrize("which", ["utah_mit", "allegro"])
def test_farthest_is_the_trial_in_turn_and_the_brute_force(which: str, request) -> None:
    """``farthest`` (every candidate's spheres in one pass) chooses as the trials in turn do,
    bit for bit, and its distance is the brute force's least over the finger's geometry."""
    hand = request.getfixturevalue("utah" if which == "utah_mit" else "allegro")
    cl = hand_clearance(hand)
    rng = np.random.default_rng(11)
    chosen = set()
    for surface in _surfaces():
        for state in _states(hand, surface, 7)[:10]:
            for name, f in hand.fingers.items():
                # parking's own candidates (with a repeat: f.lower is among them twice when
                # the abduction's lower limit is its own) and random joint sets
                lo_first = f.lower.copy()
                candidates = [f.nominal, f.lower, f.upper, lo_first]
                candidates += [f.lower + rng.uniform(size=f.chain.dof) * (f.upper - f.lower)]
                got = cl.farthest(state.T_world_palm, surface, name, candidates)
                assert got == _in_turn(cl, state.T_world_palm, surface, name, candidates)
                q = candidates[got[0]]
                idle = GraspState(surface, (), state.T_world_palm, {name: q})
                assert got[1] == pytest.approx(_brute_force(cl, idle)[name], abs=1e-12)
                chosen.add(got[0])
    assert len(chosen) >= 3  # the choice is not always the first candidate
