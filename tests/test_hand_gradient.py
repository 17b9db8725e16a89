"""The task error's analytic derivative with respect to the hand twist (the Hand
Prerogative's one-QP task step) against finite differences and against the paper's
virtual-displacement search; the conditioning step's linear model against the gains its moves
measure."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from robot_models.transforms import twist_exp
from schemas.plan import PlanRequest
from service.examples import examples_dir
from service.planning import plan_problem
from solvers.society.conditioning_agent import ConditioningAgent, plan
from solvers.society.hand_prerogative import HandPrerogative
from solvers.society.holding import HandSites
from solvers.society.initial_state import reach_initial_sites
from solvers.society.starts import ranked_starts
from solvers.society.state import GraspState
from solvers.subproblems.hand_gradient import twist_gradient
from solvers.subproblems.hand_step import (
    HandStep,
    conditioning_model,
    fingertip_motion,
    virtual_displacements,
)
from solvers.subproblems.ik import finger_ik
from solvers.subproblems.reach import FingerReach


def _agent(workspace_cache, capability: str = "ellipsoid") -> ConditioningAgent:
    """Fig. 7's problem; with the torque polytopes the task is 5x larger, so that they bind."""
    cache, params = workspace_cache
    doc = (examples_dir() / "fig7_four_fingers.json").read_text()
    req = PlanRequest.model_validate_json(doc)
    if capability == "torque":
        stability = [5 * x for x in req.task.stability]
        req = req.model_copy(update={"task": req.task.model_copy(update={"stability": stability})})
    req = req.model_copy(
        update={"options": req.options.model_copy(update={"capability": capability})}
    )
    return ConditioningAgent(plan_problem(req, cache, params))


def _sites(agent: ConditioningAgent) -> HandSites:
    sites = agent.model.hand_sites
    assert sites is not None
    return sites


def _start(agent: ConditioningAgent) -> GraspState:
    """The nearest-points start (the fingers solved onto their sites)."""
    state = reach_initial_sites(agent.problem, agent.model, agent.clearance)
    assert state is not None
    return state


def _followed(agent: ConditioningAgent, state: GraspState, xi: np.ndarray) -> GraspState:
    """The state after hand twist xi, every finger re-solved onto its site from its current
    joints by the IK to 1e-12 m (not the planner's seeded follow: an independent path)."""
    sites = _sites(agent)
    assert state.T_world_palm is not None
    T = state.T_world_palm @ twist_exp(xi)
    joints = dict(state.joints)
    for i, s in enumerate(state.sites):
        f = sites.hand.finger(s.finger)
        r = finger_ik(
            f,
            sites.tip_target(state, i, T),
            q0=state.joints[s.finger],
            condition=False,
            tol=1e-12,
            max_iterations=50,
        )
        assert r.converged
        joints[s.finger] = r.q
    return state.with_hand(T, joints)


@pytest.mark.slow
@pytest.mark.parametrize("capability", ["ellipsoid", "torque"])
def test_twist_gradient_matches_finite_differences(workspace_cache, capability: str) -> None:
    """d||E||/dxi from the capability duals equals the central difference of re-solved task
    errors (hand moved by +-h along each twist axis, the fingers re-solved onto the sites)."""
    agent = _agent(workspace_cache, capability)
    model = agent.model
    state = _start(agent)
    err = model.error(state)
    g = twist_gradient(err, _sites(agent).twist_derivative(state, model.contacts(state)))
    assert np.linalg.norm(g) > 1.0  # the capability sets bind: the hand matters
    fd = np.zeros(6)
    for j in range(6):
        h = 1e-5 if j < 3 else 1e-4
        xi = np.zeros(6)
        xi[j] = h
        up = model.error(_followed(agent, state, xi)).error
        down = model.error(_followed(agent, state, -xi)).error
        fd[j] = (up - down) / (2 * h)
    np.testing.assert_allclose(g, fd, rtol=1e-3, atol=1e-3 * float(np.linalg.norm(fd)))


@pytest.mark.slow
def test_the_gradient_ranks_the_papers_virtual_displacements(workspace_cache) -> None:
    """The paper's search tries +- each twist axis; to first order the change of each is
    g . xi, so the gradient names the displacement the search keeps and predicts its gain."""
    agent = _agent(workspace_cache)
    model = agent.model
    state = _start(agent)
    err = model.error(state)
    g = twist_gradient(err, _sites(agent).twist_derivative(state, model.contacts(state)))
    steps = virtual_displacements(2e-5, 2e-4)  # small: the error curves at 0.2 mm
    changes = np.array([model.error(_followed(agent, state, xi)).error - err.error for xi in steps])
    predicted = steps @ g
    assert int(np.argmin(changes)) == int(np.argmin(predicted))
    best = int(np.argmin(changes))
    assert changes[best] == pytest.approx(predicted[best], rel=0.1)


@pytest.mark.slow
def test_the_gradient_step_plans_as_well_as_the_papers_search(workspace_cache) -> None:
    """Fig. 7 planned by the one-QP gradient step and by the paper's virtual displacements:
    both meet the task in force closure, the gradient plan with far fewer solves."""
    agent = _agent(workspace_cache)
    plans = {
        m: plan(dataclasses.replace(agent.problem, hand_method=m, deadline_s=300.0))
        for m in ("gradient", "virtual")
    }
    for p in plans.values():
        assert p.status == "met" and p.metrics.force_closure and p.evaluation.holds
    assert plans["gradient"].solves < plans["virtual"].solves / 2
    assert plans["gradient"].error.error < 1.5 * plans["virtual"].error.error


@pytest.mark.slow
def test_the_conditioning_model_over_predicts_every_gain(workspace_cache) -> None:
    """The hand's conditioning step skips a move whose linear model -g.xi predicts less than
    half the least gain (``HandPrerogative.condition_step``): sound while the measured gain
    of sum_i log f_i never exceeds the prediction. Measured here on Fig. 7's starts (the
    nearest points and the closing search's), every trust region the step would try."""
    agent = _agent(workspace_cache)
    sites = _sites(agent)
    hand = HandPrerogative(agent.model, sites, agent._clear)
    states = [_start(agent)] + [s for _, s in ranked_starts(agent.problem, agent.model, None)]
    measured = 0
    for state in states:
        pts, vals, grads = hand._fields(state)
        before = hand.conditioning_score(state)
        reach = []
        for site, p in zip(state.sites, pts, strict=True):
            f = sites.hand.finger(site.finger)
            q = state.joints[site.finger]
            reach.append(FingerReach(f.jacobian(q), q, f.lower, f.upper, fingertip_motion(p)))
        qp = HandStep(tuple(r.dof for r in reach), agent.model.settings.qp_options)
        tv, tw = hand.trust_v, hand.trust_w
        while tv >= hand.min_trust_v:
            H, g = conditioning_model(pts, vals, grads, tv)
            res = qp.solve(H, g, reach, tv, tw)
            moved = hand._move(state, res.twist) if res.info.status.usable else None
            if moved is not None:
                gain = hand.conditioning_score(moved) - before
                assert gain <= -float(g @ res.twist) + 1e-9
                measured += 1
            tv, tw = tv / 2, tw / 2
    assert measured >= 15  # 21 moves on this problem
