"""The batch's output folder, written so that an interrupted run (Ctrl-C, kill -9) leaves
nothing corrupt and the next run resumes:

- ``plans.jsonl``: the journal, one line per finished plan ``{"plan_id", "line", "index",
  "seconds", "worker", "plan"}``, each appended by one ``write`` and flushed; a torn last
  line (a crash inside that write) is cut off when the folder is opened again;
- ``failures.jsonl``: one line per failed attempt (kind, detail), in the same way;
- ``results/part-NNNNNN.parquet``: the plans' rows (``columns.SCHEMA_FIELDS``), written in
  parts, each to a temporary file then renamed; the journal is the truth, and a plan in it
  without a row (a crash between the two) gets its row when the folder is opened again;
- ``rejected.json``: the input lines that were not requests, rewritten at each run.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from schemas.plan import Plan, PlanRequest
from service.batch.columns import SCHEMA_FIELDS, row_of
from service.batch.inputs import BadLine, Task
from service.batch.runner import Outcome

_TYPES = {
    "string": pa.string(),
    "int64": pa.int64(),
    "double": pa.float64(),
    "bool": pa.bool_(),
    "list<string>": pa.list_(pa.string()),
    "list<double>": pa.list_(pa.float64()),
}
SCHEMA = pa.schema([(name, _TYPES[t]) for name, t in SCHEMA_FIELDS])
FLUSH_ROWS = 64  # rows per Parquet part (or fewer, at FLUSH_S or the run's end)
FLUSH_S = 10.0


def journal_lines(path: Path, repair: bool = False) -> Iterator[dict[str, Any]]:
    """The whole lines of a journal; a torn tail (no newline, or not JSON) is skipped, and
    with ``repair`` cut off (only the run that owns the folder repairs it)."""
    if not path.exists():
        return
    with path.open("rb+" if repair else "rb") as fh:
        good = 0
        for raw in fh:
            if not raw.endswith(b"\n"):
                break
            try:
                doc = json.loads(raw)
            except json.JSONDecodeError:
                break
            good += len(raw)
            yield doc
        if repair:
            fh.truncate(good)


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    tmp.replace(path)


class FolderBusyError(Exception):
    """Another run is writing to the same output folder."""


class BatchOutput:
    """The output folder, opened for a run: what is done, what failed; appends results."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.parts = folder / "results"
        self.parts.mkdir(parents=True, exist_ok=True)
        self._lock = (folder / ".lock").open("a")  # released by the kernel, even on kill -9
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            raise FolderBusyError(f"another batch run is writing to {folder}") from None
        for tmp in self.parts.glob("*.tmp"):
            tmp.unlink()  # a part that was never renamed: its plans are in the journal
        self._rows: list[dict[str, Any]] = []
        self._flushed = time.monotonic()
        parts = list(self.parts.glob("part-*.parquet"))
        self._part = max((int(p.stem.split("-")[1]) for p in parts), default=0)
        self.done = self._resume(parts)  # plan ids in the journal
        self.failed: dict[str, dict[str, Any]] = {}  # the last failure of each plan id
        for doc in journal_lines(folder / "failures.jsonl", repair=True):
            self.failed[doc["plan_id"]] = doc
        for pid in self.done:
            self.failed.pop(pid, None)
        self._plans = (folder / "plans.jsonl").open("ab")
        self._failures = (folder / "failures.jsonl").open("ab")

    def _resume(self, parts: list[Path]) -> set[str]:
        """The journal's plan ids; a row for each one that no part holds (a crash between
        the journal and the part), written now."""
        have: set[str] = set()
        for part in parts:
            have.update(pq.read_table(part, columns=["plan_id"]).column(0).to_pylist())
        done: set[str] = set()
        for doc in journal_lines(self.folder / "plans.jsonl", repair=True):
            pid = doc["plan_id"]
            if pid not in done and pid not in have and doc.get("kept", True):
                self._rows.append(self._row(doc))
                if len(self._rows) >= FLUSH_ROWS:
                    self.flush()
            done.add(pid)
        self.flush()
        return done

    @staticmethod
    def _row(doc: dict[str, Any]) -> dict[str, Any]:
        plan = Plan.model_validate(doc["plan"])
        req = PlanRequest.model_validate_json(doc["request"])
        return row_of(
            req,
            plan,
            doc["line"],
            doc["index"],
            doc["seconds"],
            doc["worker"],
            doc.get("simulation"),
        )

    @staticmethod
    def _append(fh: Any, doc: dict[str, Any]) -> None:
        fh.write((json.dumps(doc, separators=(",", ":")) + "\n").encode())  # one write
        fh.flush()

    def add(self, task: Task, outcome: Outcome) -> None:
        """Record a finished task: its plan in the journal (and a row to come), or its
        failure."""
        if outcome.plan is None:
            doc = {
                "plan_id": task.plan_id,
                "line": task.line,
                "index": task.index,
                "kind": str(outcome.failure),
                "detail": outcome.detail,
                "seconds": outcome.seconds,
                "worker": outcome.worker,
            }
            self._append(self._failures, doc)
            self.failed[task.plan_id] = doc
            return
        doc = {
            "plan_id": task.plan_id,
            "line": task.line,
            "index": task.index,
            "seconds": outcome.seconds,
            "worker": outcome.worker,
            "request": task.request_json,
            "plan": json.loads(outcome.plan),
        }
        if outcome.simulation is not None:  # with --simulate only the held plans get rows
            doc["simulation"] = sim = json.loads(outcome.simulation)
            doc["kept"] = bool(sim["held_all"])
        self._append(self._plans, doc)
        self.done.add(task.plan_id)
        self.failed.pop(task.plan_id, None)
        if doc.get("kept", True):
            self._rows.append(self._row(doc))
        if len(self._rows) >= FLUSH_ROWS or time.monotonic() - self._flushed > FLUSH_S:
            self.flush()

    def flush(self) -> None:
        """Write the pending rows as one Parquet part (the journal synced first)."""
        self._flushed = time.monotonic()
        if not self._rows:
            return
        for fh in (getattr(self, "_plans", None), getattr(self, "_failures", None)):
            if fh is not None:
                os.fsync(fh.fileno())
        self._part += 1
        path = self.parts / f"part-{self._part:06d}.parquet"
        tmp = path.with_name(path.name + ".tmp")
        pq.write_table(pa.Table.from_pylist(self._rows, schema=SCHEMA), tmp)
        with tmp.open("rb") as fh:
            os.fsync(fh.fileno())
        tmp.replace(path)
        self._rows = []

    def reject(self, bad: list[BadLine]) -> None:
        rows = [{"line": b.line, "message": b.message} for b in bad]
        _atomic_write(self.folder / "rejected.json", (json.dumps(rows, indent=1) + "\n").encode())

    def close(self) -> None:
        self.flush()
        for fh in (self._plans, self._failures):
            with contextlib.suppress(OSError):
                os.fsync(fh.fileno())
            fh.close()
        self._lock.close()


def read_results(folder: Path) -> pa.Table:
    """Every plan's row of a batch folder (an empty table with the schema when none)."""
    parts = sorted((folder / "results").glob("part-*.parquet"))
    if not parts:
        return SCHEMA.empty_table()
    return pa.concat_tables([pq.read_table(p, schema=SCHEMA) for p in parts])
