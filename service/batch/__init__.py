"""Batch planning: thousands of plan requests from a JSON Lines file, on local worker
processes or a Ray cluster, written as they finish (Parquet rows and a JSON Lines journal
of the full plans), resumable, with a per-plan deadline (docs/batch.md)."""

from service.batch.inputs import BadLine, Task, expand, read_tasks
from service.batch.local import LocalEngine
from service.batch.output import BatchOutput, read_results
from service.batch.run import BadInputError, BatchReport, Progress, run_batch
from service.batch.runner import Outcome, PlanRunner, RunnerConfig

__all__ = [
    "BadInputError",
    "BadLine",
    "BatchOutput",
    "BatchReport",
    "LocalEngine",
    "Outcome",
    "PlanRunner",
    "Progress",
    "RunnerConfig",
    "Task",
    "expand",
    "read_results",
    "read_tasks",
    "run_batch",
]
