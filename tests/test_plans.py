"""Plans: the paper's four experiments and the Allegro grasps, checked as a robot would."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from robot_models.registry import load_hand
from schemas.analysis import AnalysisRequest
from schemas.plan import Plan, PlanRequest
from service.examples import EXAMPLE_PLANS, examples_dir
from service.mappers.geometry import surface_of
from service.planning import run_analysis, run_plan
from tests.test_cli import run

EXAMPLES = examples_dir()
NAMES = list(EXAMPLE_PLANS)
_PLANS: dict[str, tuple[PlanRequest, Plan]] = {}


def request(name: str) -> PlanRequest:
    return PlanRequest.model_validate_json((EXAMPLES / f"{name}.json").read_text())


@pytest.fixture(scope="module")
def plans(workspace_cache):
    cache, params = workspace_cache

    def get(name: str) -> tuple[PlanRequest, Plan]:
        if name not in _PLANS:
            req = request(name)
            _PLANS[name] = (req, run_plan(req, cache, params))
        return _PLANS[name]

    return get


# What each example must end in: the paper's two-site and one-finger experiments cannot
# span the task (best_effort); the multi-finger grasps meet it and hold.
EXPECTED_STATUS = {
    "fig4_two_sites": "best_effort",
    "fig5_index_isotropic": "best_effort",
    "fig6_index_minus_y": "best_effort",
    "fig7_four_fingers": "met",
    "fig7_three_fingers": "met",
    "fig7_thumb_index": "best_effort",
    "allegro_sphere": "met",
    "allegro_cylinder": "met",
}


@pytest.mark.parametrize("name", NAMES)
def test_plan_is_a_grasp_a_robot_can_take(plans, name: str) -> None:
    """Contacts on the surface; fingertip centres at contact + (radius + margin) normal
    (forward kinematics of the returned joints, within 1 mm); joints within limits; the hand
    clear of the object; the status each example must have."""
    req, plan = plans(name)
    assert plan.status == EXPECTED_STATUS[name], plan.message
    surface = surface_of(req.object)
    for c in plan.contacts:
        assert abs(surface.signed_distance(surface.to_object(c.position))) < 1e-9
    if req.hand is None:
        return
    hand = load_hand(req.hand)
    assert plan.hand_pose is not None
    T = np.array(plan.hand_pose.matrix).reshape(4, 4)
    margin = req.options.virtual_margin
    assert {fo.name for fo in plan.fingers} == set(hand.finger_names)  # idle ones too
    by_name = {fo.name: fo for fo in plan.fingers}
    for c in plan.contacts:
        assert c.finger is not None
        fo = by_name[c.finger]
        f = hand.finger(fo.name)
        q = np.array([fo.joints[j] for j in f.joint_names])
        assert f.within_limits(q)
        tip = T[:3, :3] @ f.fingertip(q) + T[:3, 3]
        expected = np.array(c.position) + (f.tip_radius + margin) * np.array(c.normal)
        assert np.linalg.norm(tip - expected) < 1e-3
    assert min(plan.clearance.values()) >= 0.0, plan.clearance


@pytest.mark.parametrize("name", NAMES)
def test_reported_error_is_a_fresh_evaluation(plans, name: str) -> None:
    """Re-evaluating the final grasp through the analysis entry point (contacts from the
    fingertips at the returned hand pose and joints) gives the plan's task error."""
    req, plan = plans(name)
    doc: dict = {
        "object": json.loads(req.object.model_dump_json()),
        "task": json.loads(req.task.model_dump_json()),
        "friction": req.friction,
    }
    if req.hand is None:
        doc["contacts"] = [{"position": c.position} for c in plan.contacts]
    else:
        assert plan.hand_pose is not None
        doc.update(
            hand=req.hand,
            contacts=[{"finger": c.finger} for c in plan.contacts],
            hand_pose={
                "position": plan.hand_pose.position,
                "quaternion": plan.hand_pose.quaternion,
            },
            joints={k: v for f in plan.fingers for k, v in f.joints.items()},
        )
    fresh = run_analysis(AnalysisRequest.model_validate(doc))
    assert fresh.metrics.task_error == pytest.approx(plan.metrics.task_error, rel=1e-4, abs=1e-6)
    assert fresh.metrics.wrench_rank == plan.metrics.wrench_rank


