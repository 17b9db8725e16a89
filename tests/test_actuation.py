"""The Actuation agent in MuJoCo: known answers first (free fingertips whose outcome follows
from the friction cone alone), then the hand's own URDF, determinism and bad input."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from robot_models.hand import Hand
from robot_models.surfaces import Sphere
from schemas.plan import PlanRequest
from solvers.society.actuation_agent import simulate, simulate_fingertips
from solvers.society.commands import finger_command
from solvers.society.physics.types import SimulationOptions, SimulationResult

R = 0.04  # [m] sphere radius
CENTRE = np.array([0.0, 0.0, 0.3])
G = 9.81


def _sphere() -> Sphere:
    T = np.eye(4)
    T[:3, 3] = CENTRE
    return Sphere(R, pose=T)


def _grasp(
    normals: np.ndarray, mu: float, force: float, mass: float = 0.1, **kw: object
) -> SimulationResult:
    """Fingertips at CENTRE + R n, each pressing ``force`` [N] along -n."""
    n = np.asarray(normals, float)
    return simulate_fingertips(
        _sphere(),
        CENTRE + R * n,
        n,
        -force * n,
        mu,
        mass=mass,
        **kw,  # type: ignore[arg-type]
    )


def _ring(k: int) -> np.ndarray:
    a = 2 * np.pi * np.arange(k) / k
    return np.stack([np.cos(a), np.sin(a), np.zeros(k)], axis=1)


@pytest.fixture(scope="module")
def three_fingers() -> SimulationResult:
    return _grasp(_ring(3), mu=0.8, force=3.0)


def test_three_fingertips_at_120_deg_hold_in_all_six_directions(
    three_fingers: SimulationResult,
) -> None:
    """3 x 0.8 x 3 N = 7.2 N of friction against 0.98 N weight + 1 N push: held."""
    r = three_fingers
    assert r.status == "held", r.message
    assert [d.direction for d in r.directions] == ["+x", "-x", "+y", "-y", "+z", "-z"]
    assert all(d.held and d.held_dexgraspbench for d in r.directions)
    assert r.settle_displacement < 0.02
    assert set(r.touched) == {"tip0", "tip1", "tip2"}
    # the squeeze is the commanded one: each contact carries about 3 N
    assert 2.0 < r.max_contact_force < 6.0
    assert r.max_penetration < 0.002
    assert r.commanded_force


def test_two_antipodal_fingertips_with_low_friction_slip_along_their_tangent_plane() -> None:
    """Tips above and below (normals +-z), mu 0.1, 3 N: at most 2 x 0.1 x 3 = 0.6 N of
    friction against a 1 N push along x or y: it slips; along z the normals hold it."""
    r = _grasp(np.array([[0, 0, 1.0], [0, 0, -1.0]]), mu=0.1, force=3.0)
    held = {d.direction: d.held for d in r.directions}
    assert r.status == "slipped", r.message
    assert not any(held[k] for k in ("+x", "-x", "+y", "-y")), held
    assert held["+z"] and held["-z"], held
    slip = {d.direction: d.displacement for d in r.directions}
    # 0.4 N net over 0.1 kg for 1 s would carry it 2 m: it left the fingers
    assert min(slip[k] for k in ("+x", "-x", "+y", "-y")) > 0.1


def test_zero_commanded_force_drops_the_object_under_gravity() -> None:
    """Stiffness about the contact itself presses with nothing: the object falls freely,
    g t^2 / 2 in the settling time."""
    opts = SimulationOptions()
    r = _grasp(_ring(3), mu=0.8, force=0.0, options=opts)
    assert r.status == "dropped", r.message
    assert not any(d.held or d.held_dexgraspbench for d in r.directions)
    fall = 0.5 * G * opts.settle_time**2
    assert r.settle_displacement == pytest.approx(fall, rel=0.05)


def test_a_damped_grip_moves_by_the_static_answer_and_an_undamped_one_rings(
    monkeypatch,
) -> None:
    """Three fingertips at 120 deg in the xy plane, k_t = 200 N/m each: a 1 N push along z
    is resisted by 3 k_t, so the held object moves F / (3 k_t) = 1.67 mm, no more, when the
    grip is damped (the hold's default ratio; the mean of +z and -z cancels what is left of
    the settling under gravity). With no damping at all (the fingertips' slides and both
    ratios 0) the release and the step push ring: some push moves it 1.5 times that or
    more."""
    import solvers.society.physics.scene as scene

    kt, push = 200.0, 0.1 * 10.0
    static = push / (3 * kt)

    def moves(**kw: float) -> dict[str, float]:
        r = _grasp(_ring(3), mu=0.8, force=3.0, k_normal=400.0, k_tangent=kt, **kw)
        assert r.status == "held", r.message
        return {d.direction: d.displacement for d in r.directions}

    damped = moves()
    assert 0.5 * (damped["+z"] + damped["-z"]) == pytest.approx(static, rel=0.03)
    monkeypatch.setattr(scene, "TIP_DAMPING", 0.0)
    bare = moves(options=SimulationOptions(damping_ratio=0.0, hold_damping_ratio=0.0))
    assert max(bare.values()) > 1.5 * static


def test_the_grip_is_damped_at_its_own_ratio_from_the_squeeze_on() -> None:
    """MuJoCo's actuator forces on a free fingertip moving at v: the damping term is -D v,
    D = sum_i d_i e_i e_i' with d_i = 2 ratio sqrt(k_i m / n), at ``damping_ratio`` while
    closing and at ``hold_damping_ratio`` once the squeeze has begun."""
    import mujoco

    from solvers.society.actuation_agent import POINT_TIP_RADIUS
    from solvers.society.physics.control import FingerPlan
    from solvers.society.physics.protocol import Sequence
    from solvers.society.physics.scene import fingertip_scene

    n, m, kn, kt = _ring(3), 0.1, 400.0, 150.0
    opts = SimulationOptions(damping_ratio=0.7, hold_damping_ratio=4.0)
    plans, centres = [], {}
    for i, ni in enumerate(n):
        c = CENTRE + R * ni
        K = kn * np.outer(ni, ni) + kt * (np.eye(3) - np.outer(ni, ni))
        name = f"tip{i}"
        pre = c + 0.02 * ni
        centres[name] = pre + POINT_TIP_RADIUS * ni
        plans.append(
            FingerPlan(name, c, -POINT_TIP_RADIUS * ni, K, c - 3.0 * ni / kn, pre,
                       np.zeros(3), np.zeros(3), -3.0 * ni)
        )  # fmt: skip
    scene = fingertip_scene(centres, POINT_TIP_RADIUS, plans, _sphere(), m, 0.8, np.zeros(3), opts)
    seq = Sequence(scene, plans, np.eye(4), opts, None)
    md, d = scene.model, scene.data
    h = scene.fingers["tip1"]
    v = np.array([0.03, -0.02, 0.05])

    def damping_force() -> np.ndarray:
        d.qvel[:] = 0.0
        mujoco.mj_forward(md, d)
        f0 = d.qfrc_actuator[h.dofs].copy()
        d.qvel[h.dofs] = v  # slide joints along the world axes: J = I
        mujoco.mj_forward(md, d)
        d.qvel[:] = 0.0
        return d.qfrc_actuator[h.dofs] - f0

    def expected(ratio: float) -> np.ndarray:
        nn = np.outer(n[1], n[1])
        dn, dt = (2 * ratio * np.sqrt(k * m / 3) for k in (kn, kt))
        return -(dn * nn + dt * (np.eye(3) - nn)) @ v

    assert np.allclose(damping_force(), expected(0.7), rtol=1e-9, atol=1e-12)
    seq.squeeze({p.name: p.contact for p in plans})
    assert np.allclose(damping_force(), expected(4.0), rtol=1e-9, atol=1e-12)


def test_the_same_grasp_gives_the_same_result(three_fingers: SimulationResult) -> None:
    """Fixed timestep, no randomness: bit-identical results."""
    again = _grasp(_ring(3), mu=0.8, force=3.0)
    assert again.directions == three_fingers.directions
    assert again.settle_displacement == three_fingers.settle_displacement
    assert np.array_equal(again.final_object_pose, three_fingers.final_object_pose)


def test_a_strict_rotation_threshold_is_applied_and_any_rotation_is_selectable() -> None:
    """One run measures displacement and rotation; the thresholds only judge them."""
    strict = SimulationOptions(max_rotation=1e-9, push_time=0.2, settle_time=0.2)
    r = _grasp(_ring(3), mu=0.8, force=3.0, options=strict)
    rotated = [d for d in r.directions if d.rotation > 1e-9]
    assert rotated and not any(d.held for d in rotated)
    lenient = SimulationOptions(max_rotation=None, push_time=0.2, settle_time=0.2)
    r2 = _grasp(_ring(3), mu=0.8, force=3.0, options=lenient)
    assert r2.status == "held"
    assert [d.rotation for d in r2.directions] == [d.rotation for d in r.directions]


def test_a_simulation_stops_at_its_wall_time_limit() -> None:
    r = _grasp(_ring(3), mu=0.8, force=3.0, options=SimulationOptions(wall_time_limit=0.05))
    assert r.status == "time_limit"
    assert r.wall_time < 5.0


def test_an_unstable_simulation_is_a_status() -> None:
    """A stiffness far beyond what the time step can integrate diverges: reported."""
    n = _ring(3)
    r = simulate_fingertips(
        _sphere(),
        CENTRE + R * n,
        n,
        -3 * n,
        0.8,
        k_normal=1e9,
        k_tangent=1e9,
        options=SimulationOptions(timestep=0.01),
    )
    assert r.status == "unstable", r.message


def test_a_hand_without_collision_geometry_is_an_error_result(utah: Hand) -> None:
    xml = re.sub(r"<collision>.*?</collision>", "", utah.urdf_xml, flags=re.S)
    bare = Hand(xml, utah.spec)
    f = bare.finger("index")
    q = f.nominal
    tip = f.fingertip(q)
    n = np.array([1.0, 0, 0])
    cmd = finger_command(bare, "index", q, np.eye(4), tip - 0.0095 * n, -n, n)
    T = np.eye(4)
    T[:3, 3] = tip - 0.0095 * n - 0.03 * n
    r = simulate(bare, Sphere(0.02, pose=T), np.eye(4), [cmd], 0.5)
    assert r.status == "error"
    assert "collision" in r.message
    assert math.isnan(r.settle_displacement)


def test_a_contact_beyond_its_fingers_reach_is_an_error_result_at_once(utah: Hand) -> None:
    """A packet whose contact lies farther from the palm than its finger can reach (the
    plan of a hand pose 10 km off its object: before, its guarded close ran the whole
    wall-time limit, 30 s) is an error result naming the finger, made without stepping;
    the same packet at the fingertip is executed."""
    f = utah.finger("index")
    q = f.nominal
    tip = f.fingertip(q)
    n = np.array([1.0, 0, 0])
    T = np.eye(4)
    T[:3, 3] = tip - 0.0095 * n - 0.03 * n
    near = finger_command(utah, "index", q, np.eye(4), tip - 0.0095 * n, -n, n)
    far_pose = np.eye(4)
    far_pose[0, 3] = -1e4  # the palm 10 km off: the contact 10 km out in the palm frame
    far = finger_command(utah, "index", q, far_pose, tip - 0.0095 * n, -n, n)
    assert np.linalg.norm(far.contact) > 1e4 - 1
    r = simulate(utah, Sphere(0.02, pose=T), far_pose, [far], 0.5)
    assert r.status == "error" and r.simulated_time == 0.0
    assert "the index contact is 1e+04 m from the palm, beyond its finger's reach" in r.message
    reach = f.chain.reach + f.tip_radius
    assert f"({reach:.3g} m)" in r.message
    ok = simulate(utah, Sphere(0.02, pose=T), np.eye(4), [near], 0.5)
    assert ok.status != "error" and ok.simulated_time > 0


def test_the_fingers_torques_are_j_transpose_k_times_the_error(utah: Hand) -> None:
    """The stiffness actuators of a finger of the hand's URDF (compiled by MuJoCo) apply
    tau = J' K (x_t - x), J the fingertip Jacobian of the Pinocchio model (a second,
    independent model of the same URDF) and K the packet's stiffness."""
    from solvers.society.actuation_agent import finger_plan
    from solvers.society.physics.control import FingerController
    from solvers.society.physics.scene import hand_scene

    f = utah.finger("index")
    q = f.nominal + np.array([0.1, 0.3, 0.4, 0.2])
    tip = f.fingertip(q)
    n = np.array([0.6, 0.0, 0.8])  # outward normal at the contact (palm frame)
    contact = tip - f.tip_radius * n
    cmd = finger_command(utah, "index", q, np.eye(4), contact, n, -2.0 * n)
    plan = finger_plan(utah, cmd, 0.02)
    T = np.eye(4)
    T[:3, 3] = contact - 0.2 * n  # the object well away
    scene = hand_scene(
        utah.urdf_xml,
        utah.spec.palm_frame,
        {k: utah.finger(k).spec.tip_frame for k in utah.finger_names},
        {k: utah.finger(k).joint_names for k in utah.finger_names},
        [plan],
        Sphere(0.01, pose=T),
        0.1,
        0.5,
        np.zeros(3),
        SimulationOptions(),
    )
    import mujoco

    m, d = scene.model, scene.data
    h = scene.fingers["index"]
    d.qpos[h.qpos] = q
    handles = {k: (v.dofs, v.qpos, v.site) for k, v in scene.fingers.items()}
    ctrl = FingerController(m, d, handles, {"index": plan})
    mujoco.mj_forward(m, d)  # the controller reads the kinematics of the current state
    target = plan.x_cmd + np.array([0.003, -0.002, 0.001])
    ctrl.apply({"index": target}, {"index": q})  # posture = q: no null-space torque
    mujoco.mj_forward(m, d)
    x = f.fingertip(q) + plan.offset
    expected = f.jacobian(q).T @ (cmd.stiffness @ (target - x))
    assert np.allclose(d.qfrc_actuator[h.dofs], expected, rtol=1e-6, atol=1e-9)
    assert np.allclose(d.qfrc_applied[h.dofs], 0.0, atol=1e-12)


