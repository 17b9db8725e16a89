"""ROS-shaped grasp output (moveit_msgs/Grasp, trajectory_msgs/JointTrajectory), the request's
frames (arm base, hand mount, end-effector link, approach) and no arm commands without an
arm: the motion maths against FK and the URDF's own numbers, the API on a live server."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import httpx
import numpy as np
import pytest

from robot_models.registry import load_arm, load_hand
from robot_models.transforms import inverse, quaternion_to_matrix
from schemas.plan import Plan, PlanRequest
from service import planning
from service.examples import examples_dir
from service.mappers.geometry import surface_of
from solvers.society.commands import DEFAULT_MOUNT, arm_command
from solvers.society.grasp_motion import (
    ARM_SPEED,
    move_time,
    open_finger,
    straight_line,
    times_from_start,
)
from tests.server import Server

# moveit_msgs/Grasp and the messages inside it, field by field (ROS 2)
GRASP_FIELDS = {
    "id",
    "pre_grasp_posture",
    "grasp_posture",
    "grasp_pose",
    "grasp_quality",
    "pre_grasp_approach",
    "post_grasp_retreat",
    "post_place_retreat",
    "max_contact_force",
    "allowed_touch_objects",
}
TRAJECTORY_FIELDS = {"header", "joint_names", "points"}
POINT_FIELDS = {"positions", "velocities", "accelerations", "effort", "time_from_start"}
TRANSLATION_FIELDS = {"direction", "desired_distance", "min_distance"}


def urdf_velocity_limits(urdf_xml: str) -> dict[str, float]:
    """Each joint's <limit velocity> read from the URDF text itself (not through Pinocchio)."""
    out = {}
    for j in ET.fromstring(urdf_xml).iter("joint"):
        lim = j.find("limit")
        if lim is not None and lim.get("velocity") is not None:
            out[j.get("name", "")] = float(lim.get("velocity", "0"))
    return out


def seconds(d: dict) -> float:
    return d["sec"] + d["nanosec"] * 1e-9


def pose_matrix_of(msg: dict) -> np.ndarray:
    p, o = msg["position"], msg["orientation"]
    T = np.eye(4)
    T[:3, :3] = quaternion_to_matrix([o["x"], o["y"], o["z"], o["w"]])
    T[:3, 3] = [p["x"], p["y"], p["z"]]
    return T


# --- the motion maths ------------------------------------------------------------------------


def test_open_finger_moves_the_fingertip_out_along_the_normal(utah) -> None:
    """From mid-range joints the fingertip moves 2 cm along the given direction (FK), and the
    joints stay within their limits."""
    f = utah.finger("index")
    q = 0.5 * (f.lower + f.upper)
    n = np.array([0.0, 0.6, 0.8])
    qo = open_finger(f, q, n, 0.02)
    assert f.within_limits(qo)
    np.testing.assert_allclose(f.fingertip(qo) - f.fingertip(q), 0.02 * n, atol=1e-5)


def test_move_time_is_set_by_the_slowest_joint() -> None:
    """The least time at constant velocity: max |dq_i| / (speed v_i); that joint then moves
    at exactly speed * its limit, the others slower."""
    q0, q1, v = np.zeros(3), np.array([0.2, -0.6, 0.1]), np.array([2.0, 3.0, 0.5])
    t = move_time(q0, q1, v, 0.5)
    assert t == pytest.approx(0.6 / 1.5)
    assert np.all(np.abs(q1 - q0) / t <= 0.5 * v + 1e-12)
    times = times_from_start([q0, q1, q1], v, 0.5)
    assert times[0] == 0 and np.all(np.diff(times) > 0)  # a move of nothing takes a little


def test_straight_line_keeps_orientation_and_lies_on_the_segment() -> None:
    """exp/log interpolation of a pure translation: points on the segment, evenly spaced."""
    T0 = np.eye(4)
    T0[:3, :3] = quaternion_to_matrix([0.0, 0.0, np.sin(0.4), np.cos(0.4)])
    T1 = T0.copy()
    T1[:3, 3] = [0.1, -0.2, 0.3]
    poses = straight_line(T0, T1, 4)
    for k, T in enumerate(poses):
        np.testing.assert_allclose(T[:3, :3], T0[:3, :3], atol=1e-12)
        np.testing.assert_allclose(T[:3, 3], k / 4 * T1[:3, 3], atol=1e-12)


