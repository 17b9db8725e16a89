"""Batch planning (service/batch, ``grasp-society batch``): bad lines reported by number,
``--strict`` stops, a kill -9 leaves readable output and the next run finishes the rest,
a deadline kills and records, the local and Ray engines give the same plans as
``run_plan`` in-process, the summary agrees with the journal."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from schemas.plan import Plan, PlanRequest
from service.batch import BadLine, LocalEngine, RunnerConfig, read_results, read_tasks, run_batch
from service.batch.inputs import expand
from service.batch.summary import summarize
from service.examples import examples_dir
from service.planning import run_plan

EXAMPLES = examples_dir()
EXE = shutil.which("grasp-society")
TIMING = {"solver"}  # the only part of a plan that differs between runs


def _example(name: str, **options: object) -> dict:
    doc = json.loads((EXAMPLES / f"{name}.json").read_text())
    doc["options"] = {**doc.get("options", {}), **options}
    return doc


def _two_sites(k: int) -> dict:
    """The paper's Fig. 4 request from its k-th start (a different plan for each k)."""
    doc = _example("fig4_two_sites", max_iterations=8)
    doc["initial"]["contacts"]["migrating"]["u"] = 0.3 + 0.15 * k
    return doc


def _write(path: Path, lines: list[str]) -> Path:
    path.write_text("".join(line + "\n" for line in lines))
    return path


def _cli(*args: str, env: dict) -> subprocess.CompletedProcess:
    cmd = [EXE] if EXE else [sys.executable, "-m", "service.cli"]
    return subprocess.run(
        [*cmd, "batch", *args],
        capture_output=True,
        text=True,
        timeout=240,
        env={**os.environ, **env},
    )


@pytest.fixture(scope="module")
def env(workspace_cache) -> dict:
    cache, params = workspace_cache
    return {
        "GRASP_SOCIETY_CACHE_DIR": str(cache),
        "GRASP_SOCIETY_WORKSPACE_SAMPLES": str(params.samples),
    }


@pytest.fixture(scope="module")
def config(workspace_cache) -> RunnerConfig:
    cache, params = workspace_cache
    return RunnerConfig(str(cache), params.samples, params.resolution)


def _journal(out: Path) -> dict[str, dict]:
    return {
        d["plan_id"]: d for d in map(json.loads, (out / "plans.jsonl").read_text().splitlines())
    }


def test_generator_spec_expands_to_every_combination() -> None:
    """objects x hands x poses x seeds, each combination once, its fields set."""
    spec = {
        "generate": {
            "base": {"task": {"stability": [1, 1, 1, 1, 1, 1]}},
            "objects": [{"type": "sphere", "radius": 0.04}, {"type": "cylinder"}],
            "hands": [{"hand": "utah_mit", "fingers": ["thumb", "index"]}, {"fingers": ["a"]}],
            "poses": [{"position": [0.5, 0, 0.3]}, {"position": [0.5, 0.1, 0.3]}],
            "seeds": [0, 1, 2],
        }
    }
    docs = list(expand(spec))
    assert len(docs) == 2 * 2 * 2 * 3
    reqs = [PlanRequest.model_validate(d) for d in docs]
    combos = {
        (r.object.type, tuple(r.fingers), r.object.pose.position[1], r.options.seed) for r in reqs
    }
    assert len(combos) == 24
    assert docs[-1]["object"]["type"] == "cylinder" and docs[-1]["options"]["seed"] == 2
    assert docs[-1]["task"] == {"stability": [1, 1, 1, 1, 1, 1]}


