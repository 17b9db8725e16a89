"""Starts where the fingers meet the object as the hand closes around it.

The nearest-surface-point start puts every site on the side of the object the fingertips
happen to face, so the sites rarely oppose each other (the Utah/MIT hand's four fingers all
on the cylinder's near half). This search does what a hand does: from a hand pose, each
finger closes from an open pre-shape and its site is where its fingertip first touches the
object. A finger's closing sweep runs between its joint limits in either sense, its first
joint (the abduction, or the thumb's rotation) held at nominal; where that sweep misses the
object, the first joint is held at the next of its quarter points between the limits
(nearest nominal first) until one touches with the fingertip (a sweep on which the distal
link, e.g. the Allegro's box, 13.75 mm half-wide beside its 12 mm fingertip sphere, meets
the object first does not count). Of the sweeps that touch, the combination
chosen is the one whose contact normals cancel best (sum_i n_i smallest: opposing sites, the
virtual fingers of Arbib et al.) among those that keep the hand out of the object.

Hand poses tried: the automatic pose (the palm facing the object's -x side) at several
depths, each shifted across the palm (along its z axis, where the thumb opposes the fingers)
by fractions of the object's extent, and, when asked, the same poses rolled about the
approach axis (``starts``: the second round, for grips that must hold a push). Every start
found is scored (``starts``); the Conditioning agent plans from the best few and keeps the
best plan. Deterministic.
"""

from __future__ import annotations

import itertools
import math
import weakref
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace

import numpy as np

from robot_models.arrays import Array
from robot_models.hand import Hand
from robot_models.surfaces.base import Projection, SurfacePoint
from solvers.society.clearance import DISTAL_TOLERANCE, HandClearance
from solvers.society.holding import HandSites
from solvers.society.initial_state import auto_hand_pose, park_idle, rolled_pose
from solvers.society.plan import PlanProblem
from solvers.society.state import GraspState, Site

DEPTHS = (1.0, 0.6, 0.3, 0.15, 0.0)  # automatic-pose depths tried (see ``auto_hand_pose``)
SHIFTS = (-0.4, -0.2, 0.0, 0.2, 0.4)  # across the palm, in units of the object's extent
SWEEP_STEPS = 40  # joint-space steps of a closing sweep
SPREADS = 5  # first-joint values a sweep may hold: its limits' quarter points (and nominal)
MAX_PENETRATION = 0.002  # [m] the deepest a start's links may sit in the object
# The combinations of the fingers' touches (up to two per finger) are looped over in Python
# up to this many (every real hand: 2^12); above it they are ranked in one array pass (up
# to RANKED_COMBINATIONS: 20 fingers), beyond that found by coordinate descent.
EXHAUSTIVE_COMBINATIONS = 4096
RANKED_COMBINATIONS = 2**20
TIE = 1e-9  # the ranked pass re-scans combinations this close to its choice exactly


@dataclass(frozen=True)
class Touch:
    """Where a finger's fingertip first meets the object along one closing sweep: the
    surface point nearest the fingertip's centre (its normal at once, the whole point when
    asked: the choice compares normals, only the chosen's points are needed) and the joints."""

    projection: Projection  # object frame
    q: Array  # the finger's joints at the touch

    @property
    def point(self) -> SurfacePoint:
        return self.projection.point

    @property
    def normal(self) -> Array:
        return self.projection.normal


Combination = tuple[Touch, ...]  # one touch per finger, in the problem's finger order
Sweep = tuple[Array, Array, Array]  # a closing sweep's joints (k, n), fingertips (k, 3) and
# fingertip orientations (k, 3, 3), palm frame
Sweeps = tuple[tuple[Sweep, ...], tuple[Sweep, ...]]  # per sense, by first-joint value


_SWEEPS: weakref.WeakKeyDictionary[Hand, dict[str, Sweeps]] = weakref.WeakKeyDictionary()


def closing_sweeps(hand: Hand, finger: str) -> Sweeps:
    """The finger's closing sweeps in each sense (lower -> upper, upper -> lower), one per
    first-joint value (nominal first, then the quarter points of its range nearest nominal
    first), and their fingertip frames in the palm frame: one kinematics pass, the same for
    every hand pose, made once per hand and finger (read-only arrays)."""
    per_hand = _SWEEPS.setdefault(hand, {})
    if finger not in per_hand:
        per_hand[finger] = _sweeps(hand, finger)
    return per_hand[finger]


