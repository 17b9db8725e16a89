"""benchmarks/replan.py's carried starts: what moves with the object keeps its place on it."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.replan import from_plan, moved, pose_doc, pose_matrix
from schemas.plan import PlanRequest


def _doc() -> dict:
    return {
        "hand": "utah_mit",
        "object": {
            "type": "cylinder",
            "radius": 0.05,
            "height": 0.2,
            "pose": {"position": [0.5, 0.0, 0.3], "quaternion": [0.0, 0.0, 0.38268343, 0.92387953]},
        },
        "fingers": ["thumb", "index"],
    }


@pytest.mark.parametrize("seed", range(5))
def test_the_carried_start_keeps_its_place_on_the_moved_object(seed: int) -> None:
    """Moved by 3 mm and 1 deg, the object's pose changes by exactly that; the carried hand
    pose and sites are where they were in the object's frame (to 1e-12), and the carried
    request is a valid one."""
    rng = np.random.default_rng(seed)
    doc = _doc()
    T_palm = pose_matrix(pose_doc(pose_matrix(doc["object"]["pose"]) @ _random_pose(rng)))
    sites = {"thumb": rng.normal(size=3), "index": rng.normal(size=3)}
    new, D = moved(doc, rng, 0.003, 1.0)
    T_old, T_new = pose_matrix(doc["object"]["pose"]), pose_matrix(new["object"]["pose"])
    assert np.linalg.norm(T_new[:3, 3] - T_old[:3, 3]) == pytest.approx(0.003, abs=1e-12)
    angle = np.degrees(np.arccos((np.trace(T_new[:3, :3] @ T_old[:3, :3].T) - 1) / 2))
    assert angle == pytest.approx(1.0, abs=1e-5)
    out = from_plan(new, T_palm, sites, D)
    PlanRequest.model_validate(out)
    carried = pose_matrix(out["initial"]["hand_pose"])
    np.testing.assert_allclose(
        np.linalg.inv(T_new) @ carried, np.linalg.inv(T_old) @ T_palm, atol=1e-12
    )
    for f, p in sites.items():
        q = np.asarray(out["initial"]["contacts"][f]["position"])
        before = T_old[:3, :3].T @ (p - T_old[:3, 3])
        np.testing.assert_allclose(T_new[:3, :3].T @ (q - T_new[:3, 3]), before, atol=1e-12)


def _random_pose(rng: np.random.Generator) -> np.ndarray:
    A = rng.normal(size=(3, 3))
    Q, R = np.linalg.qr(A)
    Q = Q * np.sign(np.diag(R))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = Q, rng.normal(scale=0.1, size=3)
    return T
