"""What observers see: the union of their viewsheds over a raster's elevation."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from service.engine.viewshed import add_viewshed, window_of
from service.errors import InvalidInput, RequestTooLarge
from service.ops.endpoints import cell_echo
from service.ops.options import Limits, Observer
from service.raster.coords import normalise_crs, point_to_cell
from service.raster.files import require_elevation


@dataclass(frozen=True)
class Visibility:
    visible: np.ndarray  # bool, the raster's shape
    window: tuple[int, int, int, int]  # rows and cols holding every observer's range
    observers: list[dict]


def visibility(
    raster,
    observers: Sequence[Observer],
    crs: str | None,
    limits: Limits,
    max_window_cells: int | None = None,
) -> Visibility:
    """The union of the observers' viewsheds.

    Raises ``NoElevation``, ``PointOutsideRaster``, ``InvalidInput`` (an observer on
    unknown ground) and ``RequestTooLarge`` (a window over ``max_window_cells``, or more
    sight-line samples than ``limits.viewshed_max_samples``).
    """
    elevation = require_elevation(raster, "a viewshed")
    crs = normalise_crs(crs)
    cells = [point_to_cell(raster, o.point, crs, f"observer {i}") for i, o in enumerate(observers)]
    windows = [
        window_of(cell, raster.sampling, o.range_m, raster.shape)
        for cell, o in zip(cells, observers)
    ]
    window = (
        min(w[0] for w in windows),
        max(w[1] for w in windows),
        min(w[2] for w in windows),
        max(w[3] for w in windows),
    )
    rows, cols = window[1] - window[0], window[3] - window[2]
    if max_window_cells is not None and rows * cols > max_window_cells:
        raise RequestTooLarge(
            f"the viewshed window is {rows} x {cols} cells, more than the limit of "
            f"{max_window_cells} a GeoTIFF may hold; use shorter range_m"
        )
    work = sum(
        (w[1] - w[0]) * (w[3] - w[2]) * o.range_m / min(raster.sampling)
        for w, o in zip(windows, observers)
    )
    if work > limits.viewshed_max_samples:
        cell = min(raster.sampling)
        most = limits.viewshed_max_samples
        raise RequestTooLarge(
            f"the observers' ranges need about {work:.3g} sight-line samples on raster "
            f"{raster.name!r} ({cell:g} m cells), more than the limit of {most:.3g}; use "
            f"shorter range_m (one observer may see about {cell * (most / 4) ** (1 / 3):.0f}"
            " m here) or fewer observers"
        )
    visible = np.zeros(raster.shape, dtype=bool)
    echo = []
    for i, (cell, o) in enumerate(zip(cells, observers)):
        if not np.isfinite(elevation[cell]):
            raise InvalidInput(
                f"observer {i} stands on a cell of raster {raster.name!r} "
                "with unknown elevation; move it onto known ground"
            )
        add_viewshed(
            visible, elevation, cell, raster.sampling, o.eye_height_m, o.target_height_m, o.range_m
        )
        echo.append(
            {
                **cell_echo(raster, cell),
                "ground_m": float(elevation[cell]),
                "eye_height_m": o.eye_height_m,
                "target_height_m": o.target_height_m,
                "range_m": o.range_m,
            }
        )
    return Visibility(visible, window, echo)
