"""``serve --workers N``: N uvicorn processes on one port, forked after the rasters load.

The supervisor (the process started) binds the listening socket, loads the rasters,
computes what every request reads (grids, region labels), compiles the numba kernels,
and only then forks the workers. Each worker serves the inherited socket with
``uvicorn.Server.serve(sockets=[sock])`` (the kernel spreads connections over the
processes accepting on it). Everything loaded before the fork stays shared,
copy-on-write, because nobody writes it: the rasters, the layer-stack compositions,
the labels and the compiled machine code. Landmark tables are built after the fork, by
one process under a file lock, and memory-mapped by all (:mod:`service.engine.tables`).

Why not ``uvicorn --workers``: it spawns fresh interpreters that import and load
everything again (about 150 MB each before a raster), so nothing is shared. Why not
gunicorn's ``preload_app``: it would be a new dependency, and its ``HUP`` re-forks
workers from the preloaded master, which still holds the old rasters. Here a reload
(``SIGHUP`` to the supervisor, or ``POST /admin/reload`` to any worker, which asks the
supervisor over a Unix socket) loads the folder in the supervisor, forks a new set of
workers from it, waits until they are ready, and stops the old ones gracefully; a
folder that fails to load leaves the old workers serving. A worker that dies is
replaced.
"""

from __future__ import annotations

import json
import logging
import math
import os
import selectors
import signal
import socket
import tempfile
import time
from collections.abc import Callable

import uvicorn

from service.api.state import read_rasters, share
from service.config import Settings
from service.errors import RasterLoadError, ReloadFailed
from service.raster.registry import Registry

log = logging.getLogger("costrasterkit")

#: Longest a new worker may take to start (load its app and its lifespan).
START_TIMEOUT_S = 120.0
#: Longest a worker waits for the supervisor to answer a reload.
RELOAD_TIMEOUT_S = 600.0


