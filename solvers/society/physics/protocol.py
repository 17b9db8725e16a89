"""The Actuation agent's sequence in physics and the disturbance protocol.

hand open (pre-grasp joints; the object held by a weld at its pose) -> the palm from the
approach pose (backed off along its -x axis) to the hand pose -> close: each fingertip a
guarded move from its pre-grasp point through its contact site, stopping at the first
touch -> squeeze: the targets ramp to the packets' x_cmd -> the weld is released and the
grasp settles under gravity -> from that settled state, in turn, a push of
``push_acceleration`` times the mass along +x, -x, +y, -y, +z, -z (world) for ``push_time``.
The largest displacement and rotation during a push, from the settled pose, decide whether
it held.
"""

from __future__ import annotations

import itertools
import math
import time

import mujoco
import numpy as np

from robot_models.arrays import Array
from solvers.society.physics.control import FingerPlan
from solvers.society.physics.runner import HOLD_CHUNK, Runner, StopSimulation, rotation_angle
from solvers.society.physics.scene import Scene
from solvers.society.physics.types import (
    DEXGRASPBENCH_DISPLACEMENT,
    DIRECTIONS,
    DirectionResult,
    SimulationOptions,
    SimulationResult,
    SimulationStatus,
)

GUARD_OVERTRAVEL = 0.01  # [m] a guarded move goes this far past the planned contact
HOLD_TIME = 0.1  # [s] after the approach and after the squeeze


def _steps(t: float, dt: float) -> int:
    return max(1, round(t / dt))


def _length(path: tuple[Array, ...]) -> float:
    return float(sum(np.linalg.norm(b - a) for a, b in itertools.pairwise(path)))


def _along(path: tuple[Array, ...], s: float) -> Array:
    """The point ``s`` [m] along the polyline ``path`` (its end beyond it)."""
    for a, b in itertools.pairwise(path):
        step = float(np.linalg.norm(b - a))
        if s <= step:
            return np.asarray(a + (b - a) * (s / max(step, 1e-12)))
        s -= step
    return np.asarray(path[-1])


