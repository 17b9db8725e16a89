"""Hands from URDF + spec: bundled and third-party URDFs load and give tips, Jacobians, PCAs."""

from __future__ import annotations

import numpy as np
import pytest

from robot_models.conditioning import conditioning
from robot_models.errors import (
    ConfigurationError,
    FrameNotFoundError,
    MalformedURDFError,
    SpecError,
    UnknownModelError,
)
from robot_models.hand import MEMO_SIZE, Hand
from robot_models.registry import hand_spec, load_hand
from robot_models.spec import load_spec, parse_spec, resolve_urdf_path
from tests.helpers import PLANAR_SPEC, PLANAR_TWO_LINK_URDF, numerical_jacobian


def _random_q(finger, rng) -> np.ndarray:
    return finger.lower + rng.uniform(0.05, 0.95, finger.dof) * (finger.upper - finger.lower)


def test_hands_have_the_four_named_fingers(any_hand: Hand) -> None:
    """Both bundled four-finger hands name their fingers thumb, index, middle, ring."""
    assert set(any_hand.finger_names) == {"thumb", "index", "middle", "ring"}
    for f in any_hand.fingers.values():
        assert f.dof == 4
        assert np.all(f.lower < f.upper)


def test_utah_chains_follow_the_urdf_tree(utah: Hand) -> None:
    """Chains are found from the tree: abduction then three flexions, per finger."""
    for name, f in utah.fingers.items():
        assert f.joint_names == tuple(
            f"{name}_{j}" for j in ("abduction", "proximal", "medial", "distal")
        )


def test_allegro_chains_follow_the_urdf_tree(allegro: Hand) -> None:
    assert allegro.finger("index").joint_names == tuple(f"joint_{i}.0" for i in range(4))
    assert allegro.finger("thumb").joint_names == tuple(f"joint_{i}.0" for i in range(12, 16))


def test_fingertip_jacobian_matches_finite_differences(any_hand: Hand) -> None:
    """The 3 x n Pinocchio Jacobian in palm coordinates equals d(fingertip)/dq numerically."""
    rng = np.random.default_rng(0)
    for f in any_hand.fingers.values():
        for _ in range(3):
            q = _random_q(f, rng)
            J = f.jacobian(q)
            assert J.shape == (3, f.dof)
            np.testing.assert_allclose(J, numerical_jacobian(f.fingertip, q), atol=1e-8)


def test_batch_kinematics_equal_pinocchio(any_hand: Hand) -> None:
    """The vectorized numpy chain reproduces Pinocchio's tip pose and Jacobian."""
    rng = np.random.default_rng(1)
    for f in any_hand.fingers.values():
        Q = np.array([_random_q(f, rng) for _ in range(20)])
        p, J = f.batch(Q)
        _, R, J6 = f.chain.batch_kinematics(Q)
        for k, q in enumerate(Q):
            T = f.tip_pose(q)
            np.testing.assert_allclose(p[k], T[:3, 3], atol=1e-12)
            np.testing.assert_allclose(R[k], T[:3, :3], atol=1e-12)
            np.testing.assert_allclose(J[k], f.jacobian(q), atol=1e-12)
            np.testing.assert_allclose(J6[k, 3:], f._eval.jacobian(q)[3:], atol=1e-12)


def test_remembered_kinematics_are_pinocchios_own(any_hand: Hand) -> None:
    """Tip, Jacobian and conditioning from the finger's memory are the numbers a fresh
    Pinocchio pass gives, bit for bit, however the configurations are revisited; the memory's
    arrays are read-only, and what a caller is handed to keep is its own."""
    rng = np.random.default_rng(5)
    for f in any_hand.fingers.values():
        Q = [_random_q(f, rng) for _ in range(3 * MEMO_SIZE)]
        fresh = [f._eval.tip_and_jacobian(q) for q in Q]
        poses = [f._eval.pose(q) for q in Q]
        for k in rng.integers(0, len(Q), 6 * len(Q)):  # hits and misses, in any order
            q = Q[k]
            tip, J = f.tip_and_jacobian(q)
            assert np.array_equal(tip, fresh[k][0]) and np.array_equal(J, fresh[k][1])
            assert np.array_equal(f.fingertip(q), poses[k][:3, 3])
            assert np.array_equal(f.jacobian(q), fresh[k][1])
            c = f.conditioning(q)
            ref = conditioning(fresh[k][1], q, f.nominal, f.lower, f.upper)
            assert np.array_equal(c.axes, ref.axes) and c.index == ref.index
            assert not J.flags.writeable and not c.axes.flags.writeable
            mine = f.jacobian(q)
            mine[:] = np.nan
            assert np.array_equal(f.jacobian(q), fresh[k][1])
        with pytest.raises(ConfigurationError):
            f.tip_and_jacobian(np.zeros(f.dof + 1))


