"""The paper's conditioning measures: joint-limit weight, PCAs, weighted index."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from robot_models.conditioning import conditioning, joint_limit_weight, principal_axes
from robot_models.hand import Hand
from robot_models.spec import parse_spec
from tests.helpers import PLANAR_L1, PLANAR_L2, PLANAR_SPEC, PLANAR_TWO_LINK_URDF

LO = np.array([-0.5, 0.0, -1.0, 0.2])
HI = np.array([0.5, 1.6, 1.0, 2.0])
MID = (LO + HI) / 2


def test_weight_is_one_at_nominal() -> None:
    """W(theta_nom) = 1 for any nominal."""
    assert joint_limit_weight(MID, MID, LO, HI) == pytest.approx(1.0)
    off = LO + 0.3 * (HI - LO)
    assert joint_limit_weight(off, off, LO, HI) == pytest.approx(1.0)


@pytest.mark.parametrize("j", range(4))
@pytest.mark.parametrize("at", ["lower", "upper"])
def test_weight_vanishes_at_limits_with_midrange_nominal(j: int, at: str) -> None:
    """With theta_nom mid-range, (theta - nom)/range = +-1/2 at a limit: cos(2 pi / 4) = 0."""
    q = MID.copy()
    q[j] = LO[j] if at == "lower" else HI[j]
    assert abs(joint_limit_weight(q, MID, LO, HI)) < 1e-15


def test_weight_follows_the_formula_off_centre() -> None:
    """Off-centre nominal: zero at |theta - nom| = range/2, negative beyond (as written)."""
    nom = LO + 0.25 * (HI - LO)
    q = nom.copy()
    q[1] = nom[1] + 0.5 * (HI[1] - LO[1])
    assert abs(joint_limit_weight(q, nom, LO, HI)) < 1e-15
    q[1] = HI[1]  # (0.75)^2 = 0.5625, cos(2 pi 0.5625) < 0
    assert joint_limit_weight(q, nom, LO, HI) == pytest.approx(np.cos(2 * np.pi * 0.5625))
    assert joint_limit_weight(q, nom, LO, HI) < 0


@given(st.lists(st.floats(0, 1), min_size=4, max_size=4))
def test_weight_is_the_product_of_factors(frac: list[float]) -> None:
    """W equals the product of the per-joint cosines, each in [0, 1] for a mid-range nominal."""
    q = LO + np.array(frac) * (HI - LO)
    factors = [np.cos(2 * np.pi * ((q[i] - MID[i]) / (HI[i] - LO[i])) ** 2) for i in range(4)]
    assert all(-1e-12 <= f <= 1 for f in factors)
    assert joint_limit_weight(q, MID, LO, HI) == pytest.approx(np.prod(factors), abs=1e-15)


def test_principal_axes_of_a_known_matrix() -> None:
    """A rotated diagonal J = R diag(3, 2, 1) has PCAs 3 r1, 2 r2, 1 r3 (up to sign)."""
    rng = np.random.default_rng(1)
    R, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    J = R @ np.diag([3.0, 2.0, 1.0]) @ np.eye(3, 4)  # 3 x 4
    sigma, axes = principal_axes(J)
    np.testing.assert_allclose(sigma, [3, 2, 1], atol=1e-12)
    for i, s in enumerate([3.0, 2.0, 1.0]):
        assert abs(abs(axes[:, i] @ R[:, i]) - s) < 1e-12


def test_index_is_weight_times_product_of_singular_values() -> None:
    rng = np.random.default_rng(2)
    J = rng.normal(size=(3, 4))
    q = LO + 0.3 * (HI - LO)
    c = conditioning(J, q, MID, LO, HI)
    assert c.index == pytest.approx(c.weight * np.prod(np.linalg.svd(J, compute_uv=False)))
    np.testing.assert_allclose(c.weighted_axes, c.weight * c.axes)


@pytest.fixture(scope="module")
def planar() -> Hand:
    return Hand(PLANAR_TWO_LINK_URDF, parse_spec(PLANAR_SPEC))  # type: ignore[arg-type]


@pytest.mark.parametrize("q", [(0.3, 0.7), (-1.0, 1.9), (0.0, 0.2), (1.2, 2.4)])
def test_planar_two_link_pcas_against_closed_form(planar: Hand, q: tuple[float, float]) -> None:
    """PCAs of a planar 2-link finger from URDF + Pinocchio equal the closed form."""
    t1, t2 = q
    l1, l2 = PLANAR_L1, PLANAR_L2
    s1, c1, s12, c12 = np.sin(t1), np.cos(t1), np.sin(t1 + t2), np.cos(t1 + t2)
    J = np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])
    tr = l1**2 + 2 * l2**2 + 2 * l1 * l2 * np.cos(t2)
    det = l1 * l2 * np.sin(t2)
    disc = np.sqrt(tr**2 - 4 * det**2)
    sig = np.sqrt([(tr + disc) / 2, (tr - disc) / 2])
    A = J @ J.T  # principal direction angle: tan(2 phi) = 2 A01 / (A00 - A11)
    phi = 0.5 * np.arctan2(2 * A[0, 1], A[0, 0] - A[1, 1])
    u1 = np.array([np.cos(phi), np.sin(phi), 0.0])

    finger = planar.finger("index")
    c = finger.conditioning(np.array(q))
    np.testing.assert_allclose(c.singular_values, [sig[0], sig[1], 0.0], atol=1e-12)
    assert abs(abs(c.axes[:, 0] @ u1) - sig[0]) < 1e-12
    assert abs(c.axes[2, :2]).max() < 1e-12  # both PCAs lie in the plane
    w = np.cos(2 * np.pi * ((t1 - 0.0) / 3.0) ** 2) * np.cos(2 * np.pi * ((t2 - 1.25) / 2.5) ** 2)
    assert c.weight == pytest.approx(w)
    assert c.index == 0.0  # sigma_3 = 0: a planar finger spans no volume
