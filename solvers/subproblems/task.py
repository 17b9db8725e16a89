"""The task (paper 2.2.3): stability magnitudes Omega_R plus anticipated loads Omega_T.

The task set holds, for every degree of freedom i with Omega_R,i > 0, the two wrenches
Omega_T +- Omega_R,i e_i (stability in both senses on top of the anticipated load), or just
Omega_T when every Omega_R,i is 0. Wrenches are [force; torque / torque_scale] in the
object frame; a task given in the world frame is rotated into it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from solvers.errors import DegenerateTaskError, SubproblemError


@dataclass(frozen=True)
class TaskSet:
    wrenches: Array  # (K, 6), object frame

    @property
    def size(self) -> int:
        return int(self.wrenches.shape[0])


def task_set(
    stability: ArrayLike,
    anticipated: ArrayLike = (0, 0, 0, 0, 0, 0),
    R_object_world: ArrayLike | None = None,
) -> TaskSet:
    """The task set; ``R_object_world`` rotates a world-frame task into the object frame."""
    omega_r = np.asarray(stability, dtype=float)
    omega_t = np.asarray(anticipated, dtype=float)
    if omega_r.shape != (6,) or omega_t.shape != (6,):
        raise SubproblemError("stability and anticipated must have 6 entries each")
    if not (np.all(np.isfinite(omega_r)) and np.all(np.isfinite(omega_t))):
        raise SubproblemError("task entries must be finite")
    if np.any(omega_r < 0):
        raise SubproblemError("stability magnitudes must be >= 0")
    if R_object_world is not None:
        R = np.asarray(R_object_world, dtype=float)
        omega_t = np.concatenate([R @ omega_t[:3], R @ omega_t[3:]])
    rows = []
    for i in np.flatnonzero(omega_r > 0):
        e = np.zeros(6)
        e[i] = omega_r[i]
        if R_object_world is not None:
            e = np.concatenate([R @ e[:3], R @ e[3:]])
        rows += [omega_t + e, omega_t - e]
    if not rows:
        if not np.any(omega_t != 0):
            raise DegenerateTaskError("the task is empty: every stability magnitude and load is 0")
        rows = [omega_t]
    return TaskSet(np.array(rows))
