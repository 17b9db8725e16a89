"""Sites on an edge of the object: where a fingertip would roll off its site.

A site is on an edge when the surface does not carry on for ``EDGE_RADIUS`` [m] around it
within ``EDGE_DEPTH`` [m] of its tangent plane (``Surface.flat_around``): a box's edge, a
cylinder's rim, a bump sharper than a sphere of about 8.5 mm. A fingertip touches a few mm
off its site (the close's offsets, docs/physics.md) and there rolls over the edge: on real
meshes (a milk carton, a bottle's hull) such plans dropped in physics.
"""

from __future__ import annotations

from robot_models.surfaces import Surface
from robot_models.surfaces.base import SurfacePoint

EDGE_RADIUS = 0.004
EDGE_DEPTH = 0.001


def on_edge(surface: Surface, point: SurfacePoint) -> bool:
    """Whether the object-frame surface point is on an edge of ``surface``."""
    return not surface.flat_around(point, EDGE_RADIUS, EDGE_DEPTH)