def test_malformed_lines_reported_by_number_and_skipped(tmp_path, env) -> None:
    """Lines 2 (not JSON), 4 (no fingers) and 7 (a malformed generator) are reported with
    their numbers and skipped; the rest plan (a generator line as its requests, a repeated
    request once); with --strict the first bad line stops the run before any plan, and the
    results written before stay as they were."""
    good = [json.dumps(_two_sites(k)) for k in range(2)]
    generator = {"generate": {"base": _two_sites(2), "seeds": [0, 1]}}
    lines = [
        good[0],
        "{not json",
        "",
        json.dumps({"fingers": []}),
        good[1],
        json.dumps(generator),
        json.dumps({"generate": {"seeds": 3}}),
        good[0],  # a duplicate: planned once
    ]
    path = _write(tmp_path / "req.jsonl", lines)
    items = list(read_tasks(path))
    assert [i.line for i in items if isinstance(i, BadLine)] == [2, 4, 7]
    out = tmp_path / "out"
    res = _cli(str(path), "--out", str(out), "--workers", "1", env=env)
    assert res.returncode == 1, res.stderr  # lines were rejected
    for n in (2, 4, 7):
        assert f"req.jsonl:{n}:" in res.stderr
    assert "Traceback" not in res.stderr
    assert [r["line"] for r in json.loads((out / "rejected.json").read_text())] == [2, 4, 7]
    rows = read_results(out).to_pylist()
    assert sorted((r["line"], r["index"], r["seed"]) for r in rows) == [
        (1, 0, 0),
        (5, 0, 0),
        (6, 0, 0),
        (6, 1, 1),
    ]
    before = (out / "plans.jsonl").read_bytes()
    strict = _cli(str(path), "--out", str(out), "--strict", env=env)
    assert strict.returncode == 2
    assert "req.jsonl:2:" in strict.stderr and "Traceback" not in strict.stderr
    assert (out / "plans.jsonl").read_bytes() == before
    assert read_results(out).num_rows == 4


@pytest.mark.slow
def test_kill_9_leaves_readable_output_and_the_next_run_finishes(tmp_path, env) -> None:
    """kill -9 of the batch process mid-run: its workers exit too, every file reads, and a
    second run plans only what is missing, so each request is planned exactly once."""
    n = 6
    path = _write(tmp_path / "req.jsonl", [json.dumps(_two_sites(k)) for k in range(n)])
    out = tmp_path / "out"
    cmd = [EXE] if EXE else [sys.executable, "-m", "service.cli"]
    proc = subprocess.Popen(
        [*cmd, "batch", str(path), "--out", str(out), "--workers", "1"],
        env={**os.environ, **env},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    journal = out / "plans.jsonl"
    t0 = time.monotonic()
    while time.monotonic() - t0 < 180:
        if journal.exists() and journal.read_bytes().count(b"\n") >= 2:
            break
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)  # the batch process only: its workers see it gone
    proc.wait()
    t1 = time.monotonic()
    while time.monotonic() - t1 < 20:
        try:
            os.killpg(proc.pid, 0)  # anyone left of its process group?
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        os.killpg(proc.pid, signal.SIGKILL)
        pytest.fail("workers outlived the killed batch process")
    first = len(_journal(out))
    assert 2 <= first < n, "the kill came after the run"
    read_results(out)  # the Parquet parts read (possibly behind the journal)
    # As if the kill had come inside the journal's last append and before a part's rename:
    with journal.open("ab") as fh:
        fh.write(b'{"plan_id": "torn')
    for part in (out / "results").glob("*.parquet"):
        part.rename(part.with_name(part.name + ".tmp"))
    res = _cli(str(path), "--out", str(out), "--workers", "1", env=env)
    assert res.returncode == 0, res.stderr
    assert f"{first} done before, {n - first} planned" in res.stdout
    plans = _journal(out)
    assert len(journal.read_text().splitlines()) == n == len(plans)
    ids = read_results(out).column("plan_id").to_pylist()
    assert sorted(ids) == sorted(plans) and len(set(ids)) == n
    for part in (out / "results").glob("*"):
        assert part.suffix == ".parquet"
        pq.read_table(part)