def test_default_approach_is_the_old_formula(puma) -> None:
    """Unset frames give exactly what the packets always gave: the palm backed off 5 cm
    along its -x axis, the default mount, the base at the world origin."""
    T = np.eye(4)
    T[:3, :3] = quaternion_to_matrix([0.0, np.sin(0.3), 0.0, np.cos(0.3)])
    T[:3, 3] = [0.45, 0.1, 0.35]
    ac = arm_command(puma, T)
    back = np.eye(4)
    back[0, 3] = -0.05
    np.testing.assert_array_equal(ac.T_base_approach, T @ back)
    np.testing.assert_array_equal(ac.T_base_flange, T @ inverse(DEFAULT_MOUNT))


def test_a_base_pose_moves_the_ik_target(puma) -> None:
    """With the base at B the arm aims at B^-1 T: the same joints as a base at the origin
    aiming at B^-1 T; a pose out of reach becomes reachable when the base moves to it."""
    T = np.eye(4)
    T[:3, :3] = quaternion_to_matrix([0.0, np.sin(0.3), 0.0, np.cos(0.3)])
    T[:3, 3] = [3.45, 2.1, 0.35]
    B = np.eye(4)
    B[:3, 3] = [3.0, 2.0, 0.0]
    assert not arm_command(puma, T).reachable
    moved = arm_command(puma, T, T_world_base=B)
    assert moved.reachable
    same = arm_command(puma, inverse(B) @ T)
    assert moved.joints == same.joints


# --- the API ---------------------------------------------------------------------------------


def body(name: str) -> dict:
    return json.loads((examples_dir() / f"{name}.json").read_text())


@pytest.fixture(scope="module")
def server(tmp_path_factory, workspace_cache):
    cache, params = workspace_cache
    s = Server(tmp_path_factory.mktemp("db") / "plans.sqlite3", cache, params.samples).start()
    yield s
    s.stop()


@pytest.fixture(scope="module")
def fig5(server):
    """The one-finger example: a hand pose, no arm."""
    r = httpx.post(server.url + "/v1/plans", json=body("fig5_index_isotropic"), timeout=180)
    assert r.status_code == 201, r.text
    return r.json()


def test_grasp_is_a_moveit_grasp_of_the_plan(server, fig5) -> None:
    """The message's fields are moveit_msgs/Grasp's; the grasp pose is the plan's hand pose in
    the world frame; the approach is 5 cm along the palm's +x, the retreat its reverse; the
    quality is the plan's epsilon."""
    r = httpx.get(f"{server.url}/v1/plans/{fig5['id']}/grasp", timeout=60)
    assert r.status_code == 200, r.text
    g = r.json()
    assert set(g) == GRASP_FIELDS and g["id"] == fig5["id"]
    for key in ("pre_grasp_posture", "grasp_posture"):
        assert set(g[key]) == TRAJECTORY_FIELDS and set(g[key]["points"][0]) == POINT_FIELDS
    for key in ("pre_grasp_approach", "post_grasp_retreat", "post_place_retreat"):
        assert set(g[key]) == TRANSLATION_FIELDS
    assert g["grasp_pose"]["header"]["frame_id"] == "world"
    np.testing.assert_allclose(
        pose_matrix_of(g["grasp_pose"]["pose"]),
        np.array(fig5["hand_pose"]["matrix"]).reshape(4, 4),
        atol=1e-12,
    )
    a, back = g["pre_grasp_approach"], g["post_grasp_retreat"]
    assert a["direction"]["header"]["frame_id"] == "palm"
    assert a["direction"]["vector"] == {"x": 1.0, "y": 0.0, "z": 0.0}
    assert back["direction"]["vector"] == {"x": -1.0, "y": -0.0, "z": -0.0}
    assert a["desired_distance"] == a["min_distance"] == back["desired_distance"] == 0.05
    assert g["grasp_quality"] == fig5["metrics"]["epsilon"]
    assert g["max_contact_force"] == 0.0  # one finger cannot hold it: no grip forces


