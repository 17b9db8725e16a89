"""Analytic object surfaces with a pose: cylinder, sphere, ellipsoid, rounded box."""

from robot_models.surfaces.base import Surface, SurfacePoint
from robot_models.surfaces.box import RoundedBox
from robot_models.surfaces.cylinder import PAPER_RADIUS, Cylinder
from robot_models.surfaces.ellipsoid import Ellipsoid
from robot_models.surfaces.sphere import Sphere

__all__ = [
    "PAPER_RADIUS",
    "Cylinder",
    "Ellipsoid",
    "RoundedBox",
    "Sphere",
    "Surface",
    "SurfacePoint",
]
