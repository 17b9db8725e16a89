"""Shared test helpers: finite differences and tiny inline models."""

from __future__ import annotations

import gc
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np

PLANAR_L1, PLANAR_L2 = 0.05, 0.03

PLANAR_TWO_LINK_URDF = f"""<?xml version="1.0"?>
<robot name="planar">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>
  <link name="l1"/>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="{PLANAR_L1} 0 0"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="2.5" effort="1" velocity="1"/></joint>
  <link name="l2"/>
  <joint name="tipj" type="fixed"><parent link="l2"/><child link="tip"/>
    <origin xyz="{PLANAR_L2} 0 0"/></joint>
  <link name="tip"/>
</robot>
"""

PLANAR_SPEC = {
    "name": "planar",
    "kind": "hand",
    "urdf": "inline",
    "palm_frame": "base",
    "fingers": {"index": {"tip_frame": "tip", "tip_radius": 0.005}},
}


def numerical_jacobian(
    f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, eps: float = 1e-6
) -> np.ndarray:
    """Central differences of f at x; columns are d f / d x_j (f may return any shape)."""
    x = np.asarray(x, dtype=float)
    cols = []
    for j in range(x.size):
        e = np.zeros_like(x)
        e.flat[j] = eps
        cols.append((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * eps))
    return np.stack(cols, axis=-1)


def record_plans(agent, monkeypatch) -> list:
    """Every plan the Conditioning agent ``agent`` makes from a start, in order (its
    ``_plan_from`` wrapped for the test's duration)."""
    own: list = []
    plan_from = agent._plan_from

    def recorded(state, t0):
        own.append(plan_from(state, t0))
        return own[-1]

    monkeypatch.setattr(agent, "_plan_from", recorded)
    return own


@contextmanager
def no_client_gc() -> Iterator[None]:
    """The test process's garbage collector off while a stall probe times the server: a
    full collection of the suite's heap pauses every thread of the test process for 0.1 s
    or more (measured: 103 ms after four test modules), which the probe would count as the
    server's latency."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def touches_first_where_distances_say(
    surface, path: np.ndarray, reach: float, got: tuple[int, float] | None
) -> bool:
    """Assert that ``got`` (a ``first_within`` answer for ``path``) is the first point of the
    path whose ``signed_distance``, taken point by point, is at most ``reach``, at that
    distance (1e-12), or None when no point is; return whether the path touches."""
    import pytest

    d = np.array([surface.signed_distance(x) for x in path])
    within = np.flatnonzero(d <= reach)
    if not len(within):
        assert got is None
        return False
    assert got is not None and got[0] == within[0]
    assert got[1] == pytest.approx(d[within[0]], abs=1e-12)
    return True
