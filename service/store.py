"""The plan and job store: one SQLite file (WAL mode), so a plan fetched after a restart is
the plan that was computed. Each row is a job: its request, its state, and (once done) the
plan's JSON."""

from __future__ import annotations

import sqlite3
import threading
import time
from dataclasses import dataclass
from pathlib import Path

SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    state TEXT NOT NULL,
    request TEXT NOT NULL,
    plan TEXT,
    detail TEXT,
    created REAL NOT NULL,
    updated REAL NOT NULL
)
"""


@dataclass(frozen=True)
class JobRow:
    id: str
    state: str
    request: str
    plan: str | None
    detail: str | None


class Store:
    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(str(path), check_same_thread=False, isolation_level=None)
        self._lock = threading.Lock()
        with self._lock:
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")
            self._db.execute(SCHEMA)

    def recover(self) -> int:
        """After a restart no worker runs: jobs left queued or running failed with it."""
        with self._lock:
            cur = self._db.execute(
                "UPDATE jobs SET state='failed', detail='the server stopped during the job', "
                "updated=? WHERE state IN ('queued', 'running')",
                (time.time(),),
            )
            return cur.rowcount

    def get(self, job_id: str) -> JobRow | None:
        with self._lock:
            row = self._db.execute(
                "SELECT id, state, request, plan, detail FROM jobs WHERE id=?", (job_id,)
            ).fetchone()
        return None if row is None else JobRow(*row)

    def create(self, job_id: str, request: str) -> None:
        now = time.time()
        with self._lock:
            self._db.execute(
                "INSERT INTO jobs (id, state, request, created, updated) VALUES (?, 'queued', ?, "
                "?, ?) ON CONFLICT(id) DO UPDATE SET state='queued', plan=NULL, detail=NULL, "
                "updated=excluded.updated",
                (job_id, request, now, now),
            )

    def set_state(
        self, job_id: str, state: str, plan: str | None = None, detail: str | None = None
    ) -> None:
        with self._lock:
            self._db.execute(
                "UPDATE jobs SET state=?, plan=COALESCE(?, plan), detail=?, updated=? WHERE id=?",
                (state, plan, detail, time.time(), job_id),
            )

    def close(self) -> None:
        with self._lock:
            self._db.close()
