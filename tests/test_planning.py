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
from solvers.society import conditioning_agent
from solvers.society.commands import DEFAULT_MOUNT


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
    number, those an older plan gets rebuilt from its served JSON."""
    req, result, wire = thumb_index
    hand = load_hand(req.hand)
    fingers = planning.finger_commands(hand, result)
    assert fingers is not None and [f.name for f in fingers] == ["thumb", "index"]
    fresh = hand_command_out(hand.name, fingers)
    assert fresh == planning.legacy_hand_commands(wire)
    assert hand_commands_of(stored_hand_commands(fresh)) == fresh  # stored exactly
    assert hand_commands_of(stored_hand_commands(None)) is None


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
