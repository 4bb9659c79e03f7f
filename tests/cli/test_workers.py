"""``serve --workers N``: forked workers on one port share memory and reload together.

Real processes throughout: the supervisor and its workers are ``costrasterkit serve``
subprocesses; memory is read from ``/proc/PID/smaps_rollup``.
"""

from __future__ import annotations

import os
import signal
import time
from dataclasses import replace
from pathlib import Path

import httpx
import numpy as np
import pytest

from tests.conftest import corridor, write_raster
from tests.procs import Served, smaps_rollup

pytestmark = pytest.mark.skipif(
    not Path("/proc/self/smaps_rollup").exists(), reason="needs Linux /proc"
)

TOKEN = "workers-test-token-0123456789"
AUTH = {"authorization": f"Bearer {TOKEN}"}
#: The README's resistance example on the default rasters.
STEP = {
    "start": [314575, 6405775],
    "destination": [319575, 6395775],
    "time_step_s": 60,
    "max_speed_mps": 4,
}


def _get(url: str, **kw) -> httpx.Response:
    """A request on a connection of its own, so the kernel may pick any worker."""
    return httpx.get(url, headers={"connection": "close", **kw.pop("headers", {})}, **kw)


def _settle(served: Served, workers: int, timeout: float = 300.0) -> None:
    """Wait until ``workers`` processes answered /readyz with no landmark table pending."""
    done: dict[str, bool] = {}
    began = time.monotonic()
    while time.monotonic() - began < timeout:
        r = _get(served.url + "/readyz")
        if r.status_code != 200:  # one process warms its kernels after /healthz answers
            time.sleep(0.1)
            continue
        states = set(r.json()["preprocessing"].values())
        done[r.headers["x-costrasterkit-worker"]] = not states & {"queued", "running"}
        if len(done) >= workers and all(done.values()):
            return
        time.sleep(0.05)
    raise TimeoutError(f"landmark tables not ready: {done}")


def _pss(served: Served, steps: int = 60) -> tuple[dict[int, dict], set[str]]:
    """Serve ``steps`` resistance requests, then read every process's smaps_rollup."""
    seen = set()
    for _ in range(steps):
        r = httpx.post(
            served.url + "/rasters/goteborg/resistance", json=STEP, headers={"connection": "close"}
        )
        assert r.status_code == 200, r.text
        seen.add(r.headers["x-costrasterkit-worker"])
    return {pid: smaps_rollup(pid) for pid in served.pids()}, seen


@pytest.fixture(scope="module")
def table_cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("cache")