class Sequence:
    """One run: the phases in order, then the six pushes from one saved settled state."""

    def __init__(
        self,
        scene: Scene,
        plans: list[FingerPlan],
        T_world_palm: Array,
        options: SimulationOptions,
        holds: dict[str, Array] | None,
    ) -> None:
        self.t0 = time.perf_counter()
        self.s, self.o, self.plans = scene, options, plans
        self.r = Runner(scene, plans, options, holds)
        self.T = np.asarray(T_world_palm, float)
        back = np.eye(4)
        back[0, 3] = -options.approach_distance
        # free fingertips have no palm to move
        self.T_app = self.T if scene.mocap is None else self.T @ back
        d = scene.data
        for p in plans:
            d.qpos[scene.fingers[p.name].qpos] = p.q_pre
        for name, q in (holds or {}).items():
            d.qpos[scene.fingers[name].qpos] = q
        self.r.T = self.T_app
        scene.set_palm_pose(self.T_app)
        mujoco.mj_forward(scene.model, d)
        self.pose0 = self.r.object_pose()
        self.q_pre = {p.name: p.q_pre for p in plans}
        self.q_ref = {p.name: p.q_ref for p in plans}
        self.pre = {p.name: p.preshape for p in plans}
        self.cmd = {p.name: p.x_cmd for p in plans}
        self.touched: list[str] = []
        self.offsets: list[tuple[str, float]] = []  # each touch's distance from its site
        self.directions: list[DirectionResult] = []
        self.settle = (math.nan, math.nan)
        self.hold_n = _steps(HOLD_TIME, options.timestep)

    def approach(self) -> None:
        n = _steps(self.o.approach_time, self.o.timestep)
        T, A = self.T, self.T_app

        def palm(i: int) -> Array:
            Ti = T.copy()
            Ti[:3, 3] = A[:3, 3] + min(1.0, (i + 1) / n) * (T[:3, 3] - A[:3, 3])
            return Ti

        self.r.step(n + self.hold_n, lambda i: self.pre, self.q_pre, palm)

    def close(self) -> dict[str, Array]:
        """Guarded moves; the targets where they stopped (or ended, untouched). Each target
        runs from the pre-grasp point to ``close_lead`` off the site along its normal; the
        targets wait there ``close_dwell`` after the last arrives (the fingers' joint
        damping lets a fingertip lag its moving target by millimetres); then each runs
        along its normal through the site (``GUARD_OVERTRAVEL`` past it): the fingertip
        meets the object where it was planned to, not early on an oblique path."""
        o, site = self.o, {p.name: p.contact for p in self.plans}
        legs = {}
        for p in self.plans:
            normal = -p.offset / max(1e-12, float(np.linalg.norm(p.offset)))  # outward
            lead = p.contact + o.close_lead * normal
            legs[p.name] = ((self.pre[p.name], lead), (lead, p.contact - GUARD_OVERTRAVEL * normal))
        stopped: dict[str, Array] = {}
        reach = max(_length(first) for first, _ in legs.values())
        t_final = reach / o.close_speed + o.close_dwell  # [s] when the last legs start

        def targets(i: int) -> dict[str, Array]:
            t = (i + 1) * o.timestep
            out = {}
            for n, (first, last) in legs.items():
                if n in stopped:
                    out[n] = stopped[n]
                elif t < t_final:
                    out[n] = _along(first, t * o.close_speed)
                else:
                    out[n] = _along(last, (t - t_final) * o.close_speed)
            return out

        def guard() -> bool:
            for n in self.r.touching():
                if n not in stopped:
                    stopped[n] = self.r.x(n)
                    self.touched.append(n)
                    self.offsets.append((n, float(np.linalg.norm(stopped[n] - site[n]))))
            return len(stopped) == len(legs)

        final = max(_length(last) for _, last in legs.values())
        n = _steps(t_final + final / o.close_speed, o.timestep) + self.hold_n
        self.r.step(n, targets, self.q_ref, after=guard)
        return targets(n)

    def squeeze(self, start: dict[str, Array]) -> None:
        """The targets ramp from where each finger stopped to its x_cmd; anchored at the
        touch (the default), x_cmd moves with the touch's offset from the planned site.
        From here on the fingers are damped at the grip's ratio (``hold_damping_ratio``)."""
        ns = _steps(self.o.squeeze_time, self.o.timestep)
        self.r.ctrl.set_damping(self.s.mass, self.o.hold_damping_ratio)
        if self.o.anchor == "touch":
            site = {p.name: p.contact for p in self.plans}
            self.cmd = {
                n: start[n] + (x - site[n]) if n in self.touched else x for n, x in self.cmd.items()
            }
        cmd = self.cmd

        def targets(i: int) -> dict[str, Array]:
            a = min(1.0, (i + 1) / ns)
            return {n: start[n] + a * (cmd[n] - start[n]) for n in cmd}

        self.r.step(ns + self.hold_n, targets, self.q_ref)

    def release_and_settle(self) -> tuple[Array, Array]:
        self.s.data.eq_active[self.s.weld] = 0
        n = _steps(self.o.settle_time, self.o.timestep)
        self.r.step(n, lambda i: self.cmd, self.q_ref, chunk=HOLD_CHUNK)
        p, q = self.r.object_pose()
        self.settle = (float(np.linalg.norm(p - self.pose0[0])), rotation_angle(q, self.pose0[1]))
        return p, q

    def push(
        self, label: str, u: tuple[float, float, float], settled: tuple[Array, Array]
    ) -> DirectionResult:
        """One push from the current (settled) state: its direction's result."""
        d, r, o = self.s.data, self.r, self.o
        p_s, q_s = settled
        worst = [0.0, 0.0]
        d.xfrc_applied[self.s.object_body, :3] = o.push_acceleration * self.s.mass * np.array(u)
        pen0, f0 = r.penetration, r.force
        r.penetration, r.force = 0.0, 0.0

        def track() -> bool:
            p, q = r.object_pose()
            worst[0] = max(worst[0], float(np.linalg.norm(p - p_s)))
            worst[1] = max(worst[1], rotation_angle(q, q_s))
            return False

        try:
            n = _steps(o.push_time, o.timestep)
            r.step(n, lambda i: self.cmd, self.q_ref, after=track, chunk=HOLD_CHUNK)
        finally:
            d.xfrc_applied[self.s.object_body, :3] = 0.0
        rot_ok = o.max_rotation is None or worst[1] <= o.max_rotation
        result = DirectionResult(
            label,
            worst[0],
            worst[1],
            bool(worst[0] <= o.max_displacement and rot_ok),
            bool(worst[0] <= DEXGRASPBENCH_DISPLACEMENT),
            r.penetration,
            r.force,
        )
        r.penetration, r.force = max(pen0, r.penetration), max(f0, r.force)
        return result

    def result(self, status: SimulationStatus, message: str) -> SimulationResult:
        m = self.s.model
        return SimulationResult(
            status,
            message,
            tuple(self.directions),
            self.settle[0],
            self.settle[1],
            tuple(self.touched),
            tuple(self.offsets),
            self.r.penetration,
            self.r.force,
            self.r.steps * self.o.timestep,
            time.perf_counter() - self.t0,
            mass=self.s.mass,
            friction=float(m.geom_friction[min(self.s.object_geoms)][0]),
            timestep=self.o.timestep,
            commanded_force=all(p.force is not None for p in self.plans),
            final_object_pose=np.concatenate(self.r.object_pose()),
        )


def run(
    scene: Scene,
    plans: list[FingerPlan],
    T_world_palm: Array,
    options: SimulationOptions,
    holds: dict[str, Array] | None = None,
) -> SimulationResult:
    """The sequence and the pushes; every outcome is a result with a status. ``holds``:
    fingers without a site and the joints they keep (a joint PD)."""
    seq = Sequence(scene, plans, T_world_palm, options, holds)
    m, d = scene.model, scene.data
    try:
        seq.approach()
        seq.squeeze(seq.close())
        settled = seq.release_and_settle()
        kind = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.empty(mujoco.mj_stateSize(m, kind))
        mujoco.mj_getState(m, d, state, kind)
        for label, u in DIRECTIONS:
            mujoco.mj_setState(m, d, state, kind)
            mujoco.mj_forward(m, d)
            seq.directions.append(seq.push(label, u, settled))
    except StopSimulation as stop:
        return seq.result(stop.status, stop.message)
    missing = [p.name for p in plans if p.name not in seq.touched]
    note = f"; fingers that never touched: {', '.join(missing)}" if missing else ""
    if seq.settle[0] > options.max_displacement:
        return seq.result("dropped", f"the object moved {seq.settle[0]:.3g} m settling{note}")
    if all(x.held for x in seq.directions):
        return seq.result("held", f"held in all {len(seq.directions)} directions{note}")
    bad = ", ".join(x.direction for x in seq.directions if not x.held)
    return seq.result("slipped", f"not held under the push along {bad}{note}")
