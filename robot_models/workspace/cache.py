"""The disk cache of workspace models: one ``.npz`` file per model, keyed by the URDF's
content, the finger and the build parameters, written atomically. A process keeps the
models it has loaded (a long-lived plan worker loads each file once), keyed by the file
and its modification time."""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np

from robot_models.hand import Finger, Hand
from robot_models.workspace.builder import BuildParameters, Progress, build_workspace
from robot_models.workspace.model import WorkspaceModel

FORMAT_VERSION = 1
KEPT = 64  # models a process keeps loaded

_loaded: dict[Path, tuple[int, WorkspaceModel]] = {}


def _load_kept(path: Path) -> WorkspaceModel | None:
    """The model at ``path``, from this process's memory when the file is unchanged."""
    try:
        stamp = path.stat().st_mtime_ns
    except OSError:
        return None
    kept = _loaded.get(path)
    if kept is not None and kept[0] == stamp:
        return kept[1]
    model = load_model(path)
    if model is not None:
        if len(_loaded) >= KEPT:
            _loaded.pop(next(iter(_loaded)))
        _loaded[path] = (stamp, model)
    return model


def cache_key(hand: Hand, finger: Finger, params: BuildParameters) -> str:
    """Content key of a finger's model: URDF text, frames, limits, nominal, parameters."""
    h = hashlib.sha256()
    h.update(hand.digest.encode())
    h.update(f"{finger.name}|{finger.spec.tip_frame}|{hand.spec.palm_frame}|".encode())
    h.update(np.concatenate([finger.lower, finger.upper, finger.nominal]).tobytes())
    h.update(repr((params, FORMAT_VERSION)).encode())
    return h.hexdigest()[:32]


def save_model(model: WorkspaceModel, path: Path) -> None:
    """Write ``model`` to ``path`` atomically (a temporary file renamed into place)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(
                fh,
                finger=model.finger,
                resolution=model.resolution,
                bins=model.bins,
                configs=model.configs,
                index=model.index,
                smoothing=model.smoothing,
                build_time_s=model.build_time_s,
                samples=model.samples,
                version=FORMAT_VERSION,
            )
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_model(path: Path) -> WorkspaceModel | None:
    """The model stored at ``path``, or None when absent, unreadable or of another format."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if int(z["version"]) != FORMAT_VERSION:
                return None
            return WorkspaceModel(
                finger=str(z["finger"]),
                resolution=float(z["resolution"]),
                bins=z["bins"].astype(np.int64),
                configs=z["configs"],
                index=z["index"],
                smoothing=float(z["smoothing"]),
                build_time_s=float(z["build_time_s"]),
                samples=int(z["samples"]),
            )
    except (OSError, KeyError, ValueError):
        return None


def load_or_build(
    hand: Hand,
    finger: str,
    cache_dir: str | Path | None,
    params: BuildParameters | None = None,
    progress: Progress | None = None,
) -> WorkspaceModel:
    """The cached model when the cache holds one for exactly this input, else a new build
    (then written to the cache). ``cache_dir=None`` disables the cache."""
    params = params or BuildParameters()
    if cache_dir is None:
        return build_workspace(hand, finger, params, progress)
    key = cache_key(hand, hand.finger(finger), params)
    path = Path(cache_dir) / f"workspace-{hand.name}-{finger}-{key}.npz"
    model = _load_kept(path)
    if model is not None:
        return model
    model = build_workspace(hand, finger, params, progress)
    save_model(model, path)
    return model
