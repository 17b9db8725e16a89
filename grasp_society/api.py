"""The library calls behind ``grasp_society``: requests in (a path, JSON text, a mapping or
the wire model), wire results out, with the same validation as the CLI and the service."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from robot_models.arm import Arm
from robot_models.errors import RobotModelError
from robot_models.hand import Hand
from robot_models.registry import load_arm as _load_arm
from robot_models.registry import load_hand as _load_hand
from robot_models.workspace import BuildParameters
from schemas.analysis import Analysis, AnalysisRequest
from schemas.plan import Plan, PlanRequest
from schemas.simulation import Simulation
from service.errors import InvalidRequestError
from service.examples import EXAMPLE_PLANS, examples_dir
from service.settings import get_settings

M = TypeVar("M", bound=BaseModel)
Source = Mapping[str, Any] | str | Path  # a mapping, JSON text or a JSON file


class InvalidRequest(ValueError):  # noqa: N818 (the name a user looks for)
    """A request that cannot be planned or analyzed as given: the message names the field."""


def _request(request: object, model: type[M]) -> M:
    """``request`` as ``model``: the model itself, a mapping, JSON text or a JSON file."""
    if isinstance(request, model):
        return request
    try:
        if isinstance(request, Path) or (
            isinstance(request, str) and not request.lstrip().startswith("{")
        ):
            try:
                text = Path(request).read_text(encoding="utf-8")
            except OSError as exc:
                raise InvalidRequest(f"cannot read {request}: {exc.strerror}") from None
            return model.model_validate_json(text)
        if isinstance(request, str):
            return model.model_validate_json(request)
        if isinstance(request, Mapping):
            return model.model_validate(dict(request))
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"]) or "(body)"
        raise InvalidRequest(f"invalid request: {where}: {first['msg']}") from None
    raise InvalidRequest(
        f"a {model.__name__} is a {model.__name__}, a mapping, JSON text or a path; "
        f"not {type(request).__name__}"
    )


def plan(
    request: PlanRequest | Source, progress: Callable[[float, str], None] | None = None
) -> Plan:
    """Plan a grasp. The first plan with a hand builds its workspace models into the cache
    (``GRASP_SOCIETY_CACHE_DIR``, seconds; ``progress(fraction, message)`` hears of it);
    later plans load them. An unreachable or infeasible task is a plan with that status."""
    from service.planning import check_fingers, run_plan

    req = _request(request, PlanRequest)
    s = get_settings()
    params = BuildParameters(resolution=s.workspace_resolution, samples=s.workspace_samples)
    try:
        check_fingers(req)
        return run_plan(req, s.cache_dir, params, progress or (lambda f, m: None))
    except (InvalidRequestError, RobotModelError) as exc:
        raise InvalidRequest(str(exc)) from None


def analyze(request: AnalysisRequest | Source) -> Analysis:
    """Evaluate a given grasp (contacts by point, or a hand's fingertips at a pose)."""
    from service.planning import run_analysis

    req = _request(request, AnalysisRequest)
    try:
        return run_analysis(req)
    except (InvalidRequestError, RobotModelError) as exc:
        raise InvalidRequest(str(exc)) from None


def simulate(
    request: PlanRequest | Source,
    planned: Plan | None = None,
    options: Mapping[str, Any] | None = None,
) -> Simulation:
    """Execute a plan in physics (MuJoCo: docs/physics.md) and say whether it holds under
    gravity and the six pushes; ``planned`` None plans ``request`` first. ``options`` are
    the ``SimulationOptions`` fields (thresholds, push, times)."""
    from schemas.simulation import SimulationOptions
    from service.simulation import plan_hand_commands, run_simulation

    req = _request(request, PlanRequest)
    p = plan(req) if planned is None else planned
    opts = _request(dict(options or {}), SimulationOptions)
    try:
        return run_simulation(req, p, plan_hand_commands(p), opts)
    except (InvalidRequestError, RobotModelError) as exc:
        raise InvalidRequest(str(exc)) from None


def load_hand(name: str) -> Hand:
    """A hand by name (bundled, from example-robot-data, or uploaded to this machine)."""
    return _load_hand(name)


def load_arm(name: str) -> Arm:
    """An arm by name (``puma560``; ``panda`` and ``ur5`` with example-robot-data)."""
    return _load_arm(name)


def examples() -> tuple[str, ...]:
    """The names of the example plan requests that ship with the package."""
    return EXAMPLE_PLANS


def example(name: str) -> PlanRequest:
    """One example plan request by name (see ``examples()``)."""
    if name not in EXAMPLE_PLANS:
        raise InvalidRequest(f"no example {name!r}; examples: {', '.join(EXAMPLE_PLANS)}")
    text = (examples_dir() / f"{name}.json").read_text(encoding="utf-8")
    return PlanRequest.model_validate_json(text)
