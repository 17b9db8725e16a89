"""The starts a hand plan is planned from (solvers/society/starts.py): the rolled hand poses
of the second round, and that round's effect on a heavy box the first round cannot hold
through the push."""

from __future__ import annotations

import numpy as np
import pytest

from schemas.plan import PlanRequest
from service.planning import plan_problem
from solvers.society import conditioning_agent, starts
from solvers.society.conditioning_agent import ConditioningAgent
from solvers.society.initial_state import auto_hand_pose, rolled_pose

# The grasp suite's utah_mit-3f-box-0 (benchmarks/grasps.py, seed 0): a rounded box of about
# 8 cm and 0.5 kg at mu 0.5, held by three fingers with 10 N each. From the automatic pose the
# thumb opposes the fingers across gravity: friction alone must carry m (g + a) = 9.9 N
# through the -z push, more than the fingers can press for at mu / 1.5.
HEAVY_BOX = {
    "object": {
        "type": "box",
        "pose": {
            "position": [0.5, -0.003, 0.3048],
            "quaternion": [0.0, 0.0, 0.9898415687603277, 0.1421747824126821],
        },
        "mass": 0.498,
        "half_extents": [0.0438, 0.0326, 0.0394],
        "edge_radius": 0.007,
    },
    "fingers": ["thumb", "index", "ring"],
    "task": {"stability": [1.0] * 6, "anticipated": [0.0] * 6},
    "friction": 0.5,
}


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
    monkeypatch.setattr(starts, "PUSH_STARTS_KEPT", 0)
    first = ConditioningAgent(_problem(workspace_cache)).run()
    assert first.evaluation.pushes and not first.evaluation.pushes_held
    monkeypatch.undo()
    own: list[conditioning_agent.GraspPlan] = []
    agent = ConditioningAgent(_problem(workspace_cache))
    plan_from = agent._plan_from

    def recorded(state, t0):
        own.append(plan_from(state, t0))
        return own[-1]

    monkeypatch.setattr(agent, "_plan_from", recorded)
    plan = agent.run()
    assert len(own) > starts.STARTS_KEPT  # the second round ran
    assert plan.status == "met" and plan.evaluation.pushes_held
    assert plan.evaluation.metrics.force_closure
    # The kept plan came from a rolled pose: the palm's y axis (across the fingers) is
    # turned off the object's z axis, where the automatic pose puts it.
    T = plan.state.T_world_palm
    assert T is not None and abs(float(T[:3, 1] @ np.array([0.0, 0.0, 1.0]))) < 0.5
