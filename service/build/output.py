"""Writing GeoTIFFs and layer-stack folders so that a failed build leaves nothing behind."""

from __future__ import annotations

import os
import shutil
import uuid
from collections.abc import Callable
from pathlib import Path

import numpy as np
import rasterio

from service.build.grid import BuildError, Grid

GTIFF_OPTIONS = {"tiled": True, "blockxsize": 256, "blockysize": 256, "compress": "deflate"}


def write_geotiff(
    path: Path,
    array: np.ndarray,
    grid: Grid,
    tags: dict[str, str] | None = None,
    nodata: float | None = None,
    predictor: int | None = None,
) -> None:
    """Write one band, tiled and DEFLATE-compressed."""
    options = dict(GTIFF_OPTIONS)
    if predictor:
        options["predictor"] = predictor
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        width=grid.width,
        height=grid.height,
        count=1,
        dtype=array.dtype.name,
        crs=grid.crs,
        transform=grid.transform,
        nodata=nodata,
        **options,
    ) as dst:
        dst.write(array, 1)
        if tags:
            dst.update_tags(**tags)


def _fresh_name(out: Path, suffix: str) -> Path:
    # A fresh name (not mkstemp, whose 0600 mode would stick): GDAL creates it with the umask.
    return out.with_name(f".{out.name}.{uuid.uuid4().hex[:12]}.{suffix}")


def _output_error(out: Path, exc: OSError, what: str) -> BuildError:
    return BuildError(
        f"cannot write {out}: {exc}; --out must name {what} in an existing, writable folder",
        code="build_output",
    )


def write_file_atomically(out: Path, write: Callable[[Path], None]) -> None:
    """``write(tmp)`` beside ``out``, then move it into place; never a half-written ``out``."""
    tmp = _fresh_name(out, "tmp")
    try:
        write(tmp)
        os.replace(tmp, out)
    except OSError as exc:  # RasterioIOError is an OSError too
        raise _output_error(out, exc, "a file") from exc
    finally:
        tmp.unlink(missing_ok=True)


def write_folder_atomically(out: Path, write: Callable[[Path], None], marker: str) -> None:
    """``write(tmp_dir)`` beside ``out``, then swap it in.

    An existing ``out`` is replaced only if it holds ``marker`` (one of ours): a build
    never deletes a folder it did not make.
    """
    if out.exists() and not (out.is_dir() and (out / marker).is_file()):
        raise BuildError(
            f"cannot write {out}: it exists and is not a layer stack (no {marker}); "
            "remove it or choose another --out",
            code="build_output",
        )
    tmp, old = _fresh_name(out, "tmp"), _fresh_name(out, "old")
    try:
        tmp.mkdir()
        write(tmp)
        if out.exists():
            os.replace(out, old)
        os.replace(tmp, out)
    except OSError as exc:
        if old.exists() and not out.exists():
            os.replace(old, out)  # put the previous stack back
        raise _output_error(out, exc, "a folder") from exc
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        shutil.rmtree(old, ignore_errors=True)
