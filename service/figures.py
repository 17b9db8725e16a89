"""Figures of plans like the paper's: top and side views of the object, the sites and their
migration paths, the intermediate hand frames and the fingers (initial light, final dark)."""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull

from robot_models.hand import Hand
from robot_models.registry import load_hand
from schemas.plan import Plan, PlanRequest
from service.mappers.geometry import surface_of

VIEWS = (("top view (x-y)", 0, 1), ("side view (x-z)", 0, 2))


def _finger_polylines(
    hand: Hand, T_world_palm: np.ndarray, joints: dict[str, float]
) -> list[np.ndarray]:
    """World polylines palm origin -> each joint -> fingertip centre, one per finger."""
    model = hand.model
    data = model.createData()
    q = hand.configuration(joints)
    pin.framesForwardKinematics(model, data, q)
    T_root_palm = np.asarray(data.oMf[hand.palm_frame_id].homogeneous)
    T_world_root = T_world_palm @ np.linalg.inv(T_root_palm)
    lines = []
    for f in hand.fingers.values():
        pts = [T_world_palm[:3, 3]]
        for j in f.chain.joints:
            pts.append((T_world_root @ np.append(data.oMi[j.joint_id].translation, 1.0))[:3])
        tip = np.asarray(data.oMf[f.chain.tip_frame_id].translation)
        pts.append((T_world_root @ np.append(tip, 1.0))[:3])
        lines.append(np.array(pts))
    return lines


def render(req: PlanRequest, plan: Plan, title: str = "") -> bytes:
    """The plan's figure as PNG bytes."""
    surface = surface_of(req.object)
    rng = np.random.default_rng(0)
    cloud = np.array(
        [
            surface.to_world(surface.project(d).position)
            for d in rng.normal(size=(1500, 3)) * surface.bounding_radius
        ]
    )
    hand = load_hand(req.hand) if req.hand is not None else None
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.2))
    traj = plan.trajectory
    for ax, (name, i, j) in zip(axes, VIEWS, strict=True):
        hull = ConvexHull(cloud[:, [i, j]])
        poly = cloud[hull.vertices][:, [i, j]]
        ax.fill(poly[:, 0], poly[:, 1], color="#c9d6e3", ec="#5b7ea4", lw=1.2, zorder=1)
        # Sites: migration paths, start (hollow) and end (filled).
        paths = np.array([t.contacts for t in traj])  # (steps, n, 3)
        for k in range(paths.shape[1]):
            ax.plot(paths[:, k, i], paths[:, k, j], "-", color="#c0392b", lw=1.5, zorder=4)
            ax.plot(*paths[0, k, [i, j]], "o", mfc="none", mec="#c0392b", ms=7, zorder=5)
            ax.plot(*paths[-1, k, [i, j]], "o", color="#c0392b", ms=6, zorder=5)
        if hand is not None and plan.hand_pose is not None:
            poses = [np.array(t.hand_pose.matrix).reshape(4, 4) for t in traj if t.hand_pose]
            L = 0.015
            for n_, T in enumerate(poses):
                last = n_ == len(poses) - 1
                alpha = 1.0 if last else 0.35
                for axis, colour in zip(range(3), ("#e74c3c", "#27ae60", "#2980b9"), strict=True):
                    end = T[:3, 3] + L * T[:3, axis]
                    ax.plot(
                        [T[i, 3], end[i]],
                        [T[j, 3], end[j]],
                        color=colour,
                        alpha=alpha,
                        lw=1.5 if last else 0.8,
                        zorder=3,
                    )
            first = (
                np.array(traj[0].hand_pose.matrix).reshape(4, 4) if traj[0].hand_pose else poses[0]
            )
            start_joints: dict[str, float] = {}
            for line in _finger_polylines(hand, first, start_joints):
                ax.plot(line[:, i], line[:, j], "-", color="#95a5a6", lw=2, alpha=0.5, zorder=2)
            final_joints = {k: v for fo in plan.fingers for k, v in fo.joints.items()}
            T_final = np.array(plan.hand_pose.matrix).reshape(4, 4)
            for line in _finger_polylines(hand, T_final, final_joints):
                ax.plot(line[:, i], line[:, j], "-o", color="#2c3e50", lw=2.2, ms=2.5, zorder=6)
        ax.set_title(name)
        ax.set_aspect("equal")
        ax.grid(True, lw=0.3)
        ax.set_xlabel("xyz"[i] + " [m]")
        ax.set_ylabel("xyz"[j] + " [m]")
    m = plan.metrics
    err = f"{m.task_error:.3g}" if m.task_error is not None else "n/a"
    fig.suptitle(
        f"{title or plan.id}: {plan.status}, task error {err}, rank {m.wrench_rank}, "
        f"{len(traj)} steps"
    )
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()
