"""The results store: one SQLite database per workspace, safe for parallel writers.

WAL journal mode lets readers and one writer work at once; every write is its own short
transaction on its own connection, with a busy timeout, so worker processes never
corrupt the file or each other's rows.
"""

from __future__ import annotations

import json
import sqlite3
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Literal

from bsn.errors import BsnError

# What the runs table's status column holds.
RunStatus = Literal["pending", "running", "finished", "failed", "interrupted"]

SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    id INTEGER PRIMARY KEY,
    key TEXT UNIQUE NOT NULL,        -- env/algo/seed/steps: what makes a run the same run
    env TEXT NOT NULL,
    algo TEXT NOT NULL,
    spec_hash TEXT,                  -- sha1 of the resolved spec (bsn algorithms)
    seed INTEGER NOT NULL,
    steps INTEGER NOT NULL,
    config TEXT NOT NULL,            -- JSON
    versions TEXT NOT NULL,          -- JSON
    status TEXT NOT NULL,            -- pending, running, finished, failed, interrupted
    wall_s REAL,
    run_dir TEXT,
    message TEXT,
    updated REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS evals (
    run_id INTEGER NOT NULL REFERENCES runs(id),
    step INTEGER NOT NULL,
    mean REAL NOT NULL,
    std REAL NOT NULL,
    returns TEXT NOT NULL,           -- JSON list
    PRIMARY KEY (run_id, step)
);
"""


class ResultsError(BsnError):
    """There is no results store where one was expected."""


class ResultsDB:
    @classmethod
    def open_existing(cls, workspace: str | Path) -> ResultsDB:
        """The store of a workspace that `bsn compare` has written to."""
        path = Path(workspace) / "results.db"
        if not path.is_file():
            raise ResultsError(f"{workspace}: no results.db here (run bsn compare first)")
        return cls(path)

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self._connect() as conn:
            conn.execute("PRAGMA journal_mode=WAL")
            conn.executescript(SCHEMA)

    @contextmanager
    def _connect(self) -> Iterator[sqlite3.Connection]:
        conn = sqlite3.connect(self.path, timeout=60.0, isolation_level=None)
        conn.row_factory = sqlite3.Row
        try:
            conn.execute("PRAGMA busy_timeout=60000")
            yield conn
        finally:
            conn.close()

    @contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        with self._connect() as conn:
            conn.execute("BEGIN IMMEDIATE")  # take the write lock now, not halfway through
            try:
                yield conn
                conn.execute("COMMIT")
            except BaseException:
                conn.execute("ROLLBACK")
                raise

    # -- writes ---------------------------------------------------------------------
    def upsert_run(
        self,
        key: str,
        *,
        env: str,
        algo: str,
        seed: int,
        steps: int,
        config: dict,
        versions: dict,
        status: RunStatus,
        spec_hash: str | None = None,
        run_dir: str | None = None,
    ) -> int:
        with self._transaction() as conn:
            conn.execute(
                """INSERT INTO runs (key, env, algo, spec_hash, seed, steps, config, versions, status, run_dir, updated)
                   VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)
                   ON CONFLICT(key) DO UPDATE SET status=excluded.status, config=excluded.config,
                     versions=excluded.versions, run_dir=excluded.run_dir, updated=excluded.updated,
                     wall_s=CASE WHEN excluded.spec_hash IS runs.spec_hash THEN runs.wall_s END,
                     spec_hash=excluded.spec_hash""",
                (
                    key,
                    env,
                    algo,
                    spec_hash,
                    seed,
                    steps,
                    json.dumps(config),
                    json.dumps(versions),
                    status,
                    run_dir,
                    time.time(),
                ),
            )
            return int(conn.execute("SELECT id FROM runs WHERE key = ?", (key,)).fetchone()[0])

    def set_status(
        self, run_id: int, status: RunStatus, *, wall_s: float | None = None, message: str | None = None
    ) -> None:
        """`wall_s` is this session's time on the run: it adds to what earlier sessions spent."""
        with self._transaction() as conn:
            conn.execute(
                "UPDATE runs SET status = ?, wall_s = COALESCE(wall_s, 0) + COALESCE(?, 0), message = ?, updated = ? "
                "WHERE id = ?",
                (status, wall_s, message, time.time(), run_id),
            )

    def add_eval(self, run_id: int, step: int, returns: list[float]) -> None:
        import numpy as np

        with self._transaction() as conn:
            conn.execute(
                "INSERT OR REPLACE INTO evals (run_id, step, mean, std, returns) VALUES (?, ?, ?, ?, ?)",
                (run_id, step, float(np.mean(returns)), float(np.std(returns)), json.dumps(returns)),
            )

    def clear_evals_after(self, run_id: int, step: int) -> None:
        with self._transaction() as conn:
            conn.execute("DELETE FROM evals WHERE run_id = ? AND step > ?", (run_id, step))

    # -- reads ----------------------------------------------------------------------
    def run(self, key: str) -> sqlite3.Row | None:
        with self._connect() as conn:
            return conn.execute("SELECT * FROM runs WHERE key = ?", (key,)).fetchone()

    def runs(self, env: str | None = None, algo: str | None = None, status: str | None = None) -> list[sqlite3.Row]:
        query, args = "SELECT * FROM runs WHERE 1=1", []
        for column, value in (("env", env), ("algo", algo), ("status", status)):
            if value is not None:
                query += f" AND {column} = ?"
                args.append(value)
        with self._connect() as conn:
            return conn.execute(query + " ORDER BY env, algo, seed", args).fetchall()

    def evals(self, run_id: int) -> list[sqlite3.Row]:
        with self._connect() as conn:
            return conn.execute("SELECT * FROM evals WHERE run_id = ? ORDER BY step", (run_id,)).fetchall()