def test_pre_grasp_posture_is_open_and_within_limits(server, fig5) -> None:
    """The open hand: every joint within its limits, each site finger's fingertip farther
    from the object than in the grasp; the grasp posture is the plan's joints; the time to
    move between them respects every joint's URDF velocity limit."""
    g = httpx.get(f"{server.url}/v1/plans/{fig5['id']}/grasp", timeout=60).json()
    hand = load_hand("utah_mit")
    names = g["grasp_posture"]["joint_names"]
    assert g["pre_grasp_posture"]["joint_names"] == names
    q_open = dict(zip(names, g["pre_grasp_posture"]["points"][0]["positions"], strict=True))
    q_grasp = dict(zip(names, g["grasp_posture"]["points"][0]["positions"], strict=True))
    planned = {j: v for f in fig5["fingers"] for j, v in f["joints"].items()}
    assert q_grasp == planned
    T = np.array(fig5["hand_pose"]["matrix"]).reshape(4, 4)
    surface = surface_of(PlanRequest.model_validate(body("fig5_index_isotropic")).object)
    for c in fig5["contacts"]:
        f = hand.finger(c["finger"])
        qo = np.array([q_open[j] for j in f.joint_names])
        qg = np.array([q_grasp[j] for j in f.joint_names])
        assert f.within_limits(qo)
        d_open = surface.signed_distance(surface.to_object(T[:3, :3] @ f.fingertip(qo) + T[:3, 3]))
        d_grasp = surface.signed_distance(surface.to_object(T[:3, :3] @ f.fingertip(qg) + T[:3, 3]))
        assert d_open > d_grasp + 0.01
    v = urdf_velocity_limits(hand.urdf_xml)
    t = seconds(g["pre_grasp_posture"]["points"][0]["time_from_start"])
    assert all(abs(q_open[j] - q_grasp[j]) / t <= v[j] for j in names)


def test_no_arm_no_arm_commands(server, fig5) -> None:
    """A plan whose request names no arm gets no arm packet, no VAL II program and no arm
    trajectory (409); the query may still ask for an arm."""
    loc = f"{server.url}/v1/plans/{fig5['id']}"
    cmd = httpx.get(loc + "/commands", timeout=60).json()
    assert cmd["arm"] is None and cmd["hand"] is not None
    for path, params in (("/commands", {"format": "val2"}), ("/arm_trajectory", {})):
        r = httpx.get(loc + path, params=params, timeout=60)
        assert r.status_code == 409 and r.headers["content-type"] == "application/problem+json"
    asked = httpx.get(loc + "/commands", params={"arm": "puma560"}, timeout=60).json()
    assert asked["arm"]["name"] == "puma560"


def test_arm_trajectory_follows_the_approach_within_velocity_limits(server, fig5) -> None:
    """The arm's trajectory starts at the packet's approach joints and ends at its grasp
    joints; its FK with the mount lies on the palm's straight approach; time_from_start
    increases and no joint exceeds 5 % of its URDF velocity limit between points."""
    loc = f"{server.url}/v1/plans/{fig5['id']}"
    r = httpx.get(loc + "/arm_trajectory", params={"arm": "puma560"}, timeout=60)
    assert r.status_code == 200, r.text
    traj = r.json()
    cmd = httpx.get(loc + "/commands", params={"arm": "puma560"}, timeout=60).json()["arm"]
    arm = load_arm("puma560")
    assert traj["header"]["frame_id"] == "base_link"
    assert traj["joint_names"] == list(arm.joint_names)
    Q = np.array([p["positions"] for p in traj["points"]])
    times = np.array([seconds(p["time_from_start"]) for p in traj["points"]])
    np.testing.assert_array_equal(Q[0], [cmd["approach_joints"][j] for j in arm.joint_names])
    np.testing.assert_array_equal(Q[-1], [cmd["joints"][j] for j in arm.joint_names])
    T_grasp = np.array(cmd["hand_pose"]["matrix"]).reshape(4, 4)
    start = T_grasp[:3, 3] - 0.05 * T_grasp[:3, 0]
    for q in Q:
        p = (arm.flange_pose(q) @ DEFAULT_MOUNT)[:3, 3]
        s = float(np.dot(p - start, T_grasp[:3, 0])) / 0.05
        assert -1e-6 <= s <= 1 + 1e-6
        np.testing.assert_allclose(p, start + s * 0.05 * T_grasp[:3, 0], atol=1e-6)
    assert times[0] == 0 and np.all(np.diff(times) > 0)
    v = np.array([urdf_velocity_limits(arm.urdf_xml)[j] for j in arm.joint_names])
    speeds = np.abs(np.diff(Q, axis=0)) / np.diff(times)[:, None]
    assert np.all(speeds <= ARM_SPEED * v * (1 + 1e-6))


