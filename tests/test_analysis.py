"""The analysis entry point: domain function and the ``grasp-society analyze`` command."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from robot_models.surfaces import Cylinder, Sphere
from robot_models.transforms import pose_matrix
from schemas.analysis import AnalysisRequest
from service.cli import main
from service.planning import run_analysis
from solvers.programs.status import SolveStatus
from solvers.society.analysis import TaskSpec, analyze_hand, analyze_points
from tests.test_cli import run

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_point_analysis_balances_the_load_in_the_world() -> None:
    """Forces returned (world frame) sum to the anticipated load; moments about the centre
    too; contacts lie on the surface."""
    T = pose_matrix([0.5, 0.0, 0.3], [0.0, np.sin(0.3), 0.0, np.cos(0.3)])
    cyl = Cylinder(pose=T)
    pts = [
        T[:3, :3] @ np.array([np.cos(a), np.sin(a), 0.0]) * 0.1 + T[:3, 3]
        for a in np.radians([0, 120, 240])
    ]
    load = np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0])
    a = analyze_points(cyl, pts, 0.5, TaskSpec(np.full(6, 0.2), load, "world"), force_limit=2)
    assert a.status == SolveStatus.OPTIMAL and a.forces.info.status == SolveStatus.OPTIMAL
    F = sum(c.force for c in a.contacts)
    M = sum(np.cross(c.position - T[:3, 3], c.force) for c in a.contacts)
    np.testing.assert_allclose(F, load[:3], atol=1e-7)
    np.testing.assert_allclose(M, 0.0, atol=1e-8)
    for c in a.contacts:
        assert abs(cyl.signed_distance(cyl.to_object(c.position))) < 1e-12
        assert c.force @ c.normal < 0  # pushes into the object
    assert a.metrics.wrench_rank == 6 and a.metrics.force_closure


def test_hand_analysis_takes_contacts_from_the_fingertips(utah) -> None:
    sphere = Sphere(0.025, pose=pose_matrix([0.06, 0.0, 0.06]))
    fingers = ["thumb", "index", "middle"]
    a = analyze_hand(sphere, utah, np.eye(4), {}, fingers, 0.6, TaskSpec(np.ones(6), np.zeros(6)))
    for c, name in zip(a.contacts, fingers, strict=True):
        f = utah.finger(name)
        tip = f.fingertip(f.nominal)
        d = np.linalg.norm(tip - np.array([0.06, 0.0, 0.06]))
        assert c.gap == pytest.approx(d - 0.025 - f.tip_radius, abs=1e-12)
        np.testing.assert_allclose(
            c.position, [0.06, 0, 0.06] + 0.025 * (tip - [0.06, 0, 0.06]) / d, atol=1e-12
        )
    for fr, name in zip(a.fingers, fingers, strict=True):
        f = utah.finger(name)
        assert fr.conditioning.index == pytest.approx(f.conditioning(f.nominal).index)


@pytest.mark.parametrize("name", ["analysis_three_points.json", "analysis_utah_hand.json"])
def test_example_requests_analyze(name: str) -> None:
    out = run("analyze", str(EXAMPLES / name))
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["status"] == "optimal"
    assert doc["metrics"]["wrench_rank"] == 6
    assert math.isfinite(doc["metrics"]["task_error"])
    # The printed JSON is the analysis the library computes.
    req = AnalysisRequest.model_validate_json((EXAMPLES / name).read_text())
    assert doc["metrics"]["epsilon"] == pytest.approx(run_analysis(req).metrics.epsilon)


@pytest.mark.parametrize(
    "patch,needle",
    [
        ({"friction": -1}, "friction"),
        ({"object": {"type": "sphere", "radius": 0}}, "radius"),
        ({"object": {"type": "torus", "radius": 1}}, "object"),
        ({"contacts": []}, "contacts"),
        ({"contacts": [{"finger": "index"}]}, "hand"),
        ({"contacts": [{"position": [0, 0]}]}, "contacts"),
        ({"task": {"stability": [0, 0, 0, 0, 0, 0]}}, "task"),
        (
            {
                "object": {
                    "type": "sphere",
                    "radius": 0.04,
                    "pose": {"position": [0, 0, 0], "quaternion": [0, 0, 0, 2]},
                }
            },
            "quaternion",
        ),
        (
            {
                "hand": "shadow",
                "hand_pose": {"position": [0, 0, 0]},
                "contacts": [{"finger": "index"}],
            },
            "shadow",
        ),
        ({"colour": "red"}, "colour"),
    ],
)
def test_bad_requests_exit_2_with_a_message(tmp_path, capsys, patch: dict, needle: str) -> None:
    """In process (the console script's own ``main``): exit 2, one line naming the field."""
    base = json.loads((EXAMPLES / "analysis_three_points.json").read_text())
    base.update(patch)
    f = tmp_path / "req.json"
    f.write_text(json.dumps(base))
    assert main(["analyze", str(f)]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1


def test_nan_in_a_request_is_rejected(tmp_path, capsys) -> None:
    f = tmp_path / "req.json"
    f.write_text((EXAMPLES / "analysis_three_points.json").read_text().replace("0.5,", "NaN,", 1))
    assert main(["analyze", str(f)]) == 2
    assert "finite" in capsys.readouterr().err


def test_missing_or_broken_file_exits_2(tmp_path) -> None:
    assert main(["analyze", str(tmp_path / "nope.json")]) == 2
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["analyze", str(bad)]) == 2
