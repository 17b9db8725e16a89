"""The shared state model of the Manipulation Society (paper 2.1, bottom level).

The geometry of the hand-object system: the object (a surface with its pose), the contact
sites (which finger, where on the surface, whether fixed), the hand frame T_world_palm and
the fingers' joint configurations. Agents read the whole state and return a new one in
which only their own part changed (the Object Prerogative the sites, the Hand Prerogative
the hand frame and joints); states are immutable values.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from robot_models.arrays import Array
from robot_models.surfaces.base import Surface, SurfacePoint


@dataclass(frozen=True)
class Site:
    """A contact site: the finger that holds it (None without a hand), its surface point
    (object frame), and whether the request fixed it."""

    finger: str
    point: SurfacePoint
    fixed: bool = False


@dataclass(frozen=True)
class GraspState:
    surface: Surface
    sites: tuple[Site, ...]
    T_world_palm: Array | None = None  # None: no hand (object-only)
    joints: dict[str, Array] = field(default_factory=dict)  # finger -> q

    def with_sites(self, sites: tuple[Site, ...]) -> GraspState:
        return replace(self, sites=sites)

    def with_hand(self, T_world_palm: Array, joints: dict[str, Array]) -> GraspState:
        return replace(self, T_world_palm=T_world_palm, joints=joints)

    @property
    def has_hand(self) -> bool:
        return self.T_world_palm is not None

    def site_world(self, i: int) -> tuple[Array, Array]:
        """World position and outward normal of site i."""
        sp = self.sites[i].point
        R = self.surface.pose[:3, :3]
        return self.surface.to_world(sp.position), R @ sp.normal