def test_an_unset_frames_field_leaves_the_plan_id_as_it_was() -> None:
    """A request without ``frames`` serializes without it: its id is the hash of the same
    JSON as before the field existed."""
    req = PlanRequest.model_validate(body("fig5_index_isotropic"))
    assert "frames" not in json.loads(req.model_dump_json())


def test_an_approach_direction_is_normalized_without_overflow() -> None:
    """A direction of huge components (their squares overflow) is the same unit vector as
    its scaled-down copy; a zero one is refused; an ordinary one keeps its exact quotient."""
    from schemas.frames import Approach

    huge = Approach(direction=[1e308, 1e308, 0.0]).direction
    assert huge == pytest.approx(Approach(direction=[1.0, 1.0, 0.0]).direction, rel=1e-15)
    assert np.linalg.norm(huge) == pytest.approx(1.0, rel=1e-15)
    with pytest.raises(ValueError, match="zero vector"):
        Approach(direction=[0.0, 0.0, 0.0])
    assert Approach(direction=[3.0, 0.0, 4.0]).direction == [3.0 / 5.0, 0.0, 4.0 / 5.0]


@pytest.mark.slow
def test_the_arm_reach_uses_the_base_pose(fig5) -> None:
    """The plan's arm reach check aims at the hand pose in the base frame: the PUMA reaches
    the example's hand pose from the origin, not from 5 m away, and again when the hand
    pose is moved with the base."""
    plan = Plan.model_validate(fig5)
    doc = body("fig5_index_isotropic") | {"arm": "puma560"}
    assert planning.arm_reach(PlanRequest.model_validate(doc), plan).status == plan.status
    far = doc | {"frames": {"arm_base": {"position": [5.0, 0.0, 0.0]}}}
    out = planning.arm_reach(PlanRequest.model_validate(far), plan)
    assert out.status == "unreachable" and out.message.startswith("the arm puma560 cannot")
    T = np.array(fig5["hand_pose"]["matrix"]).reshape(4, 4)
    T[0, 3] += 5.0
    moved = plan.model_copy(
        update={
            "hand_pose": plan.hand_pose.model_copy(update={"matrix": [float(x) for x in T.ravel()]})
        }
    )  # type: ignore[union-attr]
    assert planning.arm_reach(PlanRequest.model_validate(far), moved).status == plan.status


@pytest.mark.slow
def test_frames_reach_the_grasp_and_the_plan(server) -> None:
    """The end-effector link set to the arm's flange: the grasp pose is the hand pose through
    the inverse mount and the approach direction, in the flange frame, is the tool axis z;
    the approach distance is the request's; a base far away makes the plan unreachable and
    its arm trajectory a 409."""
    doc = body("fig5_index_isotropic") | {
        "arm": "puma560",
        "frames": {
            "arm_base": {"position": [5.0, 0.0, 0.0]},
            "end_effector_link": "flange",
            "approach": {"distance": 0.08, "min_distance": 0.03},
        },
        "options": {"deadline_s": 120},  # on a loaded machine too
    }
    r = httpx.post(server.url + "/v1/plans", json=doc, timeout=180)
    assert r.status_code == 201, r.text
    plan = r.json()
    assert plan["status"] == "unreachable"
    g = httpx.get(f"{server.url}/v1/plans/{plan['id']}/grasp", timeout=60).json()
    T = np.array(plan["hand_pose"]["matrix"]).reshape(4, 4)
    np.testing.assert_allclose(
        pose_matrix_of(g["grasp_pose"]["pose"]), T @ inverse(DEFAULT_MOUNT), atol=1e-12
    )
    a = g["pre_grasp_approach"]
    assert a["direction"]["header"]["frame_id"] == "flange"
    np.testing.assert_allclose(list(a["direction"]["vector"].values()), [0, 0, 1], atol=1e-15)
    assert (a["desired_distance"], a["min_distance"]) == (0.08, 0.03)
    traj = httpx.get(f"{server.url}/v1/plans/{plan['id']}/arm_trajectory", timeout=60)
    assert traj.status_code == 409


@pytest.mark.parametrize("link", ["index_distal_link", "no_such_link"])
def test_an_end_effector_link_must_be_fixed_to_the_palm(server, link) -> None:
    """A link moved by a finger joint, or one the hand lacks, is refused before planning."""
    doc = body("fig5_index_isotropic") | {"frames": {"end_effector_link": link}}
    r = httpx.post(server.url + "/v1/plans", json=doc, timeout=60)
    assert r.status_code == 422 and r.headers["content-type"] == "application/problem+json"


