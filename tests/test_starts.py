"""The starts a hand plan is planned from (solvers/society/starts.py): the rolled hand poses
of the second round, and that round's effect on a heavy box the first round cannot hold
through the push."""

from __future__ import annotations

import numpy as np
import pytest

from schemas.plan import PlanRequest
from service.planning import plan_problem
from solvers.society import starts
from solvers.society.conditioning_agent import ConditioningAgent
from solvers.society.initial_state import auto_hand_pose, rolled_pose
from tests.helpers import record_plans


def _request(obj: dict, fingers: list[str], friction: float, hand: str | None = None) -> dict:
    """A plan request of the grasp suite's form: the stability task [1]*6. These tests check
    which starts the search plans, not how fast: the deadline is the schema's longest, so that
    a slow machine (CI's) does not end the search early."""
    task = {"stability": [1.0] * 6, "anticipated": [0.0] * 6}
    req = {"object": obj, "fingers": fingers, "task": task, "friction": friction}
    req["options"] = {"deadline_s": 600.0}
    return req if hand is None else {"hand": hand, **req}


# The grasp suite's utah_mit-3f-box-0 (benchmarks/grasps.py, seed 0): a rounded box of about
# 8 cm and 0.5 kg at mu 0.5, held by three fingers with 10 N each. From the automatic pose the
# thumb opposes the fingers across gravity: friction alone must carry m (g + a) = 9.9 N
# through the -z push, more than the fingers can press for at mu / 1.5.
HEAVY_BOX = _request(
    {
        "type": "box",
        "pose": {
            "position": [0.5, -0.003, 0.3048],
            "quaternion": [0.0, 0.0, 0.9898415687603277, 0.1421747824126821],
        },
        "mass": 0.498,
        "half_extents": [0.0438, 0.0326, 0.0394],
        "edge_radius": 0.007,
    },
    ["thumb", "index", "ring"],
    0.5,
)


# The grasp suite's allegro-3f-sphere-2: a 9 cm sphere of 0.48 kg at mu 0.3 in three fingers.
HEAVY_SPHERE = _request(
    {
        "type": "sphere",
        "pose": {
            "position": [0.4996, 0.0195, 0.2873],
            "quaternion": [0.0, 0.0, 0.8237762308513582, 0.5669150919532217],
        },
        "mass": 0.483,
        "radius": 0.045,
    },
    ["thumb", "middle", "ring"],
    0.3,
    hand="allegro",
)


def _problem(workspace_cache):
    return plan_problem(PlanRequest.model_validate(HEAVY_BOX), *workspace_cache)


def test_a_rolled_pose_turns_the_hand_about_the_approach_axis_through_the_centre(
    workspace_cache,
) -> None:
    """Rolled by a, the palm's approach axis (x) still points at the object's centre from
    the same distance; the palm's y axis is turned by a about it; a then -a is the pose."""
    problem = _problem(workspace_cache)
    T = auto_hand_pose(problem)
    centre = problem.surface.pose[:3, 3]
    for a in (np.pi / 2, -np.pi / 2, 0.3):
        R = rolled_pose(problem, T, a)
        np.testing.assert_allclose(R[:3, 0], T[:3, 0], atol=1e-12)  # the approach axis
        local = T[:3, :3].T @ (centre - T[:3, 3])
        np.testing.assert_allclose(R[:3, :3].T @ (centre - R[:3, 3]), local, atol=1e-12)
        cos = float(R[:3, 1] @ T[:3, 1])
        assert cos == pytest.approx(np.cos(a), abs=1e-12)
        np.testing.assert_allclose(rolled_pose(problem, R, -a), T, atol=1e-12)


def test_the_second_round_finds_a_grip_that_holds_through_the_push(
    workspace_cache, monkeypatch
) -> None:
    """The heavy box: no plan of the first round holds through the push; the second round
    (rolled poses, ranked by the push their grip holds) finds one that does, which is kept."""
    monkeypatch.setattr(starts, "PUSH_STARTS_MAX", 0)  # the first round only
    first = ConditioningAgent(_problem(workspace_cache)).run()
    assert first.evaluation.pushes and not first.evaluation.pushes_held
    monkeypatch.undo()
    agent = ConditioningAgent(_problem(workspace_cache))
    own = record_plans(agent, monkeypatch)
    plan = agent.run()
    assert len(own) > starts.STARTS_KEPT  # the second round ran
    assert plan.status == "met" and plan.evaluation.pushes_held
    assert plan.evaluation.metrics.force_closure
    # The kept plan came from a rolled pose: the palm's y axis (across the fingers) is
    # turned off the object's z axis, where the automatic pose puts it.
    T = plan.state.T_world_palm
    assert T is not None and abs(float(T[:3, 1] @ np.array([0.0, 0.0, 1.0]))) < 0.5