def test_conditioning_is_reported_for_every_finger(any_hand: Hand) -> None:
    """At nominal: W = 1 (mid-range nominals), 3 positive singular values, index = prod."""
    for f in any_hand.fingers.values():
        c = f.conditioning(f.nominal)
        assert c.weight == pytest.approx(1.0)
        assert np.all(c.singular_values > 0)
        assert c.index == pytest.approx(np.prod(c.singular_values))
        # PCAs are J's left singular vectors scaled: J J^T = sum (sigma_i u_i)(sigma_i u_i)^T
        J = f.jacobian(f.nominal)
        np.testing.assert_allclose(c.axes @ c.axes.T, J @ J.T, atol=1e-14)


def test_utah_dimensions_are_those_documented(utah: Hand) -> None:
    """The straight index finger reaches 43 + 33 + 25 mm beyond its knuckle at (0, .03, .05)."""
    f = utah.finger("index")
    np.testing.assert_allclose(f.fingertip(np.zeros(4)), [0.0, 0.03, 0.05 + 0.101], atol=1e-12)
    # Flexing the proximal joint by 90 deg points the finger along +x (toward the object).
    np.testing.assert_allclose(f.fingertip([0, np.pi / 2, 0, 0]), [0.101, 0.03, 0.05], atol=1e-12)
    assert f.tip_radius == pytest.approx(0.0095)


def test_thumb_opposes_the_fingers(utah: Hand) -> None:
    """Straight, the thumb points out of the palm (+x); flexed it curls toward the fingers."""
    t = utah.finger("thumb")
    straight = t.fingertip(np.zeros(4))
    np.testing.assert_allclose(straight, [0.015 + 0.101, 0.0, -0.03], atol=1e-12)
    assert t.fingertip([0, 1.0, 0.5, 0.5])[2] > straight[2]


def test_spec_naming_a_missing_frame_is_a_typed_error() -> None:
    bad = dict(PLANAR_SPEC, fingers={"index": {"tip_frame": "nowhere", "tip_radius": 0.01}})
    with pytest.raises(FrameNotFoundError, match="nowhere"):
        Hand(PLANAR_TWO_LINK_URDF, parse_spec(bad))  # type: ignore[arg-type]
    with pytest.raises(FrameNotFoundError):
        Hand(PLANAR_TWO_LINK_URDF, parse_spec(dict(PLANAR_SPEC, palm_frame="hand")))  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "text",
    [
        "",
        "<robot",
        "<html><link name='a'/></html>",
        "<robot name='x'></robot>",
        "<robot name='x'><link name='a'/><joint name='j' type='revolute'>"
        "<parent link='a'/><child link='missing'/></joint></robot>",
    ],
)
def test_malformed_urdf_is_a_typed_error(text: str) -> None:
    with pytest.raises(MalformedURDFError):
        Hand(text, parse_spec(PLANAR_SPEC))  # type: ignore[arg-type]


def test_tip_that_is_not_below_the_palm_is_rejected() -> None:
    bad = dict(
        PLANAR_SPEC, palm_frame="l2", fingers={"index": {"tip_frame": "l1", "tip_radius": 0.01}}
    )
    with pytest.raises(SpecError):
        Hand(PLANAR_TWO_LINK_URDF, parse_spec(bad))  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "patch",
    [
        {"kind": "robot"},
        {"fingers": {}},
        {"force_limit": -1},
        {"fingers": {"i": {"tip_frame": "tip", "tip_radius": 0}}},
        {"nominal": {"j1": float("nan")}},
        {"colour": "red"},
    ],
)
def test_malformed_spec_is_a_typed_error(patch: dict) -> None:
    with pytest.raises(SpecError):
        Hand(PLANAR_TWO_LINK_URDF, parse_spec(dict(PLANAR_SPEC, **patch)))  # type: ignore[arg-type]