def _sweeps(hand: Hand, finger: str) -> Sweeps:
    f = hand.finger(finger)
    spread = np.linspace(f.lower[0], f.upper[0], SPREADS)
    firsts = [f.nominal[0], *sorted(spread, key=lambda a: abs(a - f.nominal[0]))]
    firsts = [a for k, a in enumerate(firsts) if all(abs(a - b) > 1e-9 for b in firsts[:k])]
    out = []
    for start, end in ((f.lower, f.upper), (f.upper, f.lower)):
        sense = []
        for first in firsts:
            a, b = start.copy(), end.copy()
            a[0] = b[0] = first
            Q = a + np.linspace(0.0, 1.0, SWEEP_STEPS + 1)[:, None] * (b - a)
            tips, R, _ = f.chain.batch_kinematics(Q)
            for a in (Q, tips, R):
                a.setflags(write=False)
            sense.append((Q, tips, R))
        out.append(tuple(sense))
    return out[0], out[1]


def closing_touches(
    hand: Hand,
    finger: str,
    problem: PlanProblem,
    T_world_palm: Array,
    sweeps: Sweeps | None = None,
    clearance: HandClearance | None = None,
) -> list[Touch]:
    """The touches of ``finger`` closing in either sense from the hand pose (0, 1 or 2: per
    sense, the first sweep whose fingertip touches); ``sweeps``: its ``closing_sweeps``,
    when already computed. With ``clearance``, a sweep on which the finger's distal link
    (its collision geometry beside the fingertip sphere) meets the object before the
    fingertip gives no touch: the hand would hold the object there with the link, not with
    the fingertip the plan puts the contact on."""
    f = hand.finger(finger)
    surface = problem.surface
    R, p = T_world_palm[:3, :3], T_world_palm[:3, 3]
    T_object = surface.pose
    touches = []
    for sense in sweeps or closing_sweeps(hand, finger):
        # Every sweep's fingertips in the object frame at once, then each sweep's first touch.
        palm = np.stack([palm_tips for _, palm_tips, _ in sense])
        tips_all = (palm.reshape(-1, 3) @ R.T + p - T_object[:3, 3]) @ T_object[:3, :3]
        tips_all = tips_all.reshape(palm.shape)
        hits = surface.first_within_each(tips_all, f.tip_radius)
        for (Q, palm_tips, palm_R), tips, hit in zip(sense, tips_all, hits, strict=True):
            if hit is not None and hit[0] > 0:  # a sweep that starts inside is no opening
                k = hit[0]
                if clearance is not None:
                    d_tip = hit[1] - f.tip_radius
                    T_palm_tip = np.eye(4)
                    T_palm_tip[:3, :3], T_palm_tip[:3, 3] = palm_R[k], palm_tips[k]
                    d_link = clearance.distal(T_world_palm, surface, finger, T_palm_tip)
                    if d_link < d_tip - DISTAL_TOLERANCE:
                        continue  # the distal link touches first: no fingertip touch here
                touches.append(Touch(surface.projection(tips[k]), Q[k]))
                break
    return touches


def closing_state(
    problem: PlanProblem,
    hand: Hand,
    clearance: HandClearance | None,
    T_world_palm: Array,
    sweeps: dict[str, Sweeps] | None = None,
) -> GraspState | None:
    """The sites where the hand, closing from ``T_world_palm``, meets the object: the
    clear combination of sweeps with the best-cancelling normals, or None."""
    pre = sweeps or {}
    touches = [
        closing_touches(hand, n, problem, T_world_palm, pre.get(n), clearance)
        for n in problem.fingers
    ]
    if any(not t for t in touches):
        return None
    # The idle fingers' parking depends on the hand pose alone: found once for every combination.
    nominal = {n: hand.finger(n).nominal for n in problem.fingers}
    parked = park_idle(problem, GraspState(problem.surface, (), T_world_palm, nominal), clearance)
    idle = {n: q for n, q in parked.joints.items() if n not in nominal}

    holding = set(problem.fingers)

    def joints_of(combo: Combination) -> dict[str, Array]:
        return {**{n: t.q for n, t in zip(problem.fingers, combo, strict=True)}, **idle}

    def clear(combo: Combination) -> bool:
        if clearance is None:
            return True
        least = clearance.minimum_at(T_world_palm, problem.surface, joints_of(combo), holding)
        return least >= -MAX_PENETRATION

    if math.prod(map(len, touches)) > EXHAUSTIVE_COMBINATIONS:
        chosen = _ranked_combination(touches, clear)
    else:
        chosen = _least_clear(itertools.product(*touches), clear)
    if chosen is None:
        return None
    sites = tuple(
        Site(n, t.point, n in problem.fixed) for n, t in zip(problem.fingers, chosen, strict=True)
    )
    return GraspState(problem.surface, sites, T_world_palm, joints_of(chosen))


