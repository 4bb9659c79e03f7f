"""A real PostgreSQL for the tests: Debian's server, a throw-away cluster run as the
``postgres`` user on a free loopback port (skipped where none is installed)."""

from __future__ import annotations

import os
import pwd
import shutil
import socket
import subprocess
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest

#: Debian's server binaries (the newest installed version; 15 on Debian 12).
BIN = max(
    Path("/usr/lib/postgresql").glob("*/bin"),
    default=Path("/usr/lib/postgresql/15/bin"),
    key=lambda p: int(p.parent.name) if p.parent.name.isdigit() else 0,
)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _as_postgres(*args: str) -> list[str]:
    return args if os.geteuid() != 0 else ("runuser", "-u", "postgres", "--", *args)


@pytest.fixture(scope="session")
def postgres_server(tmp_path_factory) -> Iterator[str]:
    """``postgresql://...`` of a running cluster (the base URL, database ``postgres``)."""
    initdb = BIN / "initdb"
    missing = None
    if not initdb.exists() or shutil.which("runuser") is None:
        missing = "Debian's postgresql is not installed (make test installs it as root)"
    else:
        try:
            user = pwd.getpwnam("postgres")
        except KeyError:
            missing = "no postgres user (Debian's postgresql package makes it)"
    if missing is not None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"the PostgreSQL tests need a server: {missing}")
        pytest.skip(missing)
    folder = Path(f"/tmp/costrasterkit-pg-{uuid.uuid4().hex[:8]}")
    folder.mkdir()
    os.chown(folder, user.pw_uid, user.pw_gid)
    data = folder / "data"
    port = _free_port()
    run = dict(check=True, capture_output=True, timeout=120)
    subprocess.run(
        list(_as_postgres(str(initdb), "-D", str(data), "-A", "trust", "-U", "postgres")), **run
    )
    options = f"-p {port} -k {folder} -c listen_addresses=127.0.0.1 -c fsync=on"
    subprocess.run(
        list(
            _as_postgres(
                str(BIN / "pg_ctl"),
                "-D",
                str(data),
                "-o",
                options,
                "-w",
                "-l",
                str(folder / "log"),
                "start",
            )
        ),
        **run,
    )
    try:
        yield f"postgresql://postgres@127.0.0.1:{port}"
    finally:
        subprocess.run(
            list(_as_postgres(str(BIN / "pg_ctl"), "-D", str(data), "-m", "immediate", "stop")),
            capture_output=True,
            timeout=60,
        )
        shutil.rmtree(folder, ignore_errors=True)


@pytest.fixture
def postgres_url(postgres_server) -> str:
    """A fresh, empty database of the cluster, for one test."""
    import psycopg

    name = f"t_{uuid.uuid4().hex[:12]}"
    with psycopg.connect(f"{postgres_server}/postgres", autocommit=True) as db:
        db.execute(f"CREATE DATABASE {name}")
    return f"{postgres_server}/{name}"
