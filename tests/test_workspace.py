"""The inverse-kinematic workspace model: bins, best configurations, field, lookup, cache."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import robot_models.workspace as ws
import robot_models.workspace.cache as ws_cache
from robot_models.fingertip_ik import reach_points
from robot_models.hand import Hand
from robot_models.workspace import BIN_SIZE, BuildParameters, WorkspaceModel, load_or_build

PARAMS = BuildParameters()  # the defaults: 2^18 samples, 30 refinement iterations


@pytest.fixture(scope="module")
def index_model(utah: Hand, tmp_path_factory: pytest.TempPathFactory) -> WorkspaceModel:
    return load_or_build(utah, "index", tmp_path_factory.mktemp("ws"), PARAMS)


@pytest.fixture(scope="module")
def random_configs(utah: Hand):
    """Independent uniform samples (not the builder's Sobol points), binned."""
    f = utah.finger("index")
    rng = np.random.default_rng(12345)
    Q = f.lower + rng.uniform(size=(20000, f.dof)) * (f.upper - f.lower)
    p, idx = f.batch_index(Q)
    return Q, p, idx


def test_bins_are_the_papers_quarter_inch(index_model: WorkspaceModel) -> None:
    assert index_model.resolution == pytest.approx(0.25 * 0.0254) == BIN_SIZE


def test_best_configuration_reaches_its_bin(utah: Hand, index_model: WorkspaceModel) -> None:
    """Every recorded configuration puts the fingertip centre inside its own bin."""
    f = utah.finger("index")
    p, idx = f.batch_index(index_model.configs)
    np.testing.assert_array_equal(np.floor(p / index_model.resolution), index_model.bins)
    np.testing.assert_allclose(idx, index_model.index, rtol=1e-12)
    assert np.all(index_model.configs >= f.lower) and np.all(index_model.configs <= f.upper)


def test_best_index_beats_random_configurations(
    index_model: WorkspaceModel, random_configs
) -> None:
    """The recorded maximum is >= the index of independent random configurations in its bin
    (for 99.5 % of them; the rest within 25 %)."""
    _, p, idx = random_configs
    rows = [index_model.row(x) for x in p]
    pairs = np.array(
        [(v, index_model.index[r]) for v, r in zip(idx, rows, strict=True) if r is not None]
    )
    assert len(pairs) > 19000
    assert np.mean(pairs[:, 1] >= pairs[:, 0]) >= 0.995
    assert np.all(pairs[:, 1] >= pairs[:, 0] / 1.25)


def test_reachable_bins_cover_random_reach(index_model: WorkspaceModel, random_configs) -> None:
    """Almost every bin an independent random configuration reaches is marked reachable."""
    _, p, _ = random_configs
    missed = sum(index_model.row(x) is None for x in p)
    assert missed / len(p) < 1e-3
    assert not index_model.reachable([0.0, 0.0, -0.5])  # behind the palm, far away


def test_field_gradient_matches_finite_differences(index_model: WorkspaceModel) -> None:
    rng = np.random.default_rng(3)
    pts = index_model.centres[rng.choice(len(index_model.bins), 20)] + rng.normal(0, 0.002, (20, 3))
    g = index_model.gradient(pts)
    eps = 1e-6
    for k in range(3):
        e = np.zeros(3)
        e[k] = eps
        num = (index_model.field(pts + e) - index_model.field(pts - e)) / (2 * eps)
        np.testing.assert_allclose(g[:, k], num, rtol=1e-5, atol=1e-9 * np.abs(g).max())
    # both from one kernel: the same numbers as the two calls, bit for bit
    value, grad = index_model.field_and_gradient(pts)
    np.testing.assert_array_equal(value, index_model.field(pts))
    np.testing.assert_array_equal(grad, g)


def test_remembered_points_give_the_same_field(index_model: WorkspaceModel) -> None:
    """A single point asked again is answered from memory: the numbers ``field`` and
    ``gradient`` give for it, bit for bit, in arrays of the caller's own (changing one
    changes nothing remembered)."""
    pts = index_model.centres[:12] + 0.3 * index_model.resolution
    fresh = [(index_model.field(p), index_model.gradient(p)) for p in pts]
    for _ in range(2):  # more points than the memory holds, twice over
        for p, (value, grad) in zip(pts, fresh, strict=True):
            v, g = index_model.field_and_gradient(p)
            assert np.array_equal(v, value) and np.array_equal(g, grad)
            v[0], g[0] = -1.0, np.nan
    v, g = index_model.field_and_gradient(pts[-1])
    assert np.array_equal(v, fresh[-1][0]) and np.array_equal(g, fresh[-1][1])


def test_field_is_the_smoothed_index(index_model: WorkspaceModel) -> None:
    """Inside, the field is a local average of the binned index; far outside it is 0."""
    inner = index_model.centres[np.argsort(index_model.index)[len(index_model.index) // 2]]
    nearby = np.linalg.norm(index_model.centres - inner, axis=1) < 3 * index_model.resolution
    lo, hi = index_model.index[nearby].min(), index_model.index[nearby].max()
    assert lo * 0.5 <= index_model.field(inner)[0] <= hi
    assert index_model.field([[0.0, 0.0, -0.5]])[0] == pytest.approx(0.0, abs=1e-30)


def test_field_of_a_uniform_index_is_that_value_inside() -> None:
    """The kernel is normalized: a large block of bins of index 1 gives f = 1 at its middle."""
    r = np.arange(-6, 6)
    bins = np.stack(np.meshgrid(r, r, r, indexing="ij"), -1).reshape(-1, 3)
    m = WorkspaceModel(
        "x",
        0.01,
        bins.astype(np.int64),
        np.zeros((len(bins), 1)),
        np.ones(len(bins)),
        smoothing=1.0,
    )
    assert m.field([[0.0, 0.0, 0.0]])[0] == pytest.approx(1.0, rel=1e-6)


def test_lookup_hits_the_point_exactly(
    utah: Hand, index_model: WorkspaceModel, random_configs
) -> None:
    f = utah.finger("index")
    _, p, _ = random_configs
    for x in p[:30]:
        res = index_model.lookup(f, x)
        assert res.reached, res
        assert np.linalg.norm(f.fingertip(res.q) - x) < 1e-6
        assert f.within_limits(res.q)


def test_lookup_of_an_unreachable_point_says_so(utah: Hand, index_model: WorkspaceModel) -> None:
    res = index_model.lookup(utah.finger("index"), np.array([0.0, 0.03, 0.3]))
    assert not res.reached and res.error > 0.1


def test_cache_returns_the_same_model(utah: Hand, tmp_path, monkeypatch) -> None:
    """A second load comes from the cache (no build) and equals the first."""
    params = BuildParameters(samples=2**12, refine_iterations=3)
    first = load_or_build(utah, "ring", tmp_path, params)
    files = list(tmp_path.glob("*.npz"))
    assert len(files) == 1

    def no_build(*args, **kwargs):
        raise AssertionError("rebuilt although cached")

    monkeypatch.setattr(ws_cache, "build_workspace", no_build)
    again = load_or_build(utah, "ring", tmp_path, params)
    for name in ("bins", "configs", "index"):
        np.testing.assert_array_equal(getattr(again, name), getattr(first, name))
    assert again.resolution == first.resolution and again.build_time_s == first.build_time_s


def test_cache_is_keyed_by_parameters_and_survives_corruption(utah: Hand, tmp_path) -> None:
    a = BuildParameters(samples=2**12, refine_iterations=0)
    b = BuildParameters(samples=2**12, refine_iterations=0, resolution=0.01)
    load_or_build(utah, "ring", tmp_path, a)
    load_or_build(utah, "ring", tmp_path, b)
    files = sorted(tmp_path.glob("*.npz"))
    assert len(files) == 2
    files[0].write_bytes(b"not a numpy file")
    m = load_or_build(utah, "ring", tmp_path, a)  # rebuilt, not crashed
    assert len(m.bins) > 100
    assert not list(tmp_path.glob("*.tmp"))  # nothing half-written left behind


def test_third_party_finger_workspace(allegro: Hand) -> None:
    """The Allegro URDF goes through the same builder."""
    m = ws.build_workspace(allegro, "thumb", BuildParameters(samples=2**14, refine_iterations=5))
    f = allegro.finger("thumb")
    p, _ = f.batch(m.configs)
    np.testing.assert_array_equal(np.floor(p / m.resolution), m.bins)
    assert len(m.bins) > 200


def test_reach_points_puts_a_batch_of_tips_on_reachable_targets(utah: Hand) -> None:
    """Damped least-squares steps from nearby configurations land every tip on its target,
    within the joint limits; with a tolerance they stop once all are within it."""
    f = utah.finger("index")
    rng = np.random.default_rng(5)
    Q = f.lower + rng.uniform(0.2, 0.8, size=(50, f.dof)) * (f.upper - f.lower)
    X, _ = f.batch(Q)
    Q0 = np.clip(Q + rng.normal(0, 0.05, Q.shape), f.lower, f.upper)
    R = reach_points(f, Q0, X, 30)
    p, _ = f.batch(R)
    assert np.max(np.linalg.norm(p - X, axis=1)) < 1e-9
    assert all(f.within_limits(q, tol=0.0) for q in R)
    np.testing.assert_array_equal(reach_points(f, Q, X, 30, tol=1e-6), Q)  # already there


def test_reach_points_respects_the_joint_limits_on_an_unreachable_target(utah: Hand) -> None:
    f = utah.finger("index")
    R = reach_points(f, f.nominal[None], np.array([[0.0, 0.03, 0.3]]), 20)
    assert f.within_limits(R[0])
    assert np.linalg.norm(f.fingertip(R[0]) - [0.0, 0.03, 0.3]) > 0.1


def test_importing_the_model_leaves_scipy_stats_out() -> None:
    """scipy.stats (about 0.4 s) is imported by the builder only when it samples."""
    code = "import sys, robot_models.workspace; print('scipy.stats' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
