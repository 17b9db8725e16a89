"""Figures of plans like the paper's: top and side views of the object, the sites and their
migration paths, the grip forces, the friction cones, the intermediate hand frames and the
fingers (initial light, final dark, labelled), the task error per step as an inset. Each
figure comes with its summary (``summary``): the numbers it is drawn from, which its title
states and its PNG carries (text chunk ``Summary``)."""

from __future__ import annotations

import io
import json
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pinocchio as pin
from matplotlib.axes import Axes
from matplotlib.legend_handler import HandlerTuple
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from scipy.spatial import ConvexHull

from robot_models.hand import Hand
from robot_models.registry import load_hand
from robot_models.workspace import BuildParameters
from schemas.plan import Plan, PlanRequest
from service.figure_marks import CONE, cones, error_inset
from service.mappers.geometry import surface_of

VIEWS = (("top view (x-y)", 0, 1), ("side view (x-z)", 0, 2))
DIGITS = 4  # decimals kept in a summary: 0.1 mm, 1e-4 rad, 1e-4 N
SUMMARY_KEY = "Summary"  # the PNG text chunk that carries the summary's JSON
OBJECT, SITE, FORCE = "#c9d6e3", "#8e44ad", "#d35400"
START, FINAL, IDLE = "#95a5a6", "#2c3e50", "#7f8c8d"  # fingers at the start, the end, idle
AXES_RGB = ("#e74c3c", "#27ae60", "#2980b9")  # the palm frame's x, y, z


def _r(x: float) -> float:
    return round(float(x), DIGITS) + 0.0  # + 0.0: no "-0.0" in the JSON


def _force(force: list[float | None]) -> list[float] | None:
    return None if any(f is None for f in force) else [_r(f) for f in force if f is not None]


def summary(plan: Plan) -> dict[str, Any]:
    """What the plan's figure shows, rounded to ``DIGITS`` decimals: status, task error at
    the start and the end, wrench rank, epsilon, force closure, the grip forces' status and
    margin [N], each contact's finger, surface coordinates (u, v) and force [N] (world frame,
    on the object; null without grip forces), the final palm position [m] and the steps."""
    m, forces = plan.metrics, plan.forces
    start = plan.trajectory[0].task_error if plan.trajectory else None
    return {
        "status": plan.status,
        "task_error": {
            "start": None if start is None else _r(start),
            "end": None if m.task_error is None else _r(m.task_error),
        },
        "wrench_rank": m.wrench_rank,
        "epsilon": _r(m.epsilon),
        "force_closure": m.force_closure,
        "forces": {
            "status": forces.status,
            "holds": forces.holds,
            "margin": None if forces.margin is None else _r(forces.margin),
        },
        "contacts": [
            {
                "finger": c.finger,
                "u": None if c.surface is None else _r(c.surface.u),
                "v": None if c.surface is None else _r(c.surface.v),
                "force": _force(c.force),
            }
            for c in plan.contacts
        ],
        "palm": None if plan.hand_pose is None else [_r(x) for x in plan.hand_pose.position],
        "steps": len(plan.trajectory),
    }


def summary_json(name: str, plan: Plan, params: BuildParameters) -> bytes:
    """The file beside the figure ``<name>.png``: the example, the command that redraws it,
    the workspace build parameters it was planned with, and the plan's ``summary``."""
    record = {
        "example": f"examples/{name}.json",
        "regenerate": f"grasp-society figures --only {name}",
        "workspace": {"resolution": params.resolution, "samples": params.samples},
        "plan": summary(plan),
    }
    return (json.dumps(record, indent=2) + "\n").encode()


def _g(x: float | None) -> str:
    return "n/a" if x is None else f"{x:#.3g}".rstrip(".")


def title_of(name: str, s: dict[str, Any]) -> str:
    """The figure's title: the summary's numbers, two lines."""
    e, f = s["task_error"], s["forces"]
    grip = (
        f"grip forces hold (margin {_g(f['margin'])} N)"
        if f["holds"]
        else f"no grip forces hold ({f['status']})"
    )
    closure = "force closure" if s["force_closure"] else "no force closure"
    n = len(s["contacts"])
    return (
        f"{name}: {s['status']}, {n} contact{'s' * (n != 1)}, {s['steps']} steps\n"
        f"task error {_g(e['start'])} \u2192 {_g(e['end'])}, wrench rank {s['wrench_rank']}, "
        f"\u03b5 = {_g(s['epsilon'])}, {closure}, {grip}"
    )