def test_fig4_migration_complements_the_fixed_site(plans) -> None:
    """Fig. 4: the error falls at every accepted step and stays above zero (rank < 6); the
    fixed site stays, the migrating one ends opposite it."""
    _, plan = plans("fig4_two_sites")
    errors = [t.task_error for t in plan.trajectory]
    assert all(b < a for a, b in itertools.pairwise(errors))
    assert errors[-1] > 0.1 and plan.metrics.wrench_rank < 6
    assert len(plan.trajectory) > 5
    start, end = plan.trajectory[0].contacts, plan.trajectory[-1].contacts
    assert np.allclose(start[0], end[0])
    assert plan.contacts[0].surface is not None and plan.contacts[1].surface is not None
    assert abs(plan.contacts[1].surface.u) > np.pi / 2  # on the far side of the fixed site


def test_fig5_hand_conditions_the_index_finger(plans) -> None:
    """Fig. 5: the object's state cannot be improved (no migration); the hand frame moves to
    where the index finger is better conditioned."""
    _, plan = plans("fig5_index_isotropic")
    assert all(t.agent != "object" for t in plan.trajectory)
    first, last = plan.trajectory[0], plan.trajectory[-1]
    assert last.conditioning["index"].index > first.conditioning["index"].index
    assert np.linalg.norm(np.subtract(last.hand_pose.position, first.hand_pose.position)) > 1e-4


def test_fig6_object_migrates_first_and_the_hand_complies(plans) -> None:
    """Fig. 6: with a preferred force along -y the site migrates to where the finger can push
    in -y (the cylinder's +y side), the hand following it; once the object has converged
    the task phase moves the hand frame back slightly from its most advanced position."""
    _, plan = plans("fig6_index_minus_y")
    agents = [t.agent for t in plan.trajectory]
    assert agents[1] == "object"
    site0, site1 = np.array(plan.trajectory[0].contacts[0]), np.array(plan.contacts[0].position)
    assert np.linalg.norm(site1 - site0) > 0.02
    assert plan.contacts[0].normal[1] > 0.8  # the site faces +y: the finger pushes along -y
    assert plan.trajectory[-1].task_error < 0.5 * plan.trajectory[0].task_error
    last_object = max(i for i, a in enumerate(agents) if a == "object")
    assert any(a == "hand" for a in agents[last_object + 1 :])
    p0 = np.array(plan.trajectory[0].hand_pose.position)
    advance = [float(np.linalg.norm(np.array(t.hand_pose.position) - p0)) for t in plan.trajectory]
    most = int(np.argmax(advance))
    assert most <= last_object + 1  # the farthest point is reached while complying
    assert 1e-3 < advance[most] - advance[-1] < 0.02  # then a slight retreat


@pytest.mark.parametrize(
    "name,fingers,rank",
    [("fig7_four_fingers", 4, 6), ("fig7_three_fingers", 3, 6), ("fig7_thumb_index", 2, 5)],
)
def test_fig7_grasps(plans, name: str, fingers: int, rank: int) -> None:
    """Fig. 7: four (and three) fingertip contacts reach rank 6; thumb + index cannot
    (two point contacts leave the torque about their line); the task error falls."""
    _, plan = plans(name)
    assert len(plan.contacts) == fingers and plan.metrics.wrench_rank == rank
    assert plan.trajectory[-1].task_error < plan.trajectory[0].task_error


