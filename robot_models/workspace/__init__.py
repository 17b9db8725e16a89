"""The inverse-kinematic workspace model of a finger (paper 2.2.2).

The finger's workspace (palm frame) is cut into cubic bins, 0.25 in (6.35 mm) by default.
For every reachable bin the model records the joint configuration that maximizes the
weighted manipulability index W(theta) prod sigma_i among those whose fingertip lies in the
bin, and that maximum. On top of the bins it gives a smooth scalar field (the binned index
convolved with a Gaussian), its analytic gradient (the Hand Prerogative follows it), and a
lookup from a palm-frame point to the best configuration of its bin, refined until the
fingertip centre hits the point.

* ``model``: ``WorkspaceModel`` (bins, field, gradient, seed, lookup);
* ``builder``: ``build_workspace`` (Sobol sampling, batched refinement, null-space polish);
* ``cache``: ``load_or_build`` (the disk cache, keyed by URDF content, finger, parameters).

The fingertip IK both the builder and the lookup use is ``robot_models.fingertip_ik``.
"""

from robot_models.workspace.builder import BIN_SIZE, BuildParameters, Progress, build_workspace
from robot_models.workspace.cache import (
    FORMAT_VERSION,
    cache_key,
    load_model,
    load_or_build,
    save_model,
)
from robot_models.workspace.model import LookupResult, WorkspaceModel

__all__ = [
    "BIN_SIZE",
    "FORMAT_VERSION",
    "BuildParameters",
    "LookupResult",
    "Progress",
    "WorkspaceModel",
    "build_workspace",
    "cache_key",
    "load_model",
    "load_or_build",
    "save_model",
]
