"""Where scenarios persist: SQLite under the state folder, or PostgreSQL for several hosts.

Both keep one row per scenario ``(raster, scenario, obstacles JSON, raster_hash,
updated)``, written in one transaction, and a *version* that changes whenever another
connection commits, so a process notices what another wrote before its next answer.
"""

from __future__ import annotations

import sqlite3
import threading
from pathlib import Path

DATABASE = "scenarios.sqlite3"
COLUMNS = "raster, scenario, obstacles, raster_hash, updated"
SCHEMA = """CREATE TABLE IF NOT EXISTS scenarios (
    raster TEXT NOT NULL, scenario TEXT NOT NULL, obstacles TEXT NOT NULL,
    raster_hash TEXT NOT NULL, updated DOUBLE PRECISION NOT NULL,
    PRIMARY KEY (raster, scenario))"""

#: ``(raster, scenario, obstacles_json, raster_hash, updated)``
Row = tuple


class SqliteStore:
    """An embedded database file, made on the first write."""

    def __init__(self, state_dir: Path) -> None:
        self.path = Path(state_dir).expanduser() / DATABASE
        self._db: sqlite3.Connection | None = None
        self._lock = threading.Lock()

    def describe(self) -> str:
        return f"sqlite:{self.path}"

    def _connect(self, create: bool) -> sqlite3.Connection | None:
        if self._db is None:
            if not create and not self.path.exists():
                return None
            self.path.parent.mkdir(parents=True, exist_ok=True)
            db = sqlite3.connect(
                self.path, timeout=30.0, isolation_level=None, check_same_thread=False
            )
            db.execute("PRAGMA synchronous=FULL")  # committed means on disk
            db.execute(SCHEMA)
            self._db = db
        return self._db

    def version(self):
        """Changes when another connection commits (SQLite's ``data_version``)."""
        with self._lock:
            db = self._connect(create=False)
            return None if db is None else db.execute("PRAGMA data_version").fetchone()[0]

    def rows(self) -> list[Row]:
        with self._lock:
            db = self._connect(create=False)
            if db is None:
                return []
            return db.execute(f"SELECT {COLUMNS} FROM scenarios").fetchall()

    def write(self, raster: str, scenario: str, row: Row | None) -> None:
        """Replace (``row``) or delete (None) one scenario, in one transaction."""
        with self._lock:
            db = self._connect(create=True)
            assert db is not None
            db.execute("BEGIN IMMEDIATE")
            try:
                db.execute(
                    "DELETE FROM scenarios WHERE raster = ? AND scenario = ?", (raster, scenario)
                )
                if row is not None:
                    db.execute("INSERT INTO scenarios VALUES (?, ?, ?, ?, ?)", row)
                db.execute("COMMIT")
            except BaseException:
                db.execute("ROLLBACK")
                raise


class PostgresStore:
    """A PostgreSQL database (``COSTRASTERKIT_STATE_URL=postgresql://...``); the version
    is a counter every write transaction raises."""

    def __init__(self, url: str) -> None:
        self.url = url
        self._db = None
        self._lock = threading.Lock()

    def describe(self) -> str:
        return "postgresql"

    def _connect(self):
        if self._db is None:
            import psycopg  # only a service configured for PostgreSQL needs it

            db = psycopg.connect(self.url, autocommit=True)
            with db.transaction():
                db.execute("SELECT pg_advisory_xact_lock(15)")  # one creator at a time
                db.execute(SCHEMA)
                db.execute("CREATE TABLE IF NOT EXISTS scenario_version (n BIGINT NOT NULL)")
                if db.execute("SELECT count(*) FROM scenario_version").fetchone()[0] == 0:
                    db.execute("INSERT INTO scenario_version VALUES (0)")
            self._db = db
        return self._db

    def version(self):
        with self._lock:
            return self._connect().execute("SELECT n FROM scenario_version").fetchone()[0]

    def rows(self) -> list[Row]:
        with self._lock:
            return [tuple(r) for r in self._connect().execute(f"SELECT {COLUMNS} FROM scenarios")]

    def write(self, raster: str, scenario: str, row: Row | None) -> None:
        with self._lock:
            db = self._connect()
            with db.transaction():
                db.execute(
                    "DELETE FROM scenarios WHERE raster = %s AND scenario = %s", (raster, scenario)
                )
                if row is not None:
                    db.execute("INSERT INTO scenarios VALUES (%s, %s, %s, %s, %s)", row)
                db.execute("UPDATE scenario_version SET n = n + 1")


def open_store(state_dir: Path, state_url: str | None):
    """PostgreSQL if ``state_url`` names one, else SQLite under ``state_dir``."""
    if state_url:
        return PostgresStore(state_url)
    return SqliteStore(state_dir)