def listening_socket(host: str, port: int) -> socket.socket:
    """The socket every worker accepts on (bound once, here)."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((host.strip("[]"), port))
    sock.listen(2048)
    sock.set_inheritable(True)
    return sock


def ask_supervisor(path: str) -> Callable[[], dict]:
    """The reload hook of a worker: ask the supervisor, wait for its answer."""

    def reload() -> dict:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as conn:
            conn.settimeout(RELOAD_TIMEOUT_S)
            conn.connect(path)
            conn.sendall(json.dumps({"op": "reload", "pid": os.getpid()}).encode() + b"\n")
            answer = json.loads(conn.makefile("rb").readline() or b"{}")
        if not answer.get("ok"):
            raise ReloadFailed(answer.get("detail") or "the supervisor did not answer")
        return answer["body"]

    return reload


class Supervisor:
    """Forks, watches and replaces the workers; reloads them all on request."""

    def __init__(self, settings: Settings, registry: Registry, sock: socket.socket) -> None:
        self.settings = settings
        self.registry = registry
        self.sock = sock
        self.workers: dict[int, int] = {}  # pid -> generation
        self.generation = 0
        self.stopping = False
        self._folder = tempfile.mkdtemp(prefix="costrasterkit-control-")
        self.control_path = os.path.join(self._folder, "control")
        self.control = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.control.bind(self.control_path)
        self.control.listen(16)

    # -- workers ------------------------------------------------------------------------

    def fork_workers(self, count: int) -> list[int]:
        """Fork ``count`` workers of the current generation; return once all are ready."""
        started = []
        for _ in range(count):
            ready_r, ready_w = os.pipe()
            pid = os.fork()
            if pid == 0:  # the worker
                os.close(ready_r)
                code = 1
                try:
                    code = self._run_worker(ready_w)
                except BaseException:
                    log.exception("worker %d failed", os.getpid())
                finally:
                    os._exit(code)
            os.close(ready_w)
            self.workers[pid] = self.generation
            started.append((pid, ready_r))
        pids = []
        for pid, ready_r in started:
            if _wait_readable(ready_r, START_TIMEOUT_S) and os.read(ready_r, 1) == b"r":
                pids.append(pid)
            else:
                log.error("worker %d did not start", pid)
            os.close(ready_r)
        return pids

    def _run_worker(self, ready_fd: int) -> int:
        from service.api.app import create_app

        _die_with_parent()
        signal.set_wakeup_fd(-1)
        for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGCHLD):
            signal.signal(sig, signal.SIG_DFL)
        signal.signal(signal.SIGHUP, signal.SIG_IGN)  # until the app forwards it
        self.control.close()
        settings = self.settings.model_copy(update={"warm_kernels": False})
        app = create_app(
            settings, registry=self.registry, reloader=ask_supervisor(self.control_path)
        )
        config = uvicorn.Config(
            app,
            log_level="info",
            access_log=not settings.access_log,
            timeout_graceful_shutdown=math.ceil(settings.graceful_shutdown_s),
        )
        server = _ReadyServer(config, ready_fd)
        server.run(sockets=[self.sock])
        return 0 if server.started else 3

    def stop(self, pids, wait_s: float) -> None:
        """SIGTERM ``pids`` (graceful shutdown) and reap them, SIGKILL after ``wait_s``."""
        for pid in pids:
            _signal(pid, signal.SIGTERM)
        deadline = time.monotonic() + wait_s
        pending = set(pids)
        while pending:
            for pid in list(pending):
                done, _ = os.waitpid(pid, os.WNOHANG)
                if done:
                    pending.discard(pid)
                    self.workers.pop(pid, None)
            if pending and time.monotonic() > deadline:
                for pid in pending:
                    _signal(pid, signal.SIGKILL)
                deadline = float("inf")
            time.sleep(0.02)

    def reap(self) -> None:
        """Collect workers that exited; replace the ones that died while serving."""
        lost = 0
        while True:
            try:
                pid, status = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                break
            if pid == 0:
                break
            if self.workers.pop(pid, None) == self.generation and not self.stopping:
                log.error("worker %d exited (status %d): starting another", pid, status)
                lost += 1
        if lost:
            time.sleep(0.5)  # a worker that dies at once must not spin the supervisor
            self.fork_workers(lost)

    # -- reload -------------------------------------------------------------------------

    def reload(self, requester: int | None = None) -> dict:
        """Load the folder; fork new workers from it; stop the old ones."""
        try:
            fresh = read_rasters(self.settings)
        except RasterLoadError as exc:
            log.error("reload failed, old workers keep serving: %s", exc.detail)
            raise ReloadFailed(
                f"reload failed, still serving the previous rasters: {exc.detail}"
            ) from None
        share(fresh)
        old = [pid for pid, gen in self.workers.items() if gen == self.generation]
        self.registry, self.generation = fresh, self.generation + 1
        pids = self.fork_workers(self.settings.workers)
        # The requester answers once the others are gone: it is stopped last.
        if requester in old:
            _signal(requester, signal.SIGTERM)
        self.stop([pid for pid in old if pid != requester], self.settings.graceful_shutdown_s)
        log.info("reloaded rasters: %s (workers %s)", ", ".join(fresh.names()), pids)
        return {
            "rasters": fresh.names(),
            "skipped": fresh.problems,
            "on_bad_raster": self.settings.on_bad_raster,
            "workers": pids,
            "last_reload": {"at": time.time(), "ok": True, "detail": f"serving {fresh.names()}"},
        }

    def answer(self, conn: socket.socket) -> None:
        with conn:
            conn.settimeout(10)
            try:
                asked = json.loads(conn.makefile("rb").readline() or b"{}")
            except (OSError, ValueError):
                return
            try:
                reply = {"ok": True, "body": self.reload(asked.get("pid"))}
            except ReloadFailed as exc:
                reply = {"ok": False, "detail": exc.detail}
            try:
                conn.sendall(json.dumps(reply).encode() + b"\n")
            except OSError:
                pass

    # -- the loop -----------------------------------------------------------------------

    def run(self) -> int:
        wake_r, wake_w = os.pipe()
        os.set_blocking(wake_w, False)
        signal.set_wakeup_fd(wake_w)
        got: list[int] = []
        for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP, signal.SIGCHLD):
            signal.signal(sig, lambda s, _f: got.append(s))
        pids = self.fork_workers(self.settings.workers)
        log.info(
            "supervisor %d serving on port %d with %d workers: %s",
            os.getpid(),
            self.sock.getsockname()[1],
            len(pids),
            pids,
        )
        events = selectors.DefaultSelector()
        events.register(wake_r, selectors.EVENT_READ)
        events.register(self.control, selectors.EVENT_READ)
        try:
            while True:
                for key, _ in events.select(timeout=1.0):
                    if key.fileobj is self.control:
                        self.answer(self.control.accept()[0])
                    else:
                        os.read(wake_r, 512)
                while got:
                    number = got.pop(0)
                    if number in (signal.SIGTERM, signal.SIGINT):
                        self.stopping = True
                        self.stop(list(self.workers), self.settings.graceful_shutdown_s + 5)
                        return 0
                    if number == signal.SIGHUP:
                        try:
                            self.reload()
                        except ReloadFailed as exc:
                            log.error("SIGHUP reload: %s", exc.detail)
                self.reap()
        finally:
            self.control.close()
            try:
                os.unlink(self.control_path)
                os.rmdir(self._folder)
            except OSError:
                pass


class _ReadyServer(uvicorn.Server):
    """Tells the supervisor (one byte on a pipe) when it accepts connections."""

    def __init__(self, config: uvicorn.Config, ready_fd: int) -> None:
        super().__init__(config)
        self.ready_fd = ready_fd

    async def startup(self, sockets=None) -> None:
        await super().startup(sockets=sockets)
        if self.started:
            os.write(self.ready_fd, b"r")
        os.close(self.ready_fd)


def _die_with_parent() -> None:
    """SIGTERM this worker when the supervisor dies, even by SIGKILL (Linux prctl)."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass  # elsewhere a worker outlives a killed supervisor until it is stopped
    if os.getppid() == 1:  # the supervisor died before prctl took effect
        os._exit(1)


def _wait_readable(fd: int, timeout: float) -> bool:
    with selectors.DefaultSelector() as sel:
        sel.register(fd, selectors.EVENT_READ)
        return bool(sel.select(timeout))


def _signal(pid: int, sig: int) -> None:
    try:
        os.kill(pid, sig)
    except ProcessLookupError:
        pass


def serve_workers(settings: Settings, registry: Registry) -> int:
    """Run the supervisor of ``settings.workers`` processes until SIGTERM or SIGINT."""
    sock = listening_socket(settings.host, settings.port)
    share(registry)
    if settings.warm_kernels:
        from service.engine.warm import warm_up

        warm_up()  # compiled once, here: the workers share the machine code
    return Supervisor(settings, registry, sock).run()