@pytest.fixture(scope="module")
def allegro_sphere(workspace_cache):
    """The Allegro sphere example's request and its plan with the hand packets."""
    from service.examples import examples_dir
    from service.planning import plan_grasp, plan_id

    req = PlanRequest.model_validate_json((examples_dir() / "allegro_sphere.json").read_text())
    cache, params = workspace_cache
    return req, plan_grasp(req, plan_id(req.model_dump_json()), cache, params)


def test_the_squeeze_applies_the_packet_force_where_the_finger_touched(allegro_sphere) -> None:
    """The Allegro sphere example: its packets' forces balance the weight, so with each
    x_cmd moved with the finger's touch (the default anchor) the object hardly moves when the
    weld lets it go (under 2 mm). Executed with x_cmd exactly as the packets give it, a
    touch off the planned site adds K (site - touch) to each force, and the object moves
    more than twice as far settling."""
    from schemas.simulation import SimulationOptions as WireOptions
    from service.simulation import run_simulation

    req, planned = allegro_sphere
    settle = {}
    for anchor in ("touch", "packet"):
        sim = run_simulation(req, planned.plan, planned.hand_commands, WireOptions(anchor=anchor))
        settle[anchor] = sim.settle_displacement
    assert settle["touch"] < 2e-3
    assert settle["touch"] < 0.5 * settle["packet"]