def test_four_workers_share_the_rasters_tables_and_kernels(table_cache, capsys):
    """Total Pss of a supervisor and 4 workers <= 1.3 x that of one process."""
    env = {"COSTRASTERKIT_CACHE_DIR": str(table_cache)}
    totals = {}
    for workers in (1, 4):
        with Served("--workers", str(workers), env=env) as served:
            served.wait_up()
            _settle(served, workers)
            smaps, seen = _pss(served)
            assert len(seen) == workers
            assert len(smaps) == (1 if workers == 1 else workers + 1)
            totals[workers] = {
                key: sum(s[key] for s in smaps.values()) // 1024
                for key in ("Pss", "Pss_Anon", "Pss_File", "Rss", "Private_Dirty")
            }
            totals[workers]["per_process_pss"] = [s["Pss"] // 1024 for s in smaps.values()]
    with capsys.disabled():
        print(f"\nMiB, 1 process: {totals[1]}\nMiB, supervisor + 4 workers: {totals[4]}")
        print(f"Pss ratio 4 workers / 1: {totals[4]['Pss'] / totals[1]['Pss']:.2f}")
    assert totals[4]["Pss"] <= 1.3 * totals[1]["Pss"]


def _folder(tmp_path: Path, *names: str) -> Path:
    folder = tmp_path / "rasters"
    folder.mkdir(exist_ok=True)
    for old in folder.glob("*.tif"):
        old.unlink()
    for name in names:
        write_raster(folder / f"{name}.tif", corridor())
    return folder


def _answers(served: Served, count: int = 40) -> dict[str, set[tuple[str, ...]]]:
    """Worker pid -> the raster lists it answered /healthz with."""
    seen: dict[str, set] = {}
    for _ in range(count):
        r = _get(served.url + "/healthz")
        assert r.status_code == 200
        seen.setdefault(r.headers["x-costrasterkit-worker"], set()).add(tuple(r.json()["rasters"]))
    return seen


def test_reload_reaches_every_worker(tmp_path):
    folder = _folder(tmp_path, "alpha")
    env = {
        "COSTRASTERKIT_TOKEN": TOKEN,
        "COSTRASTERKIT_CACHE_DIR": str(tmp_path / "cache"),
        "COSTRASTERKIT_RASTERS": str(folder),
    }
    with Served("--workers", "3", env=env) as served:
        served.wait_up()
        before = _answers(served)
        assert all(lists == {("alpha",)} for lists in before.values())
        workers = set(map(str, served.pids()[1:]))
        assert len(workers) == 3 and set(before) <= workers

        # POST /admin/reload to one worker: all are replaced by workers of the new folder.
        _folder(tmp_path, "beta", "gamma")
        r = httpx.post(served.url + "/admin/reload", headers=AUTH, timeout=120)
        assert r.status_code == 200, r.text
        assert r.json()["rasters"] == ["beta", "gamma"]
        after = _answers(served)
        assert all(lists == {("beta", "gamma")} for lists in after.values()), after
        assert not set(after) & workers  # every answer from a new worker
        assert set(map(str, r.json()["workers"])) == set(map(str, served.pids()[1:]))

        # A folder that does not load: 409, and the same workers keep serving.
        (folder / "broken.tif").write_bytes(b"not a tiff")
        r = httpx.post(served.url + "/admin/reload", headers=AUTH, timeout=120)
        assert r.status_code == 409 and r.json()["code"] == "reload_failed", r.text
        assert set(_answers(served)) <= set(map(str, served.pids()[1:]))
        assert len(served.pids()) == 4
        (folder / "broken.tif").unlink()

        # SIGHUP to the supervisor does the same.
        _folder(tmp_path, "delta")
        middle = set(map(str, served.pids()[1:]))
        os.kill(served.proc.pid, signal.SIGHUP)
        began = time.monotonic()
        while time.monotonic() - began < 60:
            now = set(map(str, served.pids()[1:]))
            if len(now) == 3 and not now & middle:
                break
            time.sleep(0.1)
        last = _answers(served)
        assert all(lists == {("delta",)} for lists in last.values()), last

        # A worker that dies is replaced.
        victim = served.pids()[1]
        os.kill(victim, signal.SIGKILL)
        began = time.monotonic()
        while time.monotonic() - began < 30:
            now = served.pids()[1:]
            if len(now) == 3 and victim not in now:
                break
            time.sleep(0.1)
        assert len(served.pids()[1:]) == 3 and victim not in served.pids()
        assert all(lists == {("delta",)} for lists in _answers(served).values())
    assert served.proc.returncode == 0


def test_landmark_tables_are_built_once_and_mapped(tmp_path):
    """Two routers on one grid: the first builds and writes, the second maps the file."""
    from service.engine.grid import Grid
    from service.engine.landmarks import build_landmarks
    from service.engine.router import Router, RouterConfig
    from service.engine.tables import TableStore, table_key

    codes = np.zeros((60, 50), dtype=np.uint8)
    codes[20:40, 10] = 2
    lut = np.array([1.0, 2.0, np.inf])
    grid = Grid(codes, lut)
    labels = (codes != 2).astype(np.int32)
    config = RouterConfig(landmarks=4, landmark_min_cells=1, landmark_min_region=1)
    cached = replace(config, cache_dir=str(tmp_path))
    first, second = (Router(grid, (1.0, 1.0), lambda _cc: labels, cached) for _ in range(2))
    first.preprocess()
    second.preprocess()
    assert first.stats()["preprocessing"]["cache"] == "built"
    assert second.stats()["preprocessing"]["cache"] == "mapped"
    plain = Router(grid, (1.0, 1.0), lambda _cc: labels, config)
    plain.preprocess()
    np.testing.assert_array_equal(second.landmarks.tables, plain.landmarks.tables)
    for router in (second, plain):
        route = router.path((0, 0), (59, 49), False)
        assert route.method == "alt"
    assert second.path((0, 0), (59, 49), False).cost == plain.path((0, 0), (59, 49), False).cost
    # A changed grid gets another key, so a stale set is never read.
    other = Grid(np.where(codes == 0, 1, codes).astype(np.uint8), lut)
    assert table_key(other, (1.0, 1.0), a=1) != table_key(grid, (1.0, 1.0), a=1)
    assert TableStore(tmp_path).load("0" * 32) is None
    assert build_landmarks(grid, (1.0, 1.0), labels, 4, 1) is not None


def test_old_thread_setting_names_still_work_with_a_warning(monkeypatch):
    from service.config import Settings

    assert Settings().deprecations() == [] or "COSTRASTERKIT_WORKERS" in os.environ
    monkeypatch.delenv("COSTRASTERKIT_SEARCH_THREADS", raising=False)
    monkeypatch.delenv("COSTRASTERKIT_REQUEST_THREADS", raising=False)
    monkeypatch.setenv("COSTRASTERKIT_SEARCH_WORKERS", "5")
    monkeypatch.setenv("COSTRASTERKIT_WORKERS", "3")
    settings = Settings()
    assert settings.search_threads == 5 and settings.load_options().routing.workspaces == 5
    assert settings.workers == 3 and settings.request_threads == 2
    notes = " ".join(settings.deprecations())
    assert "COSTRASTERKIT_SEARCH_THREADS" in notes and "COSTRASTERKIT_REQUEST_THREADS" in notes
    monkeypatch.setenv("COSTRASTERKIT_SEARCH_THREADS", "7")
    monkeypatch.setenv("COSTRASTERKIT_REQUEST_THREADS", "4")
    settings = Settings()
    assert settings.search_threads == 7 and settings.deprecations() == []


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state not in ("Z", "X")


def test_workers_stop_with_the_supervisor_even_when_it_is_killed(tmp_path):
    folder = _folder(tmp_path, "alpha")
    env = {"COSTRASTERKIT_CACHE_DIR": str(tmp_path / "cache"), "COSTRASTERKIT_RASTERS": str(folder)}
    with Served("--workers", "2", env=env) as served:
        served.wait_up()
        workers = served.pids()[1:]
        assert len(workers) == 2
        served.proc.kill()  # SIGKILL: no chance to stop them itself
        served.proc.wait(10)
        began = time.monotonic()
        while any(map(_alive, workers)) and time.monotonic() - began < 30:
            time.sleep(0.1)
        assert not any(map(_alive, workers))
