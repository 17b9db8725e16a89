"""The example requests shipped in examples/: the paper's experiments and the Allegro grasps."""

from __future__ import annotations

from pathlib import Path

EXAMPLE_PLANS = (
    "fig4_two_sites",
    "fig5_index_isotropic",
    "fig6_index_minus_y",
    "fig7_four_fingers",
    "fig7_three_fingers",
    "fig7_thumb_index",
    "allegro_sphere",
    "allegro_cylinder",
)


class MissingExamplesError(FileNotFoundError):
    """The examples/ folder is not installed (it ships with a source checkout only)."""


def examples_dir() -> Path:
    """The examples/ folder of the source checkout."""
    here = Path(__file__).resolve().parent.parent / "examples"
    if not here.is_dir():
        raise MissingExamplesError("the examples/ folder is not here: run from a source checkout")
    return here
