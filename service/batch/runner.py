"""The worker side of a batch, the same for every engine: a ``PlanRunner`` keeps the hands,
arms and workspace models it has loaded (warm) and plans one request at a time, returning
an ``Outcome`` (the plan's JSON, or the kind of failure and why). Nothing here knows which
engine called it, so a request plans identically on local processes and on Ray.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from service.errors import FailureKind

# What a worker imports before its first task (a fork server preloads them once).
PLANNER_MODULES = (
    "robot_models.registry",
    "robot_models.workspace",
    "schemas.plan",
    "service.mappers.geometry",
    "service.mappers.plan",
    "service.planning",
    "service.worker",
    "solvers.society.conditioning_agent",
)
SIMULATION_MODULES = ("service.simulation",)  # MuJoCo: only for --simulate


@dataclass(frozen=True)
class RunnerConfig:
    """What every worker needs to load models: shipped once per worker, not per task."""

    cache_dir: str
    samples: int
    resolution: float
    uploads_dir: str | None = None
    simulate: bool = False  # also execute each plan in physics (the Actuation agent)

    @property
    def modules(self) -> tuple[str, ...]:
        return PLANNER_MODULES + (SIMULATION_MODULES if self.simulate else ())


@dataclass(frozen=True)
class Outcome:
    """A task's result: ``plan`` (the wire Plan, JSON) or ``failure`` with ``detail``."""

    plan_id: str
    plan: str | None
    failure: FailureKind | None = None
    detail: str = ""
    seconds: float = 0.0  # [s] wall time in the worker
    worker: str = ""
    simulation: str | None = None  # the wire Simulation, JSON (with ``simulate``)


class PlanRunner:
    """Plans requests with models loaded once per worker process."""

    def __init__(self, config: RunnerConfig, worker: str = "") -> None:
        import importlib

        from robot_models.registry import add_spec_dir
        from robot_models.workspace import BuildParameters

        for name in config.modules:  # before the first task: no deadline pays for imports
            importlib.import_module(name)

        if config.uploads_dir is not None:
            add_spec_dir(Path(config.uploads_dir))
        self.config, self.worker = config, worker
        self.params = BuildParameters(resolution=config.resolution, samples=config.samples)

    def plan(self, plan_id: str, request_json: str) -> tuple[str, str | None]:
        """The plan's JSON (``service.planning.run_plan``: the workspace models stay loaded
        in this process between tasks) and, with ``simulate``, its simulation's
        (``service.simulation.run_simulation``)."""
        from schemas.plan import PlanRequest
        from service.planning import check_fingers, run_plan

        req = PlanRequest.model_validate_json(request_json)
        check_fingers(req)
        plan = run_plan(req, Path(self.config.cache_dir), self.params, lambda f, m: None)
        if plan.id != plan_id:  # the batch keys a request by the same hash
            raise RuntimeError(f"plan id {plan.id} is not the batch's {plan_id}")
        if not self.config.simulate:
            return plan.model_dump_json(), None
        from service.simulation import plan_hand_commands, run_simulation

        sim = run_simulation(req, plan, plan_hand_commands(plan))
        return plan.model_dump_json(), sim.model_dump_json()

    def run(self, plan_id: str, request_json: str) -> Outcome:
        """Plan one task; any exception is a failed Outcome, never raised."""
        from service.worker import failed

        t0 = time.perf_counter()
        try:
            text, sim = self.plan(plan_id, request_json)
        except Exception as exc:
            f = failed(exc)
            return Outcome(plan_id, None, f.kind, f.detail, time.perf_counter() - t0, self.worker)
        seconds = time.perf_counter() - t0
        return Outcome(plan_id, text, None, "", seconds, self.worker, sim)
