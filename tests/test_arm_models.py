"""Arms: the PUMA 560 against its DH model; PUMA, Panda and UR5 Jacobians and conditioning."""

from __future__ import annotations

import numpy as np
import pytest

from robot_models.arm import Arm
from tests.helpers import numerical_jacobian

# Corke & Armstrong-Helouvry standard DH: (d, a, alpha)
PUMA_DH = [
    (0.0, 0.0, np.pi / 2),
    (0.0, 0.4318, 0.0),
    (0.15005, 0.0203, -np.pi / 2),
    (0.4318, 0.0, np.pi / 2),
    (0.0, 0.0, -np.pi / 2),
    (0.0, 0.0, 0.0),
]


def dh(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Standard DH: Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha)."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def _random_q(arm: Arm, rng) -> np.ndarray:
    lo = np.maximum(arm.lower, -np.pi)
    hi = np.minimum(arm.upper, np.pi)
    return lo + rng.uniform(0.05, 0.95, arm.dof) * (hi - lo)


def test_puma_flange_equals_dh_product(puma: Arm) -> None:
    """T_base_flange from the URDF equals A1 ... A6 of the standard DH table, anywhere."""
    rng = np.random.default_rng(0)
    for q in [np.zeros(6), *(_random_q(puma, rng) for _ in range(25))]:
        T = np.eye(4)
        for qi, (d, a, al) in zip(q, PUMA_DH, strict=True):
            T = T @ dh(qi, d, a, al)
        np.testing.assert_allclose(puma.flange_pose(q), T, atol=1e-12)


def test_puma_zero_configuration(puma: Arm) -> None:
    """At q = 0 the flange is at (a2 + a3, -d3, d4) with the DH zero orientation."""
    T = puma.flange_pose(np.zeros(6))
    np.testing.assert_allclose(T[:3, 3], [0.4318 + 0.0203, -0.15005, 0.4318], atol=1e-12)


def test_puma_joint_limits(puma: Arm) -> None:
    """Joint limits of Corke's model, in radians."""
    deg = np.pi / 180
    np.testing.assert_allclose(
        puma.lower, np.array([-160, -45, -225, -110, -100, -266]) * deg, atol=1e-5
    )
    np.testing.assert_allclose(puma.upper, np.array([160, 225, 45, 170, 100, 266]) * deg, atol=1e-5)


def _angular_fd(arm: Arm, q: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    R0 = arm.flange_pose(q)[:3, :3]
    cols = []
    for j in range(arm.dof):
        e = np.zeros(arm.dof)
        e[j] = eps
        dR = (arm.flange_pose(q + e)[:3, :3] - arm.flange_pose(q - e)[:3, :3]) / (2 * eps)
        W = dR @ R0.T  # skew(omega)
        cols.append([W[2, 1], W[0, 2], W[1, 0]])
    return np.array(cols).T


def test_arm_jacobian_matches_finite_differences(any_arm: Arm) -> None:
    """Rows [v; w] of the flange Jacobian in base axes, against numerical derivatives."""
    rng = np.random.default_rng(1)
    for _ in range(4):
        q = _random_q(any_arm, rng)
        J = any_arm.jacobian(q)
        assert J.shape == (6, any_arm.dof)
        Jv = numerical_jacobian(lambda x: any_arm.flange_pose(x)[:3, 3], q)
        np.testing.assert_allclose(J[:3], Jv, atol=1e-8)
        np.testing.assert_allclose(J[3:], _angular_fd(any_arm, q), atol=1e-8)


def test_arm_conditioning(any_arm: Arm) -> None:
    """Six singular values, W in [-1, 1], index = W prod sigma, W = 1 at nominal."""
    q = any_arm.nominal
    c = any_arm.conditioning(q)
    assert c.singular_values.shape == (6,)
    assert c.weight == pytest.approx(1.0)
    assert c.index == pytest.approx(c.weight * np.prod(c.singular_values))
    assert np.all(np.diff(c.singular_values) <= 1e-15)


def test_arm_chains() -> None:
    """Panda: the 7 arm joints only (gripper outside the chain); UR5: 6 joints to tool0."""
    from robot_models.registry import load_arm

    panda = load_arm("panda")
    assert panda.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    ur5 = load_arm("ur5")
    assert ur5.joint_names == (
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    )
