"""The service's use cases (service/planning.py): packets computed from the domain plan."""

from __future__ import annotations

import dataclasses
import hashlib

import numpy as np
import pytest

from robot_models.errors import UnknownModelError
from robot_models.registry import load_hand
from schemas.analysis import AnalysisRequest, ContactSpec
from schemas.plan import PlanRequest
from service import planning
from service.errors import InvalidRequestError
from service.examples import examples_dir
from service.mappers.commands import hand_command_out, hand_commands_of, stored_hand_commands
from service.mappers.plan import plan_out
from solvers.society import conditioning_agent, plan_choice, starts
from solvers.society.commands import DEFAULT_MOUNT
from tests.helpers import record_plans


def request(name: str) -> PlanRequest:
    return PlanRequest.model_validate_json((examples_dir() / f"{name}.json").read_text())


@pytest.fixture(scope="module")
def thumb_index(workspace_cache):
    """The domain plan of the two-finger example, and its wire form."""
    cache, params = workspace_cache
    req = request("fig7_thumb_index")
    result = conditioning_agent.plan(planning.plan_problem(req, cache, params))
    pid = planning.plan_id(req.model_dump_json())
    return req, result, plan_out(pid, req, result)


def test_plan_id_hashes_the_request_json() -> None:
    """The id is the first 16 hex digits of the SHA-256 of the request's JSON."""
    text = request("fig4_two_sites").model_dump_json()
    assert planning.plan_id(text) == hashlib.sha256(text.encode()).hexdigest()[:16]


def test_hand_packets_from_the_domain_plan_equal_those_rebuilt_from_its_wire_form(
    thumb_index,
) -> None:
    """The packets computed at plan time from contact reports and joints are, number for
    number, those an older plan gets rebuilt from its served JSON, but for the tangential
    stiffness: the wire form has no curvature, so the rebuilt packet keeps the 100 N/m floor
    (and its x_cmd follows its own K)."""
    req, result, wire = thumb_index
    hand = load_hand(req.hand)
    fingers = planning.finger_commands(hand, result)
    assert fingers is not None and [f.name for f in fingers] == ["thumb", "index"]
    fresh = hand_command_out(hand.name, fingers)
    legacy = planning.legacy_hand_commands(wire)
    assert legacy is not None
    for a, b in zip(fresh.fingers, legacy.fingers, strict=True):
        same = {"name", "contact", "phalange_orientation", "force", "joints"}
        assert a.model_dump(include=same) == b.model_dump(include=same)
    assert hand_commands_of(stored_hand_commands(fresh)) == fresh  # stored exactly
    assert hand_commands_of(stored_hand_commands(None)) is None


