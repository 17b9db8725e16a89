"""The non-editable install works as the README says: a wheel built from this checkout,
installed into a fresh virtual environment, answers the README's commands from a folder
that is not the checkout (the examples come with the package), and the Python API plans."""

from __future__ import annotations

import json
import os
import site
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _sh(*cmd: str | Path, cwd: Path, env: dict[str, str] | None = None):
    return subprocess.run(
        [str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, timeout=600, env=env
    )


@pytest.fixture(scope="module")
def fresh(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, str]]:
    """A fresh venv holding only the wheel; its dependencies are this environment's, seen
    through a .pth (so no download), but not this checkout's editable install."""
    tmp = tmp_path_factory.mktemp("install")
    wheels = tmp / "wheels"
    built = _sh(
        sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", wheels, ROOT, cwd=tmp
    )
    if built.returncode != 0:
        pytest.fail(f"the wheel does not build: {built.stderr[-2000:]}")
    venv = tmp / "venv"
    assert _sh(sys.executable, "-m", "venv", venv, cwd=tmp).returncode == 0
    (wheel,) = wheels.glob("grasp_society-*.whl")
    pip = _sh(venv / "bin" / "pip", "install", "-q", "--no-deps", "--no-index", wheel, cwd=tmp)
    assert pip.returncode == 0, pip.stderr
    ours = Path(site.getsitepackages()[0])
    dirs = [ours, *ours.glob("cmeel.prefix/lib/python*/site-packages")]
    (purelib,) = (venv / "lib").glob("python*/site-packages")
    (purelib / "zz_dependencies.pth").write_text("".join(f"{d}\n" for d in dirs))
    env = {**os.environ, "PATH": f"{venv / 'bin'}:{os.environ['PATH']}"}
    env["GRASP_SOCIETY_CACHE_DIR"] = str(tmp / "cache")
    env["GRASP_SOCIETY_WORKSPACE_SAMPLES"] = str(2**16)
    env.pop("PYTHONPATH", None)
    return venv, env


def test_the_installed_package_is_not_the_checkout(fresh, tmp_path) -> None:
    venv, env = fresh
    out = _sh(
        venv / "bin" / "python",
        "-c",
        "import service; print(service.__file__)",
        cwd=tmp_path,
        env=env,
    )
    assert out.returncode == 0, out.stderr
    assert str(venv) in out.stdout and str(ROOT) not in out.stdout


def test_the_readme_commands_run_outside_the_checkout(fresh, tmp_path) -> None:
    venv, env = fresh
    exe = venv / "bin" / "grasp-society"
    version = _sh(exe, "--version", cwd=tmp_path, env=env)
    assert version.returncode == 0 and version.stdout.strip() == "0.1.0"
    models = _sh(exe, "models", "--json", cwd=tmp_path, env=env)
    assert models.returncode == 0, models.stderr
    names = {r["name"] for r in json.loads(models.stdout)}
    assert {"utah_mit", "puma560", "allegro", "panda", "ur5"} <= names
    # figures finds the examples installed with the package (was: "run from a checkout")
    figs = _sh(
        exe, "figures", "--only", "fig4_two_sites", "--out", tmp_path / "f", cwd=tmp_path, env=env
    )
    assert figs.returncode == 0, figs.stderr
    summary = json.loads((tmp_path / "f" / "fig4_two_sites.json").read_text())
    assert (tmp_path / "f" / "fig4_two_sites.png").stat().st_size > 10_000
    assert summary["plan"]["status"] == "best_effort"  # the paper's Fig. 4: rank 5 of 6


def test_the_python_api_plans_an_installed_example(fresh, tmp_path) -> None:
    venv, env = fresh
    code = (
        "import grasp_society as gs, json\n"
        "p = gs.plan(gs.example('fig4_two_sites'))\n"
        "try:\n"
        "    gs.plan({'hand': 'utah_mit', 'fingers': ['pinky']})\n"
        "except gs.InvalidRequest as e:\n"
        "    bad = str(e)\n"
        "print(json.dumps({'status': p.status, 'bad': bad}))\n"
    )
    out = _sh(venv / "bin" / "python", "-c", code, cwd=tmp_path, env=env)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    assert got["status"] == "best_effort"
    assert "pinky" in got["bad"]
