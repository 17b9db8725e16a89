"""The example requests shipped in examples/: the paper's experiments and the Allegro grasps."""

from __future__ import annotations

import sys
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
    """The examples are neither in a source checkout nor installed with the package."""


def examples_dir() -> Path:
    """The examples/ folder: the source checkout's, else the one installed with the package
    (``<prefix>/share/grasp-society/examples``, from pyproject's data-files)."""
    here = Path(__file__).resolve().parent.parent / "examples"
    installed = Path(sys.prefix) / "share" / "grasp-society" / "examples"
    for folder in (here, installed):
        if (folder / f"{EXAMPLE_PLANS[0]}.json").is_file():
            return folder
    raise MissingExamplesError(f"the examples are not installed (looked in {here}, {installed})")