# The grasp suite's allegro-3f-ellipsoid-2: the Allegro's distal boxes (13.75 mm half-wide
# beside its 12 mm fingertip spheres) end nearer the ellipsoid than the fingertips in some
# starts' plans; in physics those boxes, not the fingertips, met the object.
ELLIPSOID = _request(
    {
        "type": "ellipsoid",
        "pose": {
            "position": [0.489, -0.0055, 0.2967],
            "quaternion": [0.0, 0.0, 0.8027659921854486, 0.5962941906395803],
        },
        "mass": 0.294,
        "semi_axes": [0.0284, 0.0372, 0.025],
    },
    ["thumb", "index", "middle"],
    0.3,
    hand="allegro",
)


def test_a_plan_held_by_a_distal_link_is_not_kept(workspace_cache, monkeypatch) -> None:
    """Some starts' plans end with a distal link nearer the object than its fingertip (the
    fingertip's gap measured independently, by ``HandPlacement.gap``); the search goes on
    past them, and the kept plan is held by the fingertips and holds through the pushes."""
    from solvers.society.evaluation import HandPlacement

    agent = ConditioningAgent(plan_problem(PlanRequest.model_validate(ELLIPSOID), *workspace_cache))
    own = record_plans(agent, monkeypatch)
    plan = agent.run()
    flagged = [p for p in own if p.distal_first]
    assert flagged, "no plan had a distal link first: nothing was checked"
    hand, clearance = agent.problem.hand, agent.clearance
    assert hand is not None and clearance is not None
    for p in flagged:
        st = p.state
        place = HandPlacement(hand, st.T_world_palm, st.joints)
        for finger in p.distal_first:
            T_tip = hand.finger(finger).tip_pose(st.joints[finger])
            link = clearance.distal(st.T_world_palm, st.surface, finger, T_tip)
            assert link < place.gap(st.surface, finger)
        assert "distal links" in p.message or p.status != "met"
    assert plan.status == "met" and not plan.distal_first
    assert plan.evaluation.pushes_held


def test_the_second_round_goes_on_until_a_plan_holds_through_the_push(
    workspace_cache, monkeypatch
) -> None:
    """The heavy sphere: no grip exists at any second-round start, so their ranking says
    nothing, and none of the first round's plans nor of the second round's first
    PUSH_STARTS_KEPT holds through the push. The search goes on (up to PUSH_STARTS_MAX
    starts) and stops at the first plan that does, which is kept."""
    from solvers.society import plan_choice

    problem = plan_problem(PlanRequest.model_validate(HEAVY_SPHERE), *workspace_cache)
    agent = ConditioningAgent(problem)
    own = record_plans(agent, monkeypatch)
    plan = agent.run()
    held = [plan_choice.held(p) for p in own]
    before = starts.STARTS_KEPT + starts.PUSH_STARTS_KEPT
    assert before < len(own) <= starts.STARTS_KEPT + starts.PUSH_STARTS_MAX
    assert held[-1] and not any(held[:-1])  # it stopped at the first that holds
    assert plan.status == "met" and plan.evaluation.pushes_held
    assert plan.evaluation.metrics.force_closure


@pytest.mark.parametrize("seed", range(20))
def test_the_lazy_push_order_is_the_stable_sort_and_sizes_only_what_it_needs(seed) -> None:
    """``by_push_held`` yields what a stable sort by the push held (most first) gives, cut to
    its first ``most``: on random values with ties, -1 (no grip) and whole pushes held. It
    sizes a state only when the order needs it: never one after the first ``most`` states
    that hold the whole push, and every one when fewer do."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 30))
    values = rng.choice([-1.0, 0.25, 0.5, 0.999 * rng.uniform(), starts.HELD_MOST], size=n)
    most = int(rng.integers(0, 14))
    asked: list[int] = []

    def held(i: int) -> float:
        asked.append(i)
        return float(values[i])

    got = list(starts.by_push_held(list(range(n)), held, most))
    expected = sorted(range(n), key=lambda i: -values[i])[:most]
    assert got == expected
    assert asked == list(range(len(asked)))  # in the states' order, each once
    whole = np.flatnonzero(values >= starts.HELD_MOST)
    if most == 0:
        assert asked == []
    elif len(whole) >= most:  # the first `most` whole pushes settle the order
        assert len(asked) == whole[most - 1] + 1
    else:
        assert len(asked) == n