@pytest.mark.slow
def test_deadline_kills_records_and_a_second_run_retries(tmp_path, config) -> None:
    """A plan past the batch deadline: its worker is killed, the failure recorded (not
    fatal: the next plan still runs); the next run, without the deadline, retries it."""
    # The paper's virtual-displacement hand search: Fig. 7 in about 2.3 s warm here (the default
    # gradient step plans it in 0.7 s, too near a deadline on a slow machine).
    slow = json.dumps(_example("fig7_four_fingers", hand_method="virtual"))
    path = _write(tmp_path / "req.jsonl", [slow, json.dumps(_two_sites(0))])
    out = tmp_path / "out"

    def local() -> LocalEngine:
        return LocalEngine(config, 1)

    # The slow plan takes about 6x the deadline; the two-site one about 0.05 s, 1/7 of it.
    first = run_batch(path, out, local, config, deadline_s=0.4)
    assert (first.planned, first.failed) == (1, 1)
    failure = json.loads((out / "failures.jsonl").read_text().splitlines()[0])
    assert failure["line"] == 1 and failure["kind"] == "deadline"
    assert summarize(out).failed == 1
    second = run_batch(path, out, local, config)
    assert (second.already_done, second.planned, second.failed) == (1, 1, 0)
    assert summarize(out).failed == 0 and summarize(out).plans == 2


@pytest.mark.slow
def test_local_and_ray_engines_give_the_plans_of_run_plan(tmp_path, config) -> None:
    """The same input on local processes and on Ray (local, 2 workers): the same plans,
    and each the plan ``run_plan`` gives in-process (the id the request's hash)."""
    ray = pytest.importorskip("ray")
    from service.batch.ray_engine import RayEngine

    docs = [_two_sites(0), _two_sites(1), _example("fig5_index_isotropic", max_iterations=10)]
    path = _write(tmp_path / "req.jsonl", [json.dumps(d) for d in docs])
    local = run_batch(path, tmp_path / "local", lambda: LocalEngine(config, 2), config)
    try:
        remote = run_batch(path, tmp_path / "ray", lambda: RayEngine(config, "local", 2), config)
    finally:
        ray.shutdown()
    assert local.planned == remote.planned == 3
    a, b = _journal(tmp_path / "local"), _journal(tmp_path / "ray")
    assert set(a) == set(b)
    assert {d["worker"].split("-")[0] for d in b.values()} == {"ray"}
    cache = Path(config.cache_dir)
    from robot_models.workspace import BuildParameters

    params = BuildParameters(resolution=config.resolution, samples=config.samples)
    for doc in docs:
        here = run_plan(PlanRequest.model_validate(doc), cache, params)
        for journal in (a, b):
            plan = journal[here.id]["plan"]
            plan.pop("solver")
            assert plan == json.loads(here.model_dump_json(exclude=TIMING))
    table = read_results(tmp_path / "ray")
    s = summarize(tmp_path / "ray")
    assert s.plans == 3 == table.num_rows
    held = [d for d in b.values() if d["plan"]["forces"]["holds"]]
    assert sum(g.held for g in s.groups) == len(held)
    assert {g.hand for g in s.groups} == {"-", "utah_mit"}


@pytest.mark.slow
def test_simulate_records_physics_beside_each_plan_and_keeps_the_held(tmp_path, config) -> None:
    """--simulate: each plan's journal line carries its simulation, the one
    ``run_simulation`` gives in-process for that plan; results/ has a row for a plan exactly
    when it held under every push."""
    from dataclasses import replace

    from service.simulation import plan_hand_commands, run_simulation

    doc = _two_sites(0)
    path = _write(tmp_path / "req.jsonl", [json.dumps(doc)])
    sim_config = replace(config, simulate=True)
    report = run_batch(path, tmp_path / "out", lambda: LocalEngine(sim_config, 1), sim_config)
    assert report.planned == 1
    (entry,) = _journal(tmp_path / "out").values()
    req = PlanRequest.model_validate(doc)
    plan = Plan.model_validate(entry["plan"])
    here = run_simulation(req, plan, plan_hand_commands(plan))
    got = entry["simulation"]
    assert (got["status"], got["held_all"]) == (here.status, here.held_all)
    assert [d["displacement"] for d in got["directions"]] == pytest.approx(
        [d.displacement for d in here.directions], abs=1e-9
    )
    rows = read_results(tmp_path / "out").to_pylist()
    assert entry["kept"] == here.held_all == (len(rows) == 1)
    if rows:
        assert rows[0]["simulation"] == here.status and rows[0]["sim_held"]
