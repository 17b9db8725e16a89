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
(a count, not a time: the same request gives the same plan on any machine). The push a
start holds is sized only when the order needs it (``by_push_held``): a search that stops
at its first second-round start sizes the grips up to the first start that holds all of
the push, not all of them (allegro_sphere: 4 of 46). Where no start
has a grip at all (the heavy sphere of tests/test_starts.py), the ranking says nothing and
the holding start may come late: allegro-3f-sphere-2's is the 12th.

Measured on 8 of the grasp suite's requests whose plans failed in physics for want of
grip (``benchmarks/holds.py``), each planned from every start: on none did a plan from the
best 3 starts by task error hold through the push; from the rolled poses, 4 of the 6 tried
had a start whose plan did (docs/benchmarks.md).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence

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
HELD_MOST = 1.0  # push_fraction's most: the whole push held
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
) -> Iterator[GraspState]:
    """The second round's starts: ``rest`` (the first round's untried starts) and the
    rolled poses' closing starts, most of the push held first, then by task error; at most
    ``PUSH_STARTS_MAX``. Lazily: the push each start holds is found when the order needs
    it (``by_push_held``), so a search that stops early sizes few grips."""
    sites = model.hand_sites
    if sites is None:
        return iter(())
    found = list(rest)
    if problem.hand_pose is None and not problem.initial_uv and not problem.initial_points:
        for roll in ROLLS:
            found += _screened(model, closing_starts(problem, sites, clearance, roll))
    found.sort(key=lambda s: s[0])

    def held(state: GraspState) -> float:  # screened while the deadline allows (late: last)
        late = model.deadline is not None and time.perf_counter() > model.deadline
        return -1.0 if late else push_fraction(problem, model, task, state)

    return by_push_held([state for _, state in found], held, PUSH_STARTS_MAX)


def by_push_held(
    states: Sequence[GraspState], held: Callable[[GraspState], float], most: int
) -> Iterator[GraspState]:
    """The first ``most`` of ``states`` sorted by ``held`` (at most ``HELD_MOST``) from the
    most down, stably (ties keep their order), with ``held`` called only as the order needs
    it: in the states' order, until the best not yet yielded is known. A state that holds
    ``HELD_MOST`` precedes every later one, so where the early states hold the whole push
    the later ones are never sized; where none does, every state is."""
    values: list[float] = []
    waiting: list[int] = []  # evaluated, not yet yielded
    for _ in range(min(most, len(states))):
        while True:
            best = max(waiting, key=lambda i: (values[i], -i), default=None)
            if best is not None and (values[best] >= HELD_MOST or len(values) == len(states)):
                break
            waiting.append(len(values))
            values.append(held(states[len(values)]))
        waiting.remove(best)
        yield states[best]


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
    return HELD_MOST if sized.pushes_held else float(sized.push_fraction) * 0.999