def test_the_close_ends_along_the_normal_and_touches_near_the_site(
    allegro_sphere, monkeypatch
) -> None:
    """Each guarded move waits 1 cm off its site (``close_dwell``: the fingertips catch up
    with their targets) and ends along the site's normal (``close_lead``), so every
    fingertip of the Allegro sphere example touches nearer its planned site, and on average
    at less than half the distance, than on a close that heads straight for the site from
    the pre-grasp point without waiting (an oblique path, on which the fingertip meets the
    sphere early)."""
    import dataclasses

    import service.simulation as simulation

    req, planned = allegro_sphere
    base = simulation.options_of
    offsets = {}
    for lead in (0.01, 0.0):

        def options(o, lead=lead):
            plain = base(o)
            dwell = plain.close_dwell if lead else 0.0
            return dataclasses.replace(plain, close_lead=lead, close_dwell=dwell)

        monkeypatch.setattr(simulation, "options_of", options)
        sim = simulation.run_simulation(req, planned.plan, planned.hand_commands)
        assert set(sim.touch_offsets) == set(sim.touched) == {"thumb", "index", "middle"}
        offsets[lead] = sim.touch_offsets
    assert all(offsets[0.01][f] < offsets[0.0][f] for f in offsets[0.0])
    mean = {lead: float(np.mean(list(o.values()))) for lead, o in offsets.items()}
    assert mean[0.01] < 0.5 * mean[0.0]
