"""Which of a search's plans to keep, and when the search may stop (the Conditioning agent's
policy over whole plans): the task met with a grip that holds through the pushes, by the
fingertips, with no site on an edge of the object."""

from __future__ import annotations

import numpy as np

from solvers.society.plan import GraspPlan


def held(plan: GraspPlan) -> bool:
    """The task met with a grip that holds through the pushes (or needs none)."""
    ev = plan.evaluation
    return plan.status == "met" and (ev.pushes_held or not ev.pushes)


def done(plan: GraspPlan) -> bool:
    """The search may stop: the deadline, or a plan ``held`` by the fingertips (no distal
    link nearer the object than its fingertip) with no site on an edge."""
    return plan.status == "deadline" or (
        held(plan) and not plan.distal_first and not plan.edge_sites
    )


def quality(plan: GraspPlan) -> tuple[bool, bool, bool, float, bool, int, bool, float]:
    """The key the kept plan maximizes: met and held first, then held through the pushes
    (else the most of the push), then by the fingertips, then the fewest sites on an edge,
    then force closure, then the lowest task error."""
    ev = plan.evaluation
    err = ev.error.error if np.isfinite(ev.error.error) else np.inf
    pushes = ev.pushes_held or not ev.pushes
    part = 1.0 if pushes else ev.push_fraction  # of the push, where not all of it
    tips = not plan.distal_first
    flat = -len(plan.edge_sites)
    met = plan.status == "met"
    return (met, ev.holds, pushes, part, tips, flat, ev.metrics.force_closure, -err)