def test_nominal_for_a_missing_joint_is_rejected() -> None:
    with pytest.raises(SpecError, match="ghost"):
        Hand(PLANAR_TWO_LINK_URDF, parse_spec(dict(PLANAR_SPEC, nominal={"ghost": 0.0})))  # type: ignore[arg-type]


def test_unknown_hand_lists_the_known_ones() -> None:
    with pytest.raises(UnknownModelError, match="utah_mit"):
        load_hand("shadow")


def test_loading_from_files_equals_loading_by_name(tmp_path) -> None:
    """URDF file + spec file give the same model as the registry (string path shared)."""
    spec = hand_spec("utah_mit")
    urdf = resolve_urdf_path(spec)
    spec_file = urdf.with_suffix(".toml")
    assert load_spec(spec_file) == spec
    h = Hand.from_files(urdf, spec_file)
    q = np.array([0.1, 0.4, 0.5, 0.6])
    np.testing.assert_allclose(
        h.finger("ring").fingertip(q), load_hand("utah_mit").finger("ring").fingertip(q)
    )


XXE = """<?xml version="1.0"?>
<!DOCTYPE robot [<!ENTITY secret SYSTEM "file:///etc/passwd">]>
<robot name="x"><link name="a&secret;"/></robot>"""
LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
<!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">]>
<robot name="x"><link name="&lol3;"/></robot>"""
DTD_ONLY = """<?xml version="1.0"?><!DOCTYPE robot SYSTEM "http://example.invalid/x.dtd">
<robot name="x"><link name="a"/></robot>"""


@pytest.mark.parametrize("text", [XXE, LAUGHS, DTD_ONLY])
def test_hostile_xml_is_refused_before_pinocchio(text: str) -> None:
    """External entities, entity expansion and DTDs are refused (typed), reading nothing."""
    from robot_models.errors import UnsafeURDFError
    from robot_models.urdf import load_model

    with pytest.raises(UnsafeURDFError):
        load_model(text)


def test_oversized_urdf_is_refused() -> None:
    from robot_models.errors import UnsafeURDFError
    from robot_models.urdf import screen_urdf

    with pytest.raises(UnsafeURDFError, match="exceeds"):
        screen_urdf("<robot>" + " " * 2000 + "</robot>", max_bytes=1000)


@pytest.mark.parametrize(
    "name,ok",
    [
        ("meshes/finger.stl", True),
        ("/etc/passwd", False),
        ("../../secret.stl", False),
        ("a/../../b.stl", False),
        ("package://x/y.stl", False),
        ("file:///tmp/x.stl", False),
        ("C:/x.stl", False),
        ("", False),
    ],
)
def test_mesh_references_stay_inside_the_upload(name: str, ok: bool) -> None:
    from robot_models.errors import UnsafeURDFError
    from robot_models.urdf import check_mesh_references, screen_urdf

    root = screen_urdf(
        f'<robot name="x"><link name="a"><visual><geometry><mesh filename="{name}"/>'
        "</geometry></visual></link></robot>"
    )
    if ok:
        check_mesh_references(root)
    else:
        with pytest.raises(UnsafeURDFError):
            check_mesh_references(root)


def test_a_chains_reach_bounds_every_configurations_tip() -> None:
    """``KinematicChain.reach`` (the placements' lengths added) is at least the tip's
    distance from the root at 2000 random joint values of every finger of both hands and
    of the PUMA's arm, and within a third of the farthest sampled (a bound, not a guess)."""
    from robot_models.registry import load_arm

    chains = [f.chain for h in ("utah_mit", "allegro") for f in load_hand(h).fingers.values()]
    chains.append(load_arm("puma560").chain)
    rng = np.random.default_rng(0)
    for chain in chains:
        Q = rng.uniform(chain.lower, chain.upper, size=(2000, chain.dof))
        far = float(np.linalg.norm(chain.batch_tips(Q), axis=1).max())
        assert far <= chain.reach + 1e-12
        assert chain.reach < 1.5 * far, (chain.tip_frame, chain.reach, far)
