"""Stepping the scene: the controller before every step; hand-object penetration and
contact force sampled; stability (NaN state, MuJoCo's bad-acceleration warning) and the
wall-time limit checked every 50 steps (a ``StopSimulation`` with a status ends the run).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import mujoco
import numpy as np

from robot_models.arrays import Array
from solvers.society.physics.control import FingerController, FingerPlan
from solvers.society.physics.scene import Scene
from solvers.society.physics.types import SimulationOptions, SimulationStatus

CHUNK = 2  # steps between control updates while targets move (approach, close, squeeze)
HOLD_CHUNK = 5  # steps between them while the targets stand still (settle, pushes)
CHECK = 50  # steps between the stability and wall-time checks


class StopSimulation(Exception):  # noqa: N818 (a stop, not an error)
    def __init__(self, status: SimulationStatus, message: str) -> None:
        super().__init__(message)
        self.status: SimulationStatus = status
        self.message = message


def rotation_angle(q: Array, q0: Array) -> float:
    """The angle [rad] between two unit quaternions (w, x, y, z)."""
    return float(2.0 * math.acos(min(1.0, abs(float(np.dot(q, q0))))))


class Runner:
    def __init__(
        self,
        scene: Scene,
        plans: list[FingerPlan],
        options: SimulationOptions,
        holds: dict[str, Array] | None = None,
    ):
        self.s, self.o = scene, options
        self.plans = {p.name: p for p in plans}
        handles = {n: (f.dofs, f.qpos, f.site) for n, f in scene.fingers.items()}
        self.ctrl = FingerController(scene.model, scene.data, handles, self.plans, holds)
        self.deadline = time.perf_counter() + options.wall_time_limit
        self.steps = 0
        ng = scene.model.ngeom
        self.is_obj = np.zeros(ng, bool)
        self.is_obj[list(scene.object_geoms)] = True
        self.finger_of = np.full(ng, -1)
        self.names = list(self.plans)
        for i, n in enumerate(self.names):
            self.finger_of[list(scene.fingers[n].tip_geoms)] = i  # guarded moves feel these
        self.is_hand = np.zeros(ng, bool)
        self.is_hand[list(scene.hand_geoms)] = True
        self.penetration = 0.0
        self.force = 0.0
        self.T = np.eye(4)

    def touching(self) -> set[str]:
        d = self.s.data
        g = d.contact.geom[: d.ncon]
        out = set()
        for a, b in g:
            if self.is_obj[a] and self.finger_of[b] >= 0:
                out.add(self.names[self.finger_of[b]])
            elif self.is_obj[b] and self.finger_of[a] >= 0:
                out.add(self.names[self.finger_of[a]])
        return out

    def _measure(self) -> None:
        d = self.s.data
        n = d.ncon
        if n == 0:
            return
        g = d.contact.geom[:n]
        mask = (self.is_obj[g[:, 0]] & self.is_hand[g[:, 1]]) | (
            self.is_obj[g[:, 1]] & self.is_hand[g[:, 0]]
        )
        if not mask.any():
            return
        self.penetration = max(self.penetration, float(-d.contact.dist[:n][mask].min()))
        adr = d.contact.efc_address[:n][mask]
        adr = adr[adr >= 0]
        if adr.size:
            self.force = max(self.force, float(np.abs(d.efc_force[adr]).max()))

    def step(
        self,
        n: int,
        targets: Callable[[int], dict[str, Array]],
        posture: dict[str, Array],
        palm: Callable[[int], Array] | None = None,
        after: Callable[[], bool] | None = None,
        chunk: int = CHUNK,
    ) -> None:
        """``n`` steps, the controls (targets at the step index, the palm pose) updated
        every ``chunk`` steps; ``after`` (called then too) returning True ends it early."""
        m, d = self.s.model, self.s.data
        i = 0
        while i < n:
            if palm is not None:
                self.T = palm(i)
                self.s.set_palm_pose(self.T)
            self.ctrl.apply(targets(i), posture)
            k = min(chunk, n - i)
            before = self.steps
            mujoco.mj_step(m, d, k)
            i += k
            self.steps += k
            self._measure()
            if self.steps // CHECK != before // CHECK:
                self._check()
            if after is not None and after():
                return

    def _check(self) -> None:
        d = self.s.data
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            raise StopSimulation("unstable", "the simulation diverged (NaN state)")
        if d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
            raise StopSimulation("unstable", "MuJoCo reported bad accelerations")
        if time.perf_counter() > self.deadline:
            limit = self.o.wall_time_limit
            raise StopSimulation("time_limit", f"the wall-time limit of {limit} s")

    def x(self, name: str) -> Array:
        """The finger's contact point in the palm frame."""
        R, p = self.T[:3, :3], self.T[:3, 3]
        centre = R.T @ (self.s.data.site_xpos[self.s.fingers[name].site] - p)
        return np.asarray(centre + self.plans[name].offset)

    def object_pose(self) -> tuple[Array, Array]:
        b = self.s.object_body
        return self.s.data.xpos[b].copy(), self.s.data.xquat[b].copy()