@pytest.mark.parametrize("name", ["fig7_four_fingers", "fig7_three_fingers"])
def test_fig7_the_thumb_opposes_the_fingers_in_force_closure(plans, name: str) -> None:
    """Fig. 7 with four and three fingers: force closure (epsilon > 0), the thumb's normal
    opposing every other finger's (more than 120 degrees apart), and grip forces that hold:
    every normal force at least the grip's minimum, the net force balancing the load."""
    req, plan = plans(name)
    assert plan.metrics.force_closure and plan.metrics.epsilon > 0.01
    normals = {c.finger: np.array(c.normal) for c in plan.contacts}
    thumb = normals.pop("thumb")
    for n in normals.values():
        assert float(thumb @ n) < np.cos(np.radians(120))
    assert plan.forces.holds and plan.forces.status == "optimal"
    net = np.zeros(3)
    for c in plan.contacts:
        f = np.array(c.force, dtype=float)
        assert float(-f @ np.array(c.normal)) >= req.grip.min_normal_force - 1e-6
        net += f
    np.testing.assert_allclose(net, plan.forces.load[:3], atol=1e-5)  # object frame = world


def test_fig7_thumb_and_index_end_antipodal(plans) -> None:
    """Fig. 7, thumb + index: the two sites end (nearly) antipodal: the line between them
    inside both friction cones, so they squeeze the object between them (rank 5)."""
    req, plan = plans("fig7_thumb_index")
    a, b = (np.array(c.position) for c in plan.contacts)
    na, nb = (np.array(c.normal) for c in plan.contacts)
    d = (b - a) / np.linalg.norm(b - a)
    cone = np.arctan(req.friction)
    assert np.arccos(np.clip(-na @ d, -1, 1)) < cone
    assert np.arccos(np.clip(nb @ d, -1, 1)) < cone
    assert plan.forces.holds


def test_fig6_the_hand_retreats_after_the_object_converges(plans) -> None:
    """Fig. 6: the palm ends farther from the object than at its most advanced position."""
    req, plan = plans("fig6_index_minus_y")
    c = np.array(req.object.pose.position)
    dist = [float(np.linalg.norm(np.array(t.hand_pose.position) - c)) for t in plan.trajectory]
    assert dist[-1] > min(dist) + 1e-3


@pytest.mark.parametrize("name", ["allegro_sphere", "allegro_cylinder"])
def test_allegro_grasps_hold_the_weight(plans, name: str) -> None:
    """The Allegro hand (a third-party URDF) closes on the object (force closure) and its
    grip forces carry the object's weight: the contact forces sum to m g upward."""
    req, plan = plans(name)
    assert plan.status == "met" and plan.metrics.wrench_rank == 6 and plan.metrics.force_closure
    assert plan.metrics.epsilon > 0
    assert req.object.mass is not None and req.object.mass > 0
    net = np.sum([np.array(c.force, dtype=float) for c in plan.contacts], axis=0)
    np.testing.assert_allclose(net, [0.0, 0.0, req.object.mass * 9.81], atol=1e-5)


def _moved(req: PlanRequest, X: np.ndarray) -> PlanRequest:
    from robot_models.transforms import matrix_to_quaternion, pose_matrix

    pose = req.object.pose
    T = X @ pose_matrix(pose.position, pose.quaternion)
    doc = json.loads(req.model_dump_json())
    doc["object"]["pose"] = {
        "position": list(T[:3, 3]),
        "quaternion": list(matrix_to_quaternion(T[:3, :3])),
    }
    return PlanRequest.model_validate(doc)


