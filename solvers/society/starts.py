"""The starts a hand plan is planned from, and the order they are tried in.

**First round**: the nearest-surface-point start (when the fingers reach it) and, unless the
request places the sites itself, the closing search's starts from the automatic hand pose
(``closing.closing_starts``), ranked by their task error (screened loosely); the Conditioning
agent plans from the best ``STARTS_KEPT``.

**Second round**, only when the object has a mass and no plan of the first round meets the
task with a grip that holds through the pushes (``grip``): the rest of those starts and the
closing search's starts from the automatic hand pose rolled by +-90 deg about the approach
axis through the object's centre (``ROLLS``; not with a hand pose the request gives). The
automatic pose puts the thumb's opposition across gravity, so friction alone carries the
weight; rolled, the thumb opposes the fingers along gravity and normal forces carry it. The
task error says nothing of gravity, so these starts are ranked by how much of the push their
own grip holds (``grip.grip_forces``'s push fraction at the start), then by task error; the
agent plans from the best ``PUSH_STARTS_KEPT`` and, while none of its plans yet meets the
task with a grip that holds through the push, from the next ones, up to ``PUSH_STARTS_MAX``
(a count, not a time: the same request gives the same plan on any machine). Where no start
has a grip at all (the heavy sphere of tests/test_starts.py), the ranking says nothing and
the holding start may come late: allegro-3f-sphere-2's is the 12th.

Measured on 8 of the grasp suite's requests whose plans failed in physics for want of
grip (``benchmarks/holds.py``), each planned from every start: on none did a plan from the
best 3 starts by task error hold through the push; from the rolled poses, 4 of the 6 tried
had a start whose plan did (docs/benchmarks.md).
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from solvers.society.clearance import HandClearance
from solvers.society.closing import closing_starts
from solvers.society.evaluation import ObjectTask
from solvers.society.grasp_model import GraspModel
from solvers.society.grip import grip_forces, push_loads
from solvers.society.initial_state import initial_state, reach_initial_sites
from solvers.society.plan import PlanProblem
from solvers.society.state import GraspState

STARTS_KEPT = 3  # the first round's starts (lowest task error first)
PUSH_STARTS_KEPT = 3  # the second round's (most of the push held first) ...
PUSH_STARTS_MAX = 12  # ... and, while no plan holds through the push, up to this many
ROLLS = (np.pi / 2, -np.pi / 2)  # [rad] the second round's rolls of the automatic hand pose


Start = tuple[float, GraspState]  # a start and its loosely screened task error


def ranked_starts(
    problem: PlanProblem, model: GraspModel, clearance: HandClearance | None
) -> list[Start]:
    """Every first-round start, lowest (loosely screened) task error first."""
    sites = model.hand_sites
    if sites is None:
        return [(0.0, initial_state(problem))]
    found = []
    nominal = reach_initial_sites(problem, model, clearance)
    if nominal is not None:
        found.append(nominal)
    if not problem.initial_uv and not problem.initial_points:
        found += closing_starts(problem, sites, clearance)
    if len(found) == 1:
        return [(0.0, found[0])]  # nothing to rank
    return sorted(_screened(model, found), key=lambda s: s[0])


def _screened(model: GraspModel, found: Sequence[GraspState]) -> list[Start]:
    """Each state with its task error to the screen's tolerance (the kept re-solved)."""
    out = []
    for state in found:
        e = model.screen_error(state)
        out.append((e.error if e.info.status.usable else np.inf, state))
    return out


def push_starts(
    problem: PlanProblem,
    model: GraspModel,
    clearance: HandClearance | None,
    task: ObjectTask,
    rest: Sequence[Start],
) -> list[GraspState]:
    """The second round's starts: ``rest`` (the first round's untried starts) and the
    rolled poses' closing starts, most of the push held first, then by task error; the
    best ``PUSH_STARTS_KEPT``."""
    sites = model.hand_sites
    if sites is None:
        return []
    found = list(rest)
    if problem.hand_pose is None and not problem.initial_uv and not problem.initial_points:
        for roll in ROLLS:
            found += _screened(model, closing_starts(problem, sites, clearance, roll))
    found.sort(key=lambda s: s[0])
    held = []
    for _, state in found:  # screened while the plan's deadline allows (the rest rank last)
        late = model.deadline is not None and time.perf_counter() > model.deadline
        held.append(-1.0 if late else push_fraction(problem, model, task, state))
    order = sorted(range(len(found)), key=lambda i: -held[i])  # stable: ties by task error
    return [found[i][1] for i in order[:PUSH_STARTS_MAX]]


def push_fraction(
    problem: PlanProblem, model: GraspModel, task: ObjectTask, state: GraspState
) -> float:
    """How much of the push the state's own grip holds (0 to 1; -1 without a grip)."""
    contacts = model.contacts(state)
    grip = model.settings.grip
    pushes = push_loads(task.mass, grip.push_acceleration, state.surface.pose[:3, :3])
    sized = grip_forces(
        model.holding.grip_system(state, contacts),
        contacts,
        [s.finger for s in state.sites],
        problem.hand,
        task.load,
        pushes,
        grip,
        model.settings.options,
    )
    for info in sized.infos:
        model.counter.add(info)
    if not sized.forces.info.status.usable:
        return -1.0
    return 1.0 if sized.pushes_held else float(sized.push_fraction) * 0.999
