"""Marks of a plan's figure beside the views (``service.figures``): each contact's friction
cone as a wedge in a view, and the task error per step as a small inset plot."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Polygon

from schemas.plan import Plan

CONE = "#f1c40f"
ERROR = "#2c3e50"


def cone_wedge(
    position: np.ndarray, normal: np.ndarray, mu: float, length: float, i: int, j: int
) -> np.ndarray | None:
    """The cone's outline in the (i, j) view: apex at the contact, opening along the outward
    normal with half angle atan(mu), its length foreshortened with the normal; None where
    the normal points out of the view plane (the cone is seen end on)."""
    n2 = np.asarray(normal, float)[[i, j]]
    s = float(np.linalg.norm(n2))
    if s < 0.2:
        return None
    a = math.atan(mu)
    d = n2 / s
    rot = [np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]]) for t in (a, -a)]
    p = np.asarray(position, float)[[i, j]]
    return np.array([p, p + length * s * (rot[0] @ d), p + length * s * (rot[1] @ d)])


def cones(ax: Axes, plan: Plan, mu: float, length: float, i: int, j: int) -> bool:
    """Every contact's friction cone in the view; whether any was drawn."""
    drawn = False
    for c in plan.contacts:
        w = cone_wedge(np.array(c.position), np.array(c.normal), mu, length, i, j)
        if w is not None:
            ax.add_patch(Polygon(w, closed=True, fc=CONE, ec="#b7950b", alpha=0.35, zorder=3))
            drawn = True
    return drawn


def error_inset(ax: Axes, plan: Plan) -> Axes | None:
    """The task error per step (agent steps marked: o object, ^ hand) in ``ax``'s lower
    right corner; None when no step has an error."""
    steps = [(k, t.task_error, t.agent) for k, t in enumerate(plan.trajectory)]
    steps = [s for s in steps if s[1] is not None]
    if not steps:
        return None
    inset = ax.inset_axes((0.64, 0.04, 0.34, 0.26))
    k = [s[0] for s in steps]
    e = [float(s[1]) for s in steps if s[1] is not None]
    inset.plot(k, e, "-", color=ERROR, lw=1.2)
    for agent, marker in (("object", "o"), ("hand", "^")):
        pts = [(s[0], float(s[1])) for s in steps if s[2] == agent and s[1] is not None]
        if pts:
            inset.plot(*zip(*pts, strict=True), marker, color=ERROR, ms=3, ls="")
    inset.set_title("task error per step", fontsize=7, pad=2)
    inset.tick_params(labelsize=6, length=2, pad=1)
    inset.set_ylim(bottom=0)
    inset.set_facecolor((1, 1, 1, 0.85))
    inset.grid(True, lw=0.3)
    return inset
