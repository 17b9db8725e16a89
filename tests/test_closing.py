"""The closing search (solvers/society/closing.py): its sweeps, where they touch, and the
spread first joint that lets a finger whose nominal sweep misses the object touch it."""

from __future__ import annotations

from dataclasses import replace

import coal
import numpy as np
import pinocchio as pin
import pytest

from robot_models.surfaces import Sphere
from schemas.plan import PlanRequest
from service.planning import plan_problem
from solvers.society import closing
from solvers.society.clearance import hand_clearance
from solvers.society.conditioning_agent import ConditioningAgent
from solvers.society.initial_state import auto_hand_pose

# The grasp suite's allegro-4f-box-2 (benchmarks/grasps.py, seed 0): a rounded box about
# 8 cm across, beside which the Allegro's ring finger, abduction at nominal, closes on air.
BOX = {
    "hand": "allegro",
    "object": {
        "type": "box",
        "half_extents": [0.0379, 0.043, 0.0409],
        "edge_radius": 0.006,
        "pose": {"position": [0.5, 0.0, 0.3], "quaternion": [0.0, 0.0, 0.0, 1.0]},
        "mass": 0.391,
    },
    "fingers": ["thumb", "index", "middle", "ring"],
    "task": {"stability": [1.0] * 6, "anticipated": [0.0] * 6},
    "friction": 0.5,
}