def _finger_polylines(
    hand: Hand, T_world_palm: np.ndarray, joints: dict[str, float]
) -> dict[str, np.ndarray]:
    """World polylines palm origin -> each joint -> fingertip centre, by finger."""
    model = hand.model
    data = model.createData()
    q = hand.configuration(joints)
    pin.framesForwardKinematics(model, data, q)
    T_root_palm = np.asarray(data.oMf[hand.palm_frame_id].homogeneous)
    T_world_root = T_world_palm @ np.linalg.inv(T_root_palm)
    lines = {}
    for name, f in hand.fingers.items():
        pts = [T_world_palm[:3, 3]]
        for j in f.chain.joints:
            pts.append((T_world_root @ np.append(data.oMi[j.joint_id].translation, 1.0))[:3])
        tip = np.asarray(data.oMf[f.chain.tip_frame_id].translation)
        pts.append((T_world_root @ np.append(tip, 1.0))[:3])
        lines[name] = np.array(pts)
    return lines


def _labels(
    ax: Axes, points: list[tuple[str, np.ndarray]], centre: np.ndarray, colour: str, tail: str = ""
) -> None:
    """Names at 2-D points, pushed away from ``centre``; names within 8 mm share a label."""
    groups: list[tuple[list[str], np.ndarray]] = []
    for name, p in points:
        for names, q in groups:
            if np.linalg.norm(p - q) < 0.008:
                names.append(name)
                break
        else:
            groups.append(([name], p))
    for names, p in groups:
        d = p - centre
        d = d / n if (n := np.linalg.norm(d)) > 1e-9 else np.array([0.0, 1.0])
        ax.annotate(
            "/".join(names) + tail,
            xy=(float(p[0]), float(p[1])),
            xytext=(float(16 * d[0]), float(16 * d[1])),
            textcoords="offset points",
            ha="left" if d[0] > 0.3 else "right" if d[0] < -0.3 else "center",
            va="bottom" if d[1] > 0.3 else "top" if d[1] < -0.3 else "center",
            fontsize=8.5,
            color=colour,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.75},
            zorder=8,
        )


def _hand(ax: Axes, hand: Hand, plan: Plan, i: int, j: int, centre: np.ndarray) -> None:
    """Palm frames along the way (the last bold), the fingers at the start and the end."""
    poses = [np.array(t.hand_pose.matrix).reshape(4, 4) for t in plan.trajectory if t.hand_pose]
    if plan.hand_pose is None or not poses:
        return
    for n_, T in enumerate(poses):
        last = n_ == len(poses) - 1
        for axis, colour in enumerate(AXES_RGB):
            end = T[:3, 3] + 0.015 * T[:3, axis]
            ax.plot(
                [T[i, 3], end[i]],
                [T[j, 3], end[j]],
                color=colour,
                alpha=1.0 if last else 0.35,
                lw=1.5 if last else 0.8,
                zorder=3,
            )
    for line in _finger_polylines(hand, poses[0], {}).values():
        ax.plot(line[:, i], line[:, j], "-", color=START, lw=2, alpha=0.5, zorder=2)
    final_joints = {k: v for fo in plan.fingers for k, v in fo.joints.items()}
    T_final = np.array(plan.hand_pose.matrix).reshape(4, 4)
    holding = {c.finger for c in plan.contacts}
    idle = []
    for name, line in _finger_polylines(hand, T_final, final_joints).items():
        if name in holding:
            ax.plot(line[:, i], line[:, j], "-o", color=FINAL, lw=2.2, ms=2.5, zorder=6)
        else:
            ax.plot(line[:, i], line[:, j], "--", color=IDLE, lw=1.4, zorder=6)
            idle.append((name, line[-1, [i, j]]))
    _labels(ax, idle, centre, IDLE, " (idle)")


def _forces(ax: Axes, plan: Plan, i: int, j: int, scale: float) -> None:
    for c in plan.contacts:
        f = _force(c.force)
        if f is not None:
            p = np.array(c.position)
            ax.quiver(
                *(p[i], p[j], scale * f[i], scale * f[j]),
                angles="xy",
                scale_units="xy",
                scale=1,
                color=FORCE,
                width=0.006,
                zorder=7,
            )