@pytest.mark.parametrize("name", ["fig4_two_sites", "fig5_index_isotropic"])
def test_rigid_motion_moves_the_plan_with_it(workspace_cache, plans, name: str) -> None:
    """Moving object (and so the automatic hand pose) rigidly moves the plan; the task
    (object frame) and so the errors are unchanged."""
    from robot_models.transforms import pose_matrix

    cache, params = workspace_cache
    req, plan = plans(name)
    X = pose_matrix([0.1, -0.2, 0.05], [0.0, 0.0, np.sin(0.35), np.cos(0.35)])
    moved = run_plan(_moved(req, X), cache, params)
    assert moved.metrics.task_error == pytest.approx(plan.metrics.task_error, rel=1e-6)
    for a, b in zip(plan.contacts, moved.contacts, strict=True):
        np.testing.assert_allclose(X[:3, :3] @ a.position + X[:3, 3], b.position, atol=1e-6)
    if plan.hand_pose is not None:
        assert moved.hand_pose is not None
        Ta = np.array(plan.hand_pose.matrix).reshape(4, 4)
        np.testing.assert_allclose(
            X @ Ta, np.array(moved.hand_pose.matrix).reshape(4, 4), atol=1e-6
        )


def test_plans_are_deterministic(workspace_cache, plans) -> None:
    cache, params = workspace_cache
    req, plan = plans("fig5_index_isotropic")
    again = run_plan(req, cache, params)
    strip = {"solver"}
    assert again.model_dump(exclude=strip) == plan.model_dump(exclude=strip)


def test_plan_command_writes_the_plan(tmp_path, workspace_cache) -> None:
    cache, _ = workspace_cache
    out = tmp_path / "plan.json"
    res = run(
        "plan",
        str(EXAMPLES / "fig4_two_sites.json"),
        "--out",
        str(out),
        env={"GRASP_SOCIETY_CACHE_DIR": str(cache)},
    )
    assert res.returncode == 0, res.stderr
    doc = json.loads(out.read_text())
    assert doc["status"] == "best_effort" and doc["metrics"]["wrench_rank"] == 5
    assert not list(tmp_path.glob("*.tmp"))


@pytest.mark.parametrize(
    "patch,needle",
    [
        ({"fingers": ["index", "index"]}, "repeat"),
        ({"fixed_contacts": ["pinky"]}, "fixed_contacts"),
        ({"fingers": ["pinky"]}, "pinky"),
        ({"hand": "shadow"}, "shadow"),
        ({"options": {"deadline_s": -1}}, "deadline_s"),
    ],
)
def test_bad_plan_requests_exit_2(tmp_path, capsys, workspace_cache, patch, needle) -> None:
    from service.cli import main

    doc = json.loads((EXAMPLES / "fig5_index_isotropic.json").read_text())
    doc.update(patch)
    f = tmp_path / "req.json"
    f.write_text(json.dumps(doc))
    assert main(["plan", str(f)]) == 2
    assert needle in capsys.readouterr().err


@pytest.mark.parametrize(
    "options,status", [({"deadline_s": 1e-6}, "deadline"), ({"max_iterations": 2}, "stalled")]
)
def test_deadline_and_stall_end_a_plan_with_its_status(workspace_cache, options, status) -> None:
    """A plan cut short is a result with a status (and a valid grasp), not an error; one
    cut by its deadline says so."""
    cache, params = workspace_cache
    doc = json.loads((EXAMPLES / "fig6_index_minus_y.json").read_text())
    doc["options"] = options
    plan = run_plan(PlanRequest.model_validate(doc), cache, params)
    assert plan.status == status
    assert plan.metrics.task_error is not None and plan.contacts
    if status == "deadline":
        assert plan.message.startswith("the deadline (1e-06 s) passed after")


def test_unreachable_initial_contacts_are_a_status(workspace_cache) -> None:
    """A hand pose from which the finger cannot reach its site: 'unreachable', no exception."""
    cache, params = workspace_cache
    doc = json.loads((EXAMPLES / "fig5_index_isotropic.json").read_text())
    doc["initial"] = {"hand_pose": {"position": [0.0, 0.0, 0.0]}}  # 0.5 m from the object
    plan = run_plan(PlanRequest.model_validate(doc), cache, params)
    assert plan.status == "unreachable" and plan.message


