"""The plan and job store: one SQLite file (WAL mode), so a plan fetched after a restart is
the plan that was computed. Each row is a job: its request, its state, and once done the
plan's JSON with the hand's command packets beside it (JSON; ``null`` for none), or once
failed the kind of failure and its reason.

A database file from before the ``commands`` and ``failure`` columns is migrated when it is
opened: the columns are added, a failed job's kind is read from its stored reason, and a
done plan's packets stay NULL (built from the plan when first asked for).

Faults of the file itself are detected, never a crash: the connection holds the file in
exclusive locking mode, so SQLite keeps its WAL index in the process's memory (no ``-shm``
file is mapped, so none can be truncated under it: no SIGBUS); each write first checks that
the database file (and the WAL once written) is still the file that was opened, by its
device and inode, and is writable. A broken store raises ``StoreUnavailableError`` (503 at the
routes), as does any SQLite error.
"""

from __future__ import annotations

import os
import sqlite3
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from service.errors import FailureKind

SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    state TEXT NOT NULL,
    request TEXT NOT NULL,
    plan TEXT,
    detail TEXT,
    created REAL NOT NULL,
    updated REAL NOT NULL,
    commands TEXT,
    failure TEXT
)
"""
# Simulations of stored plans (issue 13): one row each, keyed by an id derived from the plan
# and the simulation's options; ``result`` is the Simulation JSON once done.
SIMULATIONS_SCHEMA = """
CREATE TABLE IF NOT EXISTS simulations (
    id TEXT PRIMARY KEY,
    plan_id TEXT NOT NULL,
    state TEXT NOT NULL,
    options TEXT NOT NULL,
    result TEXT,
    detail TEXT,
    created REAL NOT NULL,
    updated REAL NOT NULL
)
"""
# Columns added since the first schema, with the SQL that fills them in an old file.
MIGRATIONS = {
    "commands": (),
    "failure": (
        f"UPDATE jobs SET failure = CASE "
        f"WHEN detail LIKE '%deadline%' THEN '{FailureKind.DEADLINE}' "
        f"WHEN detail LIKE '%died%' OR detail LIKE '%stopped during%' "
        f"THEN '{FailureKind.WORKER_DIED}' "
        f"ELSE '{FailureKind.INTERNAL}' END WHERE state = 'failed'",
    ),
}


@dataclass(frozen=True)
class JobRow:
    id: str
    state: str
    request: str
    plan: str | None
    detail: str | None
    commands: str | None  # the hand's packets (JSON); None: not kept (an older plan)
    failure: FailureKind | None


@dataclass(frozen=True)
class SimulationRow:
    id: str
    plan_id: str
    state: str  # running, done, failed
    options: str
    result: str | None
    detail: str | None


class StoreUnavailableError(Exception):
    """The plan store cannot be written (or read): its file was removed, replaced or made
    read-only, or SQLite failed."""


def _identity(path: Path) -> tuple[int, int] | None:
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_dev, st.st_ino


class Store:
    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._wal = path.with_name(path.name + "-wal")
        self._lock = threading.Lock()
        try:
            self._db = sqlite3.connect(str(path), check_same_thread=False, isolation_level=None)
            with self._lock:
                # Exclusive before WAL: the WAL index lives in this process's heap (no -shm).
                self._db.execute("PRAGMA locking_mode=EXCLUSIVE")
                self._db.execute("PRAGMA journal_mode=WAL")
                self._db.execute("PRAGMA synchronous=NORMAL")
                self._db.execute(SCHEMA)
                self._db.execute(SIMULATIONS_SCHEMA)
                self._migrate()
                self._db.execute("BEGIN IMMEDIATE")  # takes the exclusive lock now
                self._db.execute("COMMIT")
        except sqlite3.Error as exc:
            raise StoreUnavailableError(f"the plan store {path} cannot be opened: {exc}") from None
        self._files = {path: _identity(path)}
        self._note_wal()

    def _note_wal(self) -> None:
        if self._wal not in self._files and (ident := _identity(self._wal)) is not None:
            self._files[self._wal] = ident

    def problem(self) -> str | None:
        """Why the store cannot be written now (None: it can): a file removed, replaced
        (another inode) or not writable."""
        for f, ident in self._files.items():
            now = _identity(f)
            if now is None:
                return f"the plan store's file {f.name} was removed"
            if now != ident:
                return f"the plan store's file {f.name} was replaced"
            if not os.access(f, os.W_OK):
                return f"the plan store's file {f.name} is not writable"
        return None

    def _write(self, sql: str, args: tuple[object, ...]) -> int:
        with self._lock:
            why = self.problem()
            if why is not None:
                raise StoreUnavailableError(why)
            try:
                n = self._db.execute(sql, args).rowcount
            except sqlite3.Error as exc:
                raise StoreUnavailableError(f"the plan store failed: {exc}") from None
            self._note_wal()
            return n

    def _migrate(self) -> None:
        have = {row[1] for row in self._db.execute("PRAGMA table_info(jobs)")}
        for column, fill in MIGRATIONS.items():
            if column in have:
                continue
            self._db.execute("BEGIN")
            self._db.execute(f"ALTER TABLE jobs ADD COLUMN {column} TEXT")
            for sql in fill:
                self._db.execute(sql)
            self._db.execute("COMMIT")

    def recover(self) -> int:
        """After a restart no worker runs: jobs left queued or running failed with it."""
        return self._write(
            "UPDATE jobs SET state='failed', detail='the server stopped during the job', "
            "failure=?, updated=? WHERE state IN ('queued', 'running')",
            (FailureKind.WORKER_DIED.value, time.time()),
        )

    def get(self, job_id: str) -> JobRow | None:
        with self._lock:
            try:
                row = self._db.execute(
                    "SELECT id, state, request, plan, detail, commands, failure FROM jobs "
                    "WHERE id=?",
                    (job_id,),
                ).fetchone()
            except sqlite3.Error as exc:
                raise StoreUnavailableError(f"the plan store failed: {exc}") from None
        if row is None:
            return None
        job_id, state, request, plan, detail, commands, failure = row
        kind = None if failure is None else FailureKind(failure)
        return JobRow(job_id, state, request, plan, detail, commands, kind)

    def create(self, job_id: str, request: str) -> None:
        now = time.time()
        self._write(
            "INSERT INTO jobs (id, state, request, created, updated) VALUES (?, 'queued', ?, "
            "?, ?) ON CONFLICT(id) DO UPDATE SET state='queued', plan=NULL, detail=NULL, "
            "commands=NULL, failure=NULL, updated=excluded.updated",
            (job_id, request, now, now),
        )

    def set_state(self, job_id: str, state: str, detail: str | None = None) -> None:
        """A job's new state (queued, running, cancelled) with its reason."""
        self._set(job_id, state, None, None, detail, None)

    def set_done(self, job_id: str, plan: str, commands: str) -> None:
        """The job's plan (JSON) and its hand's packets (JSON)."""
        self._set(job_id, "done", plan, commands, None, None)

    def set_failed(self, job_id: str, kind: FailureKind, detail: str) -> None:
        self._set(job_id, "failed", None, None, detail, kind)

    def set_commands(self, job_id: str, commands: str) -> None:
        """Keep the packets built for a plan stored before packets were kept."""
        self._write(
            "UPDATE jobs SET commands=? WHERE id=? AND commands IS NULL", (commands, job_id)
        )

    def _set(
        self,
        job_id: str,
        state: str,
        plan: str | None,
        commands: str | None,
        detail: str | None,
        failure: FailureKind | None,
    ) -> None:
        self._write(
            "UPDATE jobs SET state=?, plan=COALESCE(?, plan), commands=COALESCE(?, commands), "
            "detail=?, failure=?, updated=? WHERE id=?",
            (
                state,
                plan,
                commands,
                detail,
                None if failure is None else failure.value,
                time.time(),
                job_id,
            ),
        )

    # --- simulations ----------------------------------------------------------------------

    def create_simulation(self, sim_id: str, plan_id: str, options: str) -> None:
        now = time.time()
        self._write(
            "INSERT INTO simulations (id, plan_id, state, options, created, updated) VALUES "
            "(?, ?, 'running', ?, ?, ?) ON CONFLICT(id) DO UPDATE SET state='running', "
            "result=NULL, detail=NULL, updated=excluded.updated",
            (sim_id, plan_id, options, now, now),
        )

    def set_simulation(
        self, sim_id: str, state: str, result: str | None, detail: str | None = None
    ) -> None:
        self._write(
            "UPDATE simulations SET state=?, result=?, detail=?, updated=? WHERE id=?",
            (state, result, detail, time.time(), sim_id),
        )

    def _simulations(self, where: str, arg: str) -> list[SimulationRow]:
        with self._lock:
            try:
                rows = self._db.execute(
                    "SELECT id, plan_id, state, options, result, detail FROM simulations "
                    f"WHERE {where}=? ORDER BY created",
                    (arg,),
                ).fetchall()
            except sqlite3.Error as exc:
                raise StoreUnavailableError(f"the plan store failed: {exc}") from None
        return [SimulationRow(*r) for r in rows]

    def get_simulation(self, sim_id: str) -> SimulationRow | None:
        rows = self._simulations("id", sim_id)
        return rows[0] if rows else None

    def simulations_of(self, plan_id: str) -> list[SimulationRow]:
        return self._simulations("plan_id", plan_id)

    def close(self) -> None:
        with self._lock:
            self._db.close()
