"""Landmark tables on disk, built once per host and memory-mapped by every process.

A table set lives in ``<folder>/<key>/`` (``tables.npy``, ``row_of.npy``, ``cells.npy``,
``meta.json``); ``key`` digests the grid's codes, its slowness table, the sampling and
the options that shape the tables, so a changed raster or option gets new files and a
stale set is never read. A process that finds the set maps it (``mmap_mode="c"``:
private copy-on-write, so the kernels see ordinary writable arrays, which are never
written and so stay shared page-cache pages); one that does not takes the set's
``fcntl.flock`` lock, builds it, writes it into a temporary folder and renames that into
place, so a reader sees a whole set or none. The others wait on the lock (polling, so
they can be stopped) and map what the builder wrote.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import logging
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from service.engine.grid import Grid
from service.engine.landmarks import Landmarks

log = logging.getLogger("costrasterkit")

#: Bumped whenever the tables' meaning or layout changes.
FORMAT = 2  # 2: farthest landmark selection
_ARRAYS = ("tables", "row_of", "cells")


def table_key(grid: Grid, sampling: tuple[float, float], **options) -> str:
    """A digest of everything the tables depend on: the grid's content and ``options``."""
    digest = hashlib.blake2b(digest_size=16)
    digest.update(json.dumps({"format": FORMAT, "shape": grid.shape, **options}).encode())
    digest.update(np.asarray(sampling, dtype=np.float64).tobytes())
    digest.update(str(grid.codes.dtype).encode())
    digest.update(np.ascontiguousarray(grid.codes).data)
    digest.update(np.ascontiguousarray(grid.lut, dtype=np.float64).data)
    return digest.hexdigest()


class TableStore:
    """The folder of landmark table sets (created on first use)."""

    def __init__(self, folder: str | os.PathLike) -> None:
        self.folder = Path(folder)

    def load(self, key: str) -> Landmarks | None:
        """The set ``key`` mapped from disk, or ``None`` when it is not there (whole)."""
        where = self.folder / key
        try:
            meta = json.loads((where / "meta.json").read_text())
            arrays = {
                name: np.asarray(np.load(where / f"{name}.npy", mmap_mode="c")) for name in _ARRAYS
            }
        except (OSError, ValueError):
            return None
        return Landmarks(
            arrays["tables"], arrays["row_of"], arrays["cells"], meta["kappa"], meta["seconds"]
        )

    def save(self, key: str, landmarks: Landmarks) -> None:
        """Write the set into a temporary folder beside, then rename it into place."""
        self.folder.mkdir(parents=True, exist_ok=True)
        temp = Path(tempfile.mkdtemp(prefix=f".{key}.", dir=self.folder))
        try:
            for name in _ARRAYS:
                with open(temp / f"{name}.npy", "wb") as out:
                    np.save(out, np.ascontiguousarray(getattr(landmarks, name)))
                    out.flush()
                    os.fsync(out.fileno())
            meta = {"kappa": landmarks.kappa, "seconds": landmarks.seconds, "format": FORMAT}
            (temp / "meta.json").write_text(json.dumps(meta))
            os.chmod(temp, 0o755)  # mkdtemp's 0700 would hide it from other users
            os.rename(temp, self.folder / key)
        except OSError:
            shutil.rmtree(temp, ignore_errors=True)
            if not (self.folder / key / "meta.json").exists():
                raise

    @contextmanager
    def lock(self, key: str, should_stop: Callable[[], bool], poll_s: float = 0.2):
        """Hold the set's build lock (yields False if ``should_stop`` became true first)."""
        self.folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.folder / f"{key}.lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            while True:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except BlockingIOError:
                    if should_stop():
                        yield False
                        return
                    time.sleep(poll_s)
            try:
                yield True
            finally:
                fcntl.flock(fd, fcntl.LOCK_UN)
        finally:
            os.close(fd)

    def load_or_build(
        self,
        key: str,
        build: Callable[[], Landmarks | None],
        should_stop: Callable[[], bool] = lambda: False,
    ) -> tuple[Landmarks | None, bool]:
        """``(tables, built here?)``: mapped from disk, after building them if needed.

        ``None`` when stopped first or when ``build`` returns ``None``. A folder that
        cannot be written leaves the tables built here in memory (logged).
        """
        found = self.load(key)
        if found is not None:
            return found, False
        with self.lock(key, should_stop) as held:
            if not held:
                return None, False
            found = self.load(key)  # built by another process while we waited
            if found is not None:
                return found, False
            made = build()
            if made is None:
                return None, True
            try:
                self.save(key, made)
            except OSError as exc:
                log.warning("landmark tables not cached in %s: %s", self.folder, exc)
                return made, True
            return self.load(key) or made, True
