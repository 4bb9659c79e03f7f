"""A read-only install (a container's read-only root file system) starts and answers.

numba needs a writable cache folder even to read compiled kernels; the package points
``NUMBA_CACHE_DIR`` elsewhere when its own ``engine/__pycache__`` is read-only. The test
copies the package to a folder made read-only and runs ``costrasterkit serve`` from it as
an unprivileged user (root would write through the permission bits), with a home that
does not exist, as in ``docker run --read-only --tmpfs /tmp``.
"""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
import pytest

from tests.conftest import corridor, write_raster
from tests.procs import ROOT, free_port

NOBODY = 65534


def _read_only(tree: Path) -> None:
    for folder, _dirs, files in os.walk(tree):
        for name in files:
            os.chmod(Path(folder) / name, 0o444)
        os.chmod(folder, 0o555)


@pytest.fixture
def install():
    """``<tmp>/pkg/service`` (read-only, with its compiled kernels), ``<tmp>/rasters``."""
    base = Path(tempfile.mkdtemp(prefix="costrasterkit-ro-"))
    os.chmod(base, 0o755)
    shutil.copytree(ROOT / "service", base / "pkg" / "service")
    write_raster((base / "rasters").mkdir() or base / "rasters" / "corridor.tif", corridor())
    _read_only(base)
    yield base
    for folder, _dirs, _files in os.walk(base):
        os.chmod(folder, stat.S_IRWXU)
    shutil.rmtree(base, ignore_errors=True)


def _command(install: Path) -> tuple[list[str], dict]:
    port = free_port()
    env = {
        "PATH": os.environ.get("PATH", "/usr/bin:/bin"),
        "HOME": "/nonexistent",
        "PYTHONPATH": str(install / "pkg"),
        "PYTHONDONTWRITEBYTECODE": "1",
        "COSTRASTERKIT_PORT": str(port),
        "COSTRASTERKIT_RASTERS": str(install / "rasters"),
    }
    command = [sys.executable, "-m", "service.cli", "serve"]
    if os.getuid() == 0:
        setpriv = shutil.which("setpriv")
        if setpriv is None:
            pytest.skip("running as root without setpriv: cannot drop to an unprivileged user")
        command = [setpriv, f"--reuid={NOBODY}", f"--regid={NOBODY}", "--clear-groups", *command]
    return command, env


def test_serve_starts_from_a_read_only_package(install):
    command, env = _command(install)
    cache = (
        Path(tempfile.gettempdir()) / f"costrasterkit-{NOBODY if os.getuid() == 0 else os.getuid()}"
    )
    shutil.rmtree(cache / "numba", ignore_errors=True)
    url = f"http://127.0.0.1:{env['COSTRASTERKIT_PORT']}"
    with tempfile.TemporaryFile() as log:
        proc = subprocess.Popen(command, env=env, cwd="/", stdout=log, stderr=subprocess.STDOUT)
        try:
            began = time.monotonic()
            while time.monotonic() - began < 240:
                assert proc.poll() is None, log.seek(0) or log.read().decode()[-3000:]
                try:
                    if httpx.get(url + "/healthz", timeout=2).status_code == 200:
                        break
                except httpx.HTTPError:
                    time.sleep(0.2)
            r = httpx.post(
                url + "/rasters/corridor/route",
                json={"start": [0, 0], "destination": [11, 9], "crs": "pixel"},
                timeout=60,
            )
            assert r.status_code == 200, r.text
        finally:
            proc.terminate()
            proc.wait(30)
        log.seek(0)
        output = log.read().decode()
    assert "no locator available" not in output
    # The kernels compiled into the package were copied, not compiled again.
    seeded = list((cache / "numba").glob("engine_*/*.nbi"))
    assert seeded, output[-3000:]
