"""The worker side of a batch, the same for every engine: a ``PlanRunner`` keeps the hands,
arms and workspace models it has loaded (warm) and plans one request at a time, returning
an ``Outcome`` (the plan's JSON, or the kind of failure and why). Nothing here knows which
engine called it, so a request plans identically on local processes and on Ray.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from service.errors import FailureKind

if TYPE_CHECKING:
    from robot_models.workspace import WorkspaceModel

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
        self._workspaces: dict[tuple[str, str], WorkspaceModel] = {}

    def workspace(self, hand_name: str, finger: str) -> WorkspaceModel:
        """The finger's workspace model, from this worker's memory after the first load."""
        from robot_models.registry import load_hand
        from robot_models.workspace import load_or_build

        key = (hand_name, finger)
        model = self._workspaces.get(key)
        if model is None:
            hand = load_hand(hand_name)
            model = load_or_build(hand, finger, self.config.cache_dir, self.params)
            self._workspaces[key] = model
        return model

    def plan(self, plan_id: str, request_json: str) -> tuple[str, str | None]:
        """The plan's JSON (exactly what ``service.planning.run_plan`` gives) and, with
        ``simulate``, its simulation's (``service.simulation.run_simulation``)."""
        from robot_models.registry import load_hand
        from schemas.plan import PlanRequest
        from service.mappers.geometry import surface_of
        from service.mappers.plan import plan_out, plan_problem_of
        from service.planning import arm_reach, check_fingers
        from solvers.society import conditioning_agent

        req = PlanRequest.model_validate_json(request_json)
        check_fingers(req)
        hand = load_hand(req.hand) if req.hand is not None else None
        workspaces = {} if hand is None else {f: self.workspace(hand.name, f) for f in req.fingers}
        problem = plan_problem_of(req, surface_of(req.object), hand, workspaces)
        result = conditioning_agent.plan(problem)
        plan = arm_reach(req, plan_out(plan_id, req, result))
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