def _legend(fig: Any, hand: bool, forces: str | None, cone: str | None) -> None:
    handles: list[Any] = [
        Patch(fc=OBJECT, ec="#5b7ea4", label="object"),
        Line2D([], [], color=SITE, lw=1.5, label="site path"),
        Line2D([], [], ls="", marker="o", mfc="none", mec=SITE, label="site at the start"),
        Line2D([], [], ls="", marker="o", color=SITE, label="site at the end"),
    ]
    if forces is not None:
        handles.append(Line2D([], [], color=FORCE, lw=2.5, label=forces))
    if cone is not None:
        handles.append(Patch(fc=CONE, ec="#b7950b", alpha=0.35, label=cone))
    if hand:
        handles += [
            Line2D([], [], color=START, lw=2, alpha=0.5, label="fingers at the start"),
            Line2D([], [], color=FINAL, lw=2.2, marker="o", ms=2.5, label="fingers at the end"),
            Line2D([], [], color=IDLE, lw=1.4, ls="--", label="idle fingers at the end"),
        ]
        handles.append(tuple(Line2D([], [], color=c, lw=1.5) for c in AXES_RGB))
    labels = [h.get_label() for h in handles if not isinstance(h, tuple)]
    labels += ["palm frame x, y, z (faint: earlier)"] * (len(handles) - len(labels))
    fig.legend(
        handles,
        labels,
        handler_map={tuple: HandlerTuple(ndivide=None)},
        loc="lower center",
        ncol=(len(handles) + 1) // 2,
        fontsize=8.5,
        frameon=False,
    )


def render(req: PlanRequest, plan: Plan, title: str = "") -> bytes:
    """The plan's figure as PNG bytes; its summary (JSON) in the PNG's ``Summary`` chunk."""
    surface = surface_of(req.object)
    rng = np.random.default_rng(0)
    cloud = np.array(
        [
            surface.to_world(surface.project(d).position)
            for d in rng.normal(size=(1500, 3)) * surface.bounding_radius
        ]
    )
    centre = np.asarray(surface.to_world(np.zeros(3)))
    hand = load_hand(req.hand) if req.hand is not None and plan.hand_pose is not None else None
    s = summary(plan)
    forces = [float(np.linalg.norm(f)) for c in s["contacts"] if (f := c["force"]) is not None]
    scale = 0.6 * surface.bounding_radius / max(forces) if forces and max(forces) > 0 else 0.0
    fig, axes = plt.subplots(1, 2, figsize=(12, 6.2))
    # (steps, n, 3); a plan with no steps (unreachable from its start) shows its contacts
    steps = [t.contacts for t in plan.trajectory] or [[c.position for c in plan.contacts]]
    paths = np.asarray(steps, dtype=float).reshape(len(steps), -1, 3)
    coned = False
    for ax, (name, i, j) in zip(axes, VIEWS, strict=True):
        hull = ConvexHull(cloud[:, [i, j]])
        poly = cloud[hull.vertices][:, [i, j]]
        ax.fill(poly[:, 0], poly[:, 1], color=OBJECT, ec="#5b7ea4", lw=1.2, zorder=1)
        for k in range(paths.shape[1]):
            ax.plot(paths[:, k, i], paths[:, k, j], "-", color=SITE, lw=1.5, zorder=4)
            ax.plot(*paths[0, k, [i, j]], "o", mfc="none", mec=SITE, ms=7, zorder=5)
            ax.plot(*paths[-1, k, [i, j]], "o", color=SITE, ms=6, zorder=5)
        if hand is not None:
            _hand(ax, hand, plan, i, j, centre[[i, j]])
        if req.friction > 0:
            coned = cones(ax, plan, req.friction, 0.3 * surface.bounding_radius, i, j) or coned
        if scale > 0:
            _forces(ax, plan, i, j, scale)
        sites = [(c.finger or "site", np.array(c.position)[[i, j]]) for c in plan.contacts]
        _labels(ax, sites, centre[[i, j]], SITE)
        ax.set_title(name)
        ax.margins(0.2)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, lw=0.3)
        ax.set_xlabel("xyz"[i] + " [m]")
        ax.set_ylabel("xyz"[j] + " [m]")
    key = None
    if scale > 0:
        key = f"grip force on the object (1 cm = {0.01 / scale:.2g} N)"
    error_inset(axes[1], plan)
    cone = f"friction cone (\u03bc = {req.friction:g})" if coned else None
    _legend(fig, hand is not None, key, cone)
    fig.suptitle(title_of(title or plan.id, s), fontsize=11)
    fig.subplots_adjust(left=0.07, right=0.985, top=0.85, bottom=0.17, wspace=0.18)  # fixed: fast
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={SUMMARY_KEY: json.dumps(s)})
    plt.close(fig)
    return buf.getvalue()
