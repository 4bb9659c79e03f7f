"""costrasterkit: cost rasters in memory, answered over HTTP."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

__version__ = "0.1.0"


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/costrasterkit`` (``~/.cache``) when writable, else one in the
    temporary folder (as in a container with a read-only home)."""
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    folder = base / "costrasterkit"
    probe = folder if folder.exists() else base if base.exists() else None
    if probe is not None and os.access(probe, os.W_OK | os.X_OK):
        return folder
    return Path(tempfile.gettempdir()) / f"costrasterkit-{os.getuid()}"


def _writable(folder: Path) -> bool:
    """What numba checks before it uses a cache folder: can a file be made in it?"""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def use_writable_numba_cache() -> str | None:
    """Point ``NUMBA_CACHE_DIR`` at a writable folder when the package's is read-only.

    numba keeps compiled kernels beside the source (``engine/__pycache__``) and needs that
    folder writable even to read them; a read-only install (a container's read-only root
    file system) would stop start-up with "cannot cache function ...: no locator
    available". Then the kernels go to ``<COSTRASTERKIT_CACHE_DIR>/numba`` (or the
    temporary folder), seeded with the ones compiled into the package, so nothing is
    compiled again. Runs on import, before numba reads its configuration; returns the
    folder chosen, or ``None`` when numba's own choice works (or ``NUMBA_CACHE_DIR`` is set).
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    engine = Path(__file__).resolve().parent / "engine"
    shipped = engine / "__pycache__"
    if _writable(shipped):
        return None
    candidates = [Path(os.environ.get("COSTRASTERKIT_CACHE_DIR") or default_cache_dir())]
    candidates.append(Path(tempfile.gettempdir()) / f"costrasterkit-{os.getuid()}")
    for base in candidates:
        target = base / "numba"
        if _writable(target):
            break
    else:
        return None  # nowhere to write: numba reports it
    # numba's folder for a source folder under NUMBA_CACHE_DIR (numba.core.caching).
    import hashlib

    sub = target / f"engine_{hashlib.sha1(str(engine).encode()).hexdigest()}"
    if shipped.is_dir() and not sub.exists():
        staging = Path(tempfile.mkdtemp(prefix=".engine.", dir=target))
        for kernel in shipped.iterdir():
            if kernel.suffix in (".nbi", ".nbc"):
                shutil.copy2(kernel, staging / kernel.name)
        try:
            os.rename(staging, sub)  # whole, or another process was first
        except OSError:
            shutil.rmtree(staging, ignore_errors=True)
    os.environ["NUMBA_CACHE_DIR"] = str(target)
    return str(target)


use_writable_numba_cache()
