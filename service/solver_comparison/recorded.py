"""Instances from real plans: the examples' plan requests and the final contact systems the
Conditioning agent reaches for them (workspace models from the settings cache)."""

from __future__ import annotations

from robot_models.contact import PointContact
from schemas.plan import PlanRequest
from service.examples import examples_dir
from service.planning import plan_problem
from service.settings import get_settings
from solvers.society.conditioning_agent import ConditioningAgent
from solvers.subproblems.contact_system import ContactSystem
from solvers.subproblems.task import TaskSet

RecordedState = tuple[str, ContactSystem, list[PointContact], TaskSet]


def example_request(name: str) -> PlanRequest:
    """The plan request of the example ``name`` (examples/NAME.json)."""
    return PlanRequest.model_validate_json((examples_dir() / f"{name}.json").read_text())


def plan_states(names: list[str]) -> list[RecordedState]:
    """(example, final contact system, its contacts, the task set) per example."""
    out = []
    for name in names:
        agent = ConditioningAgent(plan_problem(example_request(name), get_settings().cache_dir))
        plan = agent.run()
        contacts = agent.model.contacts(plan.state)
        out.append((name, agent.model.system(plan.state, contacts), contacts, agent.tasks))
    return out
