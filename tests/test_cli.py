"""The installed console script: ``grasp-society models`` and its errors."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

EXE = shutil.which("grasp-society") or ""


def run(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    cmd = [EXE, *args] if EXE else [sys.executable, "-m", "service.cli", *args]
    return subprocess.run(
        cmd, capture_output=True, text=True, timeout=300, env={**os.environ, **(env or {})}
    )


def test_models_lists_bundled_and_third_party_models() -> None:
    out = run("models", "--json")
    assert out.returncode == 0, out.stderr
    rows = {r["name"]: r for r in json.loads(out.stdout)}
    assert rows["utah_mit"]["fingers"] == ["thumb", "index", "middle", "ring"]
    assert rows["utah_mit"]["dof"] == {"thumb": 4, "index": 4, "middle": 4, "ring": 4}
    assert rows["puma560"]["dof"] == 6 and rows["puma560"]["source"] == "bundled"
    assert rows["panda"]["dof"] == 7 and rows["ur5"]["dof"] == 6
    assert rows["allegro"]["available"] is True


def test_models_table() -> None:
    out = run("models")
    assert out.returncode == 0
    assert "utah_mit" in out.stdout and "puma560" in out.stdout


def test_workspace_build_then_cache_hit(tmp_path) -> None:
    env = {"GRASP_SOCIETY_CACHE_DIR": str(tmp_path), "GRASP_SOCIETY_WORKSPACE_SAMPLES": "4096"}
    first = run("models", "--workspace", "utah_mit", env=env)
    assert first.returncode == 0, first.stderr
    assert first.stdout.count("workspace utah_mit/") == 4
    assert len(list(tmp_path.glob("*.npz"))) == 4
    second = run("models", "--workspace", "utah_mit", env=env)
    assert second.returncode == 0
    assert len(list(tmp_path.glob("*.npz"))) == 4  # nothing rebuilt under a new key


@pytest.mark.parametrize("args", [("models", "--workspace", "shadow"), ("nonsense",), ()])
def test_bad_input_exits_2_with_one_line(args: tuple[str, ...]) -> None:
    out = run(*args)
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    assert out.stderr.strip()
