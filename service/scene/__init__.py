"""A plan's 3D scene as binary glTF (``scene_glb``), for ``GET /v1/plans/{id}/scene.glb``,
the viewer page and ``grasp-society plan --scene``."""

from service.scene.build import NO_GEOMETRY, scene_glb, scene_of
from service.scene.shapes import object_mesh

__all__ = ["NO_GEOMETRY", "object_mesh", "scene_glb", "scene_of"]