def test_bad_json_says_line_and_column(server) -> None:
    """A body that is not JSON: a 422 problem naming the line and column json reports."""
    text = '{\n  "hand": "utah_mit",\n  "fingers": ["index"]\n  "friction": 0.5\n}'
    with pytest.raises(json.JSONDecodeError) as err:
        json.loads(text)
    r = httpx.post(
        server.url + "/v1/plans",
        content=text,
        headers={"Content-Type": "application/json"},
        timeout=30,
    )
    assert r.status_code == 422 and r.headers["content-type"] == "application/problem+json"
    where = f"line {err.value.lineno}, column {err.value.colno}"
    assert where == "line 4, column 3" and where in r.json()["detail"]


def test_an_accepted_plan_says_when_to_poll(server) -> None:
    """202 (respond-async) carries Location and Retry-After; the job is then cancelled."""
    doc = body("fig5_index_isotropic") | {"options": {"seed": 7}}
    r = httpx.post(
        server.url + "/v1/plans", json=doc, headers={"Prefer": "respond-async"}, timeout=60
    )
    assert r.status_code == 202, r.text
    assert int(r.headers["retry-after"]) >= 1 and r.headers["location"].startswith("/v1/plans/")
    httpx.delete(server.url + r.headers["location"], timeout=60)


def test_the_documented_mount_is_the_default() -> None:
    """docs/reference.md's hand_mount example (quaternion of -90 deg about y, 30 mm out) is
    the default mount, and an unset frames field maps to the defaults."""
    from schemas.frames import Frames
    from service.mappers.grasp import mounting_of

    s = 0.7071068
    mount = {"position": [0, 0, 0.03], "quaternion": [0, -s, 0, s]}
    m = Frames.model_validate({"hand_mount": mount})
    np.testing.assert_allclose(mounting_of(m).T_flange_palm, DEFAULT_MOUNT, atol=1e-6)
    np.testing.assert_array_equal(mounting_of(None).T_flange_palm, DEFAULT_MOUNT)
    np.testing.assert_array_equal(mounting_of(None).T_world_base, np.eye(4))


def test_the_frames_reach_the_packets_and_the_val2_program(fig5) -> None:
    """A base pose, a mount and an approach in the request: the arm packet's hand pose is
    T_world_base^-1 T_world_palm, its flange pose goes through the inverse mount, the
    approach pose is backed off along the given direction, and the VAL II program moves the
    flange to the approach pose through that mount."""
    from service.val2 import program, trans

    plan = Plan.model_validate(fig5)
    s = np.sin(0.2)
    frames = {
        "arm_base": {"position": [0.1, -0.05, 0.0], "quaternion": [0, 0, s, np.cos(0.2)]},
        "hand_mount": {"position": [0, 0, 0.05], "quaternion": [0, -0.7071068, 0, 0.7071068]},
        "approach": {"direction": [1, 0, 1], "distance": 0.04},
    }
    req = PlanRequest.model_validate(body("fig5_index_isotropic") | {"frames": frames})
    p = planning.packets(plan, planning.legacy_hand_commands(plan), "puma560", req.frames)
    assert p.arm is not None and p.approach_flange is not None
    B = np.eye(4)
    B[:3, :3] = quaternion_to_matrix(frames["arm_base"]["quaternion"])
    B[:3, 3] = frames["arm_base"]["position"]
    M = np.eye(4)
    M[:3, :3] = quaternion_to_matrix(frames["hand_mount"]["quaternion"])
    M[:3, 3] = [0, 0, 0.05]
    T = np.array(fig5["hand_pose"]["matrix"]).reshape(4, 4)
    np.testing.assert_allclose(p.arm.T_base_palm, inverse(B) @ T, atol=1e-12)
    np.testing.assert_allclose(p.arm.T_base_flange, inverse(B) @ T @ inverse(M), atol=1e-12)
    back = np.eye(4)
    back[:3, 3] = -0.04 * np.array([1, 0, 1]) / np.sqrt(2)
    np.testing.assert_allclose(p.arm.T_base_approach, inverse(B) @ T @ back, atol=1e-12)
    np.testing.assert_allclose(p.approach_flange @ M, p.arm.T_base_approach, atol=1e-12)
    text = program(plan.id, p.arm, p.approach_flange)
    assert f"SET approach = {trans(inverse(B) @ T @ back @ inverse(M))}" in text