def _least_clear(
    combos: Iterable[Combination], clear: Callable[[Combination], bool]
) -> Combination | None:
    """The first of ``combos`` (in their order) with the least ||sum n_i|| among those
    that keep the hand clear; a combination's clearance is checked only when it would
    improve on the best so far."""
    best: tuple[float, Combination] | None = None
    for combo in combos:
        opposition = float(np.linalg.norm(sum(t.normal for t in combo)))
        if best is not None and opposition >= best[0]:
            continue
        if clear(combo):
            best = (opposition, combo)
    return None if best is None else best[1]


def _ranked_combination(
    touches: list[list[Touch]], clear: Callable[[Combination], bool]
) -> Combination | None:
    """The same choice as the exhaustive loop for hands whose combinations are too many to
    loop over in Python (many fingers): every combination's opposition in one array pass
    (up to ``RANKED_COMBINATIONS``), then the clear one with the least, ties settled by
    the loop's own scan of the near ones, so the choice is the loop's; beyond that, one
    combination by coordinate descent on ||sum n_i|| (each finger's touch in turn, until
    none changes)."""
    normals = [np.array([t.normal for t in ts]) for ts in touches]
    total = math.prod(map(len, touches))
    if total <= RANKED_COMBINATIONS:
        index = np.indices([len(ts) for ts in touches]).reshape(len(touches), -1).T
        acc = np.zeros((total, 3))
        for f, nf in enumerate(normals):  # in the fingers' order, as the loop's sum
            acc += nf[index[:, f]]
        opposition = np.sqrt(np.einsum("ij,ij->i", acc, acc))

        def combo(c: int) -> Combination:
            return tuple(ts[i] for ts, i in zip(touches, index[c], strict=True))

        unclear, first = set(), None
        for c in np.argsort(opposition, kind="stable"):  # the least clear one ...
            if clear(combo(int(c))):
                first = int(c)
                break
            unclear.add(int(c))
        if first is None:
            return None
        # ... then the loop's own scan (its sums and norms, product order) over the ones
        # that may tie with it in the last bits: the loop's choice, bit for bit
        near = np.flatnonzero(opposition <= opposition[first] + TIE)
        return _least_clear((combo(int(c)) for c in near if int(c) not in unclear), clear)
    choice = [0] * len(touches)
    acc = np.sum([nf[0] for nf in normals], axis=0)
    changed = True
    while changed:
        changed = False
        for f, nf in enumerate(normals):
            rest = acc - nf[choice[f]]
            pick = int(np.argmin(np.linalg.norm(rest + nf, axis=1)))
            if np.linalg.norm(rest + nf[pick]) < np.linalg.norm(rest + nf[choice[f]]):
                choice[f], acc, changed = pick, rest + nf[pick], True
    chosen = tuple(ts[i] for ts, i in zip(touches, choice, strict=True))
    return chosen if clear(chosen) else None


def closing_poses(problem: PlanProblem, roll: float = 0.0) -> list[Array]:
    """The hand poses the closing search closes from: the request's, else the automatic
    pose at each depth, each shifted across the palm by ``SHIFTS`` of the object's extent
    (and turned by ``roll`` about the approach axis)."""
    if problem.hand_pose is not None:
        return [problem.hand_pose]
    depths = DEPTHS if problem.initial_depth is None else (problem.initial_depth,)
    near = problem.surface.project(np.array([-10 * problem.surface.bounding_radius, 0, 0]))
    extent = -float(near.position[0])
    poses = []
    for d in depths:
        T = auto_hand_pose(replace(problem, initial_depth=d))
        for s in SHIFTS:
            shift = np.eye(4)
            shift[2, 3] = s * extent
            poses.append(rolled_pose(problem, T @ shift, roll) if roll else T @ shift)
    return poses


def closing_starts(
    problem: PlanProblem, sites: HandSites, clearance: HandClearance | None, roll: float = 0.0
) -> list[GraspState]:
    """Every start the closing search finds, fingers solved onto their sites and clear of
    the object (the IK puts each fingertip the virtual margin off its site); ``roll``
    [rad] turns the automatic poses about their approach axis (``rolled_pose``)."""
    out = []
    sweeps = {n: closing_sweeps(sites.hand, n) for n in problem.fingers}
    for T in closing_poses(problem, roll):
        state = closing_state(problem, sites.hand, clearance, T, sweeps)
        if state is None:
            continue
        solved = sites.solve_fingers(state, T)
        if solved is None:
            continue
        held = park_idle(problem, state.with_hand(T, solved[0]), clearance)
        if clearance is not None and clearance.minimum(held) < -MAX_PENETRATION:
            continue
        out.append(held)
    return out