def test_a_solver_fault_falls_back_to_the_second_solver(monkeypatch) -> None:
    """When the direct Clarabel solve reports a numerical error, the task error is solved
    again through the fallback (SCS via cvxpy) and the plan still ends as without faults."""
    import solvers.programs.conic as conic
    from solvers.programs.status import SolveInfo, SolveStatus

    real = conic.ConicProgram.solve
    calls = {"n": 0}

    def flaky(self, options):
        sol = real(self, options)
        calls["n"] += 1
        if calls["n"] % 3 == 0:  # every third direct solve "fails"
            return conic.ConicSolution(
                sol.x * np.nan,
                sol.z,
                sol.s,
                SolveInfo(SolveStatus.ERROR, "clarabel", message="fault"),
            )
        return sol

    monkeypatch.setattr(conic.ConicProgram, "solve", flaky)
    from service.planning import plan_problem
    from solvers.society.conditioning_agent import ConditioningAgent

    agent = ConditioningAgent(plan_problem(request("fig4_two_sites"), None))
    plan = agent.run()
    assert plan.status == "best_effort" and agent.model.fallbacks > 0
    assert np.isfinite(plan.error.error) and plan.metrics.wrench_rank == 5


@pytest.mark.parametrize(
    "name", ["fig4_two_sites", "fig5_index_isotropic", "fig6_index_minus_y", "fig7_four_fingers"]
)
def test_the_papers_error_model_plans_the_four_experiments(workspace_cache, name: str) -> None:
    """``error_model: "paper"`` (E = T - sum mag_i b_i) plans each experiment through the
    planner: a finite error, never above the start's, and a status that is a plan's, not a
    failure (its forces give the migration its linearization)."""
    cache, params = workspace_cache
    doc = json.loads((EXAMPLES / f"{name}.json").read_text())
    doc.setdefault("options", {})["error_model"] = "paper"
    plan = run_plan(PlanRequest.model_validate(doc), cache, params)
    assert plan.status in ("met", "best_effort"), plan.message
    errors = [t.task_error for t in plan.trajectory]
    assert all(e is not None and np.isfinite(e) for e in errors)
    assert errors[-1] <= errors[0] + 1e-9
    assert plan.metrics.task_error is not None and np.isfinite(plan.metrics.task_error)


def test_a_force_limit_bounds_a_hands_fingertips_too(workspace_cache) -> None:
    """``options.force_limit`` is the largest force per contact with a hand as without one:
    unset, the hand's own limit bounds the fingertips' capability ellipsoids; set, the
    request's does, and every ellipsoid's semi-axes scale with it (A = diag(1/a) U' F)."""
    from dataclasses import replace

    from service.planning import plan_problem
    from solvers.society.grasp_model import GraspModel
    from solvers.society.initial_state import initial_state
    from solvers.subproblems.task import TaskSet

    cache, params = workspace_cache
    doc = json.loads((EXAMPLES / "fig7_thumb_index.json").read_text())
    hand = load_hand(doc["hand"])
    systems = {}
    for limit in (None, 0.25):
        if limit is not None:
            doc["options"] = {"force_limit": limit}
        problem = plan_problem(PlanRequest.model_validate(doc), cache, params)
        tasks = TaskSet(np.eye(6))
        model = GraspModel(problem.hand, problem.workspaces, tasks, np.zeros(6), problem.settings)
        assert model.hand_sites is not None
        assert model.hand_sites.force_limit == (hand.spec.force_limit if limit is None else limit)
        state = initial_state(problem)
        solved = model.hand_sites.solve_fingers(state, state.T_world_palm)
        assert solved is not None
        systems[limit] = model.system(replace(state, joints=solved[0]))
    ratio = hand.spec.force_limit / 0.25
    np.testing.assert_allclose(systems[0.25].A, systems[None].A * ratio, rtol=1e-12)