def test_sweeps_hold_the_first_joint_at_nominal_then_at_its_quarter_points(allegro):
    for name in ("thumb", "ring"):
        f = allegro.finger(name)
        spread = np.linspace(f.lower[0], f.upper[0], closing.SPREADS)
        for sense, (start, end) in zip(
            closing.closing_sweeps(allegro, name),
            ((f.lower, f.upper), (f.upper, f.lower)),
            strict=True,
        ):
            firsts = [Q[0, 0] for Q, _, _ in sense]
            assert firsts[0] == pytest.approx(f.nominal[0])
            rest = np.array(firsts[1:])
            # every quarter point once (the one equal to nominal, if any, not repeated)
            assert all(np.min(np.abs(spread - a)) < 1e-12 for a in rest)
            assert len(set(np.round(firsts, 12))) == len(firsts)
            assert np.all(np.diff(np.abs(rest - f.nominal[0])) >= -1e-12)  # nearest first
            for Q, tips, R in sense:
                assert np.all(Q[:, 0] == Q[0, 0])  # the first joint held along the sweep
                assert Q[0, 1:] == pytest.approx(start[1:])
                assert Q[-1, 1:] == pytest.approx(end[1:])
                assert tips == pytest.approx(f.batch_tips(Q))  # palm-frame fingertip centres
                for k in (0, len(Q) // 2, len(Q) - 1):
                    assert R[k] == pytest.approx(f.tip_pose(Q[k])[:3, :3])
        # made once per hand and finger, shared read-only by every later search
        assert closing.closing_sweeps(allegro, name) is closing.closing_sweeps(allegro, name)
        Q, tips, R = closing.closing_sweeps(allegro, name)[0][0]
        assert not (Q.flags.writeable or tips.flags.writeable or R.flags.writeable)


def test_a_finger_whose_nominal_sweep_misses_touches_with_a_spread_first_joint(
    allegro, workspace_cache
):
    req = PlanRequest.model_validate(BOX)
    problem = plan_problem(req, *workspace_cache)
    T = auto_hand_pose(replace(problem, initial_depth=0.3))
    s, f = problem.surface, allegro.finger("ring")
    sweeps = closing.closing_sweeps(allegro, "ring")
    nominal_only = (sweeps[0][:1], sweeps[1][:1])
    assert closing.closing_touches(allegro, "ring", problem, T, nominal_only) == []
    touches = closing.closing_touches(allegro, "ring", problem, T, sweeps)
    assert touches
    R, p = T[:3, :3], T[:3, 3]
    for t in touches:
        assert t.q[0] != pytest.approx(f.nominal[0])
        assert f.lower[0] - 1e-12 <= t.q[0] <= f.upper[0] + 1e-12
        tip = s.pose[:3, :3].T @ (R @ f.fingertip(t.q) + p - s.pose[:3, 3])  # object frame
        # the fingertip sphere touches where the site is: its centre one radius off it
        assert float(s.signed_distances(tip[None])[0]) <= f.tip_radius + 1e-9
        assert np.linalg.norm(tip - t.point.position) <= f.tip_radius + 1e-6
        assert abs(float(s.signed_distances(t.point.position[None])[0])) < 1e-6


def test_the_allegro_closes_on_the_box(workspace_cache):
    req = PlanRequest.model_validate(BOX)
    problem = plan_problem(req, *workspace_cache)
    agent = ConditioningAgent(problem)
    assert agent.model.hand_sites is not None
    starts = closing.closing_starts(problem, agent.model.hand_sites, agent.clearance)
    assert starts  # with the first joint at nominal only, the ring finger found none
    plan = agent.run()
    assert plan.evaluation.metrics.force_closure
    assert plan.evaluation.metrics.epsilon > 0
    assert plan.status == "met"


def test_the_distal_link_beside_the_allegro_fingertip_is_measured(allegro):
    """The Allegro's distal box is 13.75 mm half-wide beside (its y) and 9.8 mm in front (its
    x) of a 12 mm fingertip sphere: a near-flat object 1 mm off the fingertip's side is
    0.75 mm into the box, and 1 mm off its pad is 3.2 mm clear of it."""
    cl = hand_clearance(allegro)
    f = allegro.finger("index")
    T = np.eye(4)  # the palm at the world origin
    tip_joint = f.chain.joints[-1].joint_id
    R_big = 0.5  # [m]: within 0.1 um of flat across the box
    far = Sphere(R_big, _at([10.0, 0.0, 0.0]))
    T_tip = f.tip_pose(f.nominal)
    assert cl.distal(T, far, "index", T_tip) > 1.0
    q_hand = allegro.q_nominal.copy()
    q_hand[f.chain.q_indices] = f.nominal
    pin.updateGeometryPlacements(allegro.model, cl.data, cl.geom, cl.gdata, q_hand)
    boxes = [
        k
        for k, o in enumerate(cl.geom.geometryObjects)
        if o.parentJoint == tip_joint and not isinstance(o.geometry, coal.Sphere)
    ]
    assert len(boxes) == 1
    M = T @ cl._T_palm_root @ np.asarray(cl.gdata.oMg[boxes[0]].homogeneous)
    tip = f.fingertip(f.nominal)
    for axis, expected in ((1, 0.012 + 0.001 - 0.01375), (0, 0.012 + 0.001 - 0.0098)):
        for sign in (1.0, -1.0):
            d = sign * M[:3, axis]
            obj = Sphere(R_big, _at(tip + (f.tip_radius + 0.001 + R_big) * d))
            assert obj.signed_distances(obj.to_object(tip)[None])[0] - f.tip_radius == (
                pytest.approx(0.001, abs=1e-9)
            )
            assert cl.distal(T, obj, "index", T_tip) == pytest.approx(expected, abs=2e-5)


def _at(p) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _many_finger_problem(n: int):
    """The synthetic hand of benchmarks/many_fingers.py (n/2 fingers opposed by n/2 thumbs)
    on its long cylinder, and the closing search's own poses."""
    from benchmarks.many_fingers import many_finger_hand, many_finger_problem

    hand = many_finger_hand(n)
    problem = many_finger_problem(hand)
    return hand, problem, closing.closing_poses(problem)


def _opposition(state) -> float:
    return float(np.linalg.norm(sum(s.point.normal for s in state.sites)))


def test_many_fingers_choose_in_one_array_pass_what_the_loop_chooses(monkeypatch):
    """Eight fingers (up to 2^8 combinations of their touches): the ranked pass that hands
    with more combinations than the loop allows use picks the same sites and joints as the
    exhaustive loop, at every closing pose of the automatic pose; coordinate descent, used
    beyond that, ends where no single finger's other touch lowers ||sum n_i||, never below
    the optimum."""
    hand, problem, poses = _many_finger_problem(8)
    clearance = hand_clearance(hand)
    sweeps = {n: closing.closing_sweeps(hand, n) for n in problem.fingers}
    compared = 0
    for T in poses:
        touches = [
            closing.closing_touches(hand, n, problem, T, sweeps[n], clearance)
            for n in problem.fingers
        ]
        if any(not t for t in touches) or np.prod([len(t) for t in touches]) < 2:
            continue
        monkeypatch.setattr(closing, "EXHAUSTIVE_COMBINATIONS", 10**9)
        loop = closing.closing_state(problem, hand, clearance, T, sweeps)
        monkeypatch.setattr(closing, "EXHAUSTIVE_COMBINATIONS", 0)
        ranked = closing.closing_state(problem, hand, clearance, T, sweeps)
        monkeypatch.setattr(closing, "RANKED_COMBINATIONS", 0)
        descent = closing.closing_state(problem, hand, clearance, T, sweeps)
        monkeypatch.setattr(closing, "RANKED_COMBINATIONS", 2**20)
        assert (loop is None) == (ranked is None)
        if loop is None or ranked is None:
            continue
        compared += 1
        for a, b in zip(loop.sites, ranked.sites, strict=True):
            assert a.finger == b.finger
            np.testing.assert_array_equal(a.point.position, b.point.position)
        for name in problem.fingers:
            np.testing.assert_array_equal(loop.joints[name], ranked.joints[name])
        if descent is not None:
            assert _opposition(descent) >= _opposition(loop) - 1e-12
            by = {n: t for n, t in zip(problem.fingers, touches, strict=True)}
            chosen = {s.finger: s.point.normal for s in descent.sites}
            total = sum(chosen.values())
            for name, ts in by.items():
                for t in ts:  # no single finger's other touch lowers the norm
                    other = total - chosen[name] + t.point.normal
                    assert np.linalg.norm(other) >= np.linalg.norm(total) - 1e-12
    assert compared >= 3
