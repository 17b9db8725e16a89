"""The Conditioning agent's starting state (initial-state synthesis).

Without a hand, n sites spread evenly around the object's equator (its xy plane), unless the
request places them. With a hand and no hand pose, the palm faces the object's -x side (palm
x along the object's x, toward its centre; an arm whose base lies on that side, as in the
examples, reaches it), the object's z axis across the fingers (palm y), and the object's
centre sits beyond the fingers' mean nominal fingertip by ``initial_depth`` times (the
object's extent + the fingertip radius + the virtual margin): at 1 (the default) the
fingertips start just off its near side, at 0 the object's centre is at their mean, so they
start around it. Each site is then the surface point nearest its finger's nominal
fingertip; if a finger cannot reach its site, the hand is brought closer in 5 mm steps (up
to 4 cm). Idle fingers (holding no site) are parked where they keep farthest from the object.
"""

from __future__ import annotations

import numpy as np

from robot_models.arrays import Array
from robot_models.hand import Hand
from robot_models.transforms import inverse
from solvers.errors import SubproblemError
from solvers.society.clearance import HandClearance
from solvers.society.grasp_model import GraspModel
from solvers.society.plan import PlanProblem
from solvers.society.state import GraspState, Site

APPROACH_STEP = 0.005  # [m] an automatic hand pose moves closer by this much per try
APPROACH_TRIES = 9  # ... up to 4 cm


def _hand_of(problem: PlanProblem) -> Hand:
    if problem.hand is None:
        raise SubproblemError("this step needs a hand")
    return problem.hand


def auto_hand_pose(problem: PlanProblem, approach: float = 0.0) -> Array:
    """T_world_palm facing the object's -x side; ``approach`` [m] brings it that much closer."""
    hand, surface = _hand_of(problem), problem.surface
    tips = np.array([hand.finger(f).fingertip(hand.finger(f).nominal) for f in problem.fingers])
    mean = tips.mean(axis=0)
    near = surface.project(np.array([-10 * surface.bounding_radius, 0.0, 0.0]))
    extent = -float(near.position[0])  # the object's reach along its -x axis
    r = max(hand.finger(f).tip_radius for f in problem.fingers)
    d = 1.0 if problem.initial_depth is None else problem.initial_depth
    depth = d * (extent + r + problem.settings.virtual_margin)
    c = mean + np.array([depth - approach, 0.0, 0.0])
    T_palm_obj = np.eye(4)
    # object x -> palm x (the palm faces the object's -x side), object z -> palm y.
    T_palm_obj[:3, :3] = np.column_stack([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    T_palm_obj[:3, 3] = c
    return np.asarray(surface.pose @ inverse(T_palm_obj))


def rolled_pose(problem: PlanProblem, T_world_palm: Array, angle: float) -> Array:
    """``T_world_palm`` turned by ``angle`` [rad] about the object's x axis through its
    centre: the automatic pose's approach axis, so the palm still faces the object."""
    P = problem.surface.pose
    c, s = np.cos(angle), np.sin(angle)
    R = np.eye(4)
    R[1:3, 1:3] = [[c, -s], [s, c]]
    return np.asarray(P @ R @ inverse(P) @ T_world_palm)


def initial_state(problem: PlanProblem, approach: float = 0.0) -> GraspState:
    """The starting sites (and hand frame, joints not yet solved); ``approach`` [m] brings an
    automatic hand pose that much closer."""
    s = problem.surface
    n = len(problem.fingers)
    sites = []
    T = None
    if problem.hand is not None:
        T = (
            problem.hand_pose
            if problem.hand_pose is not None
            else auto_hand_pose(problem, approach)
        )
    for k, name in enumerate(problem.fingers):
        if name in problem.initial_uv:
            sp = s.point_at(*problem.initial_uv[name])
        elif name in problem.initial_points:
            sp = s.project_world(problem.initial_points[name])
        elif problem.hand is not None and T is not None:
            f = problem.hand.finger(name)
            tip = T[:3, :3] @ f.fingertip(f.nominal) + T[:3, 3]
            sp = s.project_world(tip)
        else:
            a = 2 * np.pi * k / n
            sp = s.project(2 * s.bounding_radius * np.array([np.cos(a), np.sin(a), 0.0]))
        sites.append(Site(name, sp, name in problem.fixed))
    return GraspState(s, tuple(sites), T, {})


def reach_initial_sites(
    problem: PlanProblem, model: GraspModel, clearance: HandClearance | None
) -> GraspState | None:
    """The initial state with every finger on its site, or None when no tried hand pose lets
    all fingers reach (an automatic pose is moved closer in 5 mm steps, up to 4 cm)."""
    sites = model.hand_sites
    if sites is None:
        raise SubproblemError("only a hand's fingers reach for sites")
    tries = 1 if problem.hand_pose is not None else APPROACH_TRIES
    for k in range(tries):
        state = initial_state(problem, APPROACH_STEP * k)
        T = state.T_world_palm
        if T is None:
            raise SubproblemError("a hand plan needs a hand pose")
        solved = sites.solve_fingers(state, T)
        if solved is not None:
            return park_idle(problem, state.with_hand(T, solved[0]), clearance)
    return None


def park_idle(
    problem: PlanProblem, state: GraspState, clearance: HandClearance | None
) -> GraspState:
    """Idle fingers in whichever of nominal, fully extended, fully flexed (each also with the
    first joint at either limit) keeps them farthest from the object."""
    hand = _hand_of(problem)
    T = state.T_world_palm
    if T is None:
        raise SubproblemError("parking fingers needs a hand pose")
    joints = dict(state.joints)
    for name, f in hand.fingers.items():
        if name in joints:
            continue
        candidates = [f.nominal, f.lower, f.upper, 0.5 * (f.lower + f.nominal)]
        for a in (f.lower[0], f.upper[0]):  # the first joint (abduction) at its limits
            for rest in (f.lower, f.nominal, f.upper):
                q = rest.copy()
                q[0] = a
                candidates.append(q)
        # exact where it could win: a trial at or below the best so far loses either way
        best = (
            candidates[clearance.farthest(T, state.surface, name, candidates)[0]]
            if clearance is not None
            else f.nominal
        )
        joints[name] = np.array(best, dtype=float)
    return state.with_hand(T, joints)
