"""Stored object meshes on the wire: the upload's spec and what is served about one."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from schemas.common import Name, WireModel

Scale = Annotated[float, Field(gt=0, le=1e3, allow_inf_nan=False)]
Mass = Annotated[float, Field(ge=0, le=1000, allow_inf_nan=False)]
Density = Annotated[float, Field(gt=0, le=1e5, allow_inf_nan=False)]


class ObjectUpload(WireModel):
    """The JSON spec beside an uploaded mesh: its name (the rule of every name), the scale
    from its file's units to metres, its mass [kg] or density [kg/m^3] (at most one;
    neither: weightless unless a request gives one), and what to do if it is open
    (``close``: close its holes where safe, else refuse; ``convex_hull``: plan on its hull)."""

    name: Name
    scale: Scale = 1.0
    mass: Mass | None = None
    density: Density | None = None
    repair: Literal["close", "convex_hull"] = "close"

    @model_validator(mode="after")
    def _mass_or_density(self) -> ObjectUpload:
        if self.mass is not None and self.density is not None:
            raise ValueError("give an object's mass or its density, not both")
        return self


class ObjectInfo(WireModel):
    """A stored object: its mesh as checked and centred (object frame: the file's axes in
    metres, origin at the centre of mass)."""

    name: str
    source: Literal["uploaded", "file"]
    file_type: Literal["stl", "obj", "ply", "glb"]
    scale: float
    vertices: int
    faces: int
    bodies: int  # closed bodies in the file (V-HACD pieces, say)
    volume: float  # [m^3]
    extents: list[float]  # [m] the bounding box's sides, object axes
    centre: list[float]  # [m] the centre of mass in the file's frame, scaled
    mass: float | None  # [kg]
    convex_hull: bool  # planned on its convex hull
    repairs: list[str]  # what loading changed, in words
