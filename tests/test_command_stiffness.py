"""The packets' per-contact tangential stiffness (solvers/society/commands.py)."""

from __future__ import annotations

import numpy as np
import pytest

from robot_models.surfaces.box import RoundedBox
from robot_models.surfaces.cylinder import Cylinder
from robot_models.surfaces.sphere import Sphere
from solvers.society.commands import (
    contact_curvature,
    rolling_loss,
    tangent_stiffness,
)


def test_command_curvature_from_the_shape_operator() -> None:
    """kappa = 1 / R: a sphere's radius, a cylinder's side radius, a box face's 0."""
    assert contact_curvature(Sphere(0.04).project([0.1, 0.02, 0.03]).shape_operator) == (
        pytest.approx(1 / 0.04)
    )
    side = Cylinder(0.05, 0.2).project([0.2, 0.0, 0.01])
    assert contact_curvature(side.shape_operator) == pytest.approx(1 / 0.05)
    face = RoundedBox([0.05, 0.04, 0.03], 0.005).project([0.2, 0.0, 0.0])
    assert contact_curvature(face.shape_operator) == pytest.approx(0.0, abs=1e-12)


def test_command_tangent_stiffness_rule() -> None:
    """k_t = max(300, 2 f_n / (R + r)); a plane (kappa 0) or a concave patch loses nothing."""
    R, r = 0.02, 0.01
    assert rolling_loss(3.0, 1 / R, r) == pytest.approx(3.0 / (R + r))
    assert tangent_stiffness(6.0, 1 / R, r) == pytest.approx(2 * 6.0 / (R + r))
    assert tangent_stiffness(3.0, 1 / R, r) == 300.0  # 2 f_n / (R + r) = 200 N/m < 300
    assert tangent_stiffness(30.0, 0.0, r) == 300.0
    assert tangent_stiffness(30.0, -10.0, r) == 300.0
    assert np.isfinite(tangent_stiffness(-3.0, 1 / R, r))  # the sign of f_n does not matter