def test_packet_tangential_stiffness_follows_the_rolling_loss(thumb_index) -> None:
    """Each packet's K = k_n n n' + k_t (I - n n') with k_t = max(100, 2 f_n / (R + r)),
    R the cylinder's radius on its side (a plane on its caps: R = inf), r the fingertip
    radius, f_n the commanded normal force, k_n = max(400, k_t); K (x_cmd - contact) = f.
    Computed here from the request's cylinder, not from the surface's shape operator."""
    req, result, _ = thumb_index
    hand = load_hand(req.hand)
    fingers = planning.finger_commands(hand, result)
    assert fingers is not None
    obj = req.object
    centre = np.array(obj.pose.position)
    T = np.array(result.state.T_world_palm)
    for fc, c in zip(fingers, result.evaluation.contacts, strict=True):
        p = np.array(c.position) - centre  # the cylinder's axis is the world z (identity pose)
        on_side = abs(np.hypot(p[0], p[1]) - obj.radius) < 1e-6
        r = hand.finger(fc.name).tip_radius
        n = T[:3, :3].T @ np.array(c.normal)
        assert fc.force is not None
        fn = abs(float(fc.force @ n))
        loss = fn / (obj.radius + r) if on_side else 0.0
        k_t = max(300.0, 2.0 * loss)
        k_n = max(400.0, k_t)
        K = k_n * np.outer(n, n) + k_t * (np.eye(3) - np.outer(n, n))
        np.testing.assert_allclose(fc.stiffness, K, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(fc.stiffness @ (fc.x_cmd - fc.contact), fc.force, atol=1e-9)


def test_a_contact_without_grip_force_is_commanded_no_force(thumb_index) -> None:
    """A contact whose grip force does not exist (NaN) is commanded no force: the packet's
    force is None and x_cmd is the contact itself (no squeeze is invented)."""
    req, result, _ = thumb_index
    hand = load_hand(req.hand)
    ev = result.evaluation
    c0 = dataclasses.replace(ev.contacts[0], force=np.full(3, np.nan))
    nan_plan = dataclasses.replace(
        result, evaluation=dataclasses.replace(ev, contacts=(c0, *ev.contacts[1:]))
    )
    fingers = planning.finger_commands(hand, nan_plan)
    assert fingers is not None
    assert fingers[0].force is None
    np.testing.assert_array_equal(fingers[0].x_cmd, fingers[0].contact)
    assert fingers[1].force is not None  # the other finger keeps its force


def test_arm_packet_from_the_stored_hand_pose(thumb_index) -> None:
    """The arm's hand frame is the plan's hand pose (base at the world origin); the VAL II
    approach flange is the approach pose through the mount; an unknown arm is refused."""
    _, result, wire = thumb_index
    hand = planning.legacy_hand_commands(wire)
    p = planning.packets(wire, hand, "puma560")
    assert p.arm is not None and p.approach_flange is not None and p.commands.arm is not None
    assert p.commands.hand == hand and p.commands.plan_id == wire.id
    np.testing.assert_array_equal(p.arm.T_base_palm, result.state.T_world_palm)
    np.testing.assert_allclose(p.approach_flange @ DEFAULT_MOUNT, p.arm.T_base_approach, atol=1e-15)
    assert p.commands.arm.flange_pose.matrix == [float(x) for x in p.arm.T_base_flange.ravel()]
    with pytest.raises(UnknownModelError):
        planning.packets(wire, hand, "no_such_arm")


def test_no_hand_pose_no_packets(thumb_index) -> None:
    """Without a hand pose there is nothing to command (but the arm is still checked)."""
    _, _, wire = thumb_index
    bare = wire.model_copy(update={"hand_pose": None})
    assert planning.legacy_hand_commands(bare) is None
    p = planning.packets(bare, None, "ur5")
    assert p.commands.arm is None and p.commands.hand is None and p.arm is None
    with pytest.raises(UnknownModelError):
        planning.packets(bare, None, "no_such_arm")


def test_finger_contacts_without_a_hand_are_an_invalid_request() -> None:
    """A request that slipped past its schema (built unvalidated) is a typed error, not an
    assert."""
    good = AnalysisRequest.model_validate_json(
        (examples_dir() / "analysis_three_points.json").read_text()
    )
    bad = good.model_copy(update={"contacts": [ContactSpec.model_construct(finger="index")]})
    with pytest.raises(InvalidRequestError):
        planning.run_analysis(bad)


def test_the_kept_plan_reports_every_start_s_solves_and_time(workspace_cache, monkeypatch):
    """Three fingers on a rounded box at mu 0.3 (the grasp suite's utah_mit-3f-box-2): no
    start's plan holds, so all the kept starts are planned. Whichever plan is kept (here the
    first: the ranking is patched to keep it), its solve count and time are the whole run's,
    not those up to its own end."""
    req = PlanRequest.model_validate(
        {
            "hand": "utah_mit",
            "object": {
                "type": "box",
                "half_extents": [0.0425, 0.0409, 0.033],
                "edge_radius": 0.0054,
                "pose": {
                    "position": [0.5192, 0.0183, 0.286],
                    "quaternion": [0.0, 0.0, 0.9096368587585099, 0.4154043634676347],
                },
                "mass": 0.488,
            },
            "fingers": ["thumb", "index", "middle"],
            "task": {"stability": [1.0] * 6, "anticipated": [0.0] * 6},
            "friction": 0.3,
        }
    )
    problem = planning.plan_problem(req, *workspace_cache)
    agent = conditioning_agent.ConditioningAgent(problem)
    own = record_plans(agent, monkeypatch)
    monkeypatch.setattr(plan_choice, "quality", lambda p: -p.total_time_s)
    monkeypatch.setattr(starts, "PUSH_STARTS_MAX", 0)  # the first round only
    plan = agent.run()
    assert len(own) == conditioning_agent.STARTS_KEPT  # none ended the search
    assert plan.state is own[0].state  # the first plan kept
    assert plan.total_time_s >= max(p.total_time_s for p in own)
    assert plan.solves == agent.model.counter.solves > own[0].solves
    assert plan.solve_time_s == agent.model.counter.solve_time_s
