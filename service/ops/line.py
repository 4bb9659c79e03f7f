"""The straight line's cells, their resistance, and where it first meets NO-GO."""

from __future__ import annotations

import numpy as np

from service.engine.line import straight_line_cells
from service.engine.route import path_length
from service.errors import RequestTooLarge
from service.ops.endpoints import cell_echo, locate, view_around
from service.ops.options import Limits


def line(raster, start, dest, limits: Limits, *, crs=None) -> dict:
    """The cells ([col, row]) of the segment between the points, in order."""
    ends = locate(raster, start, dest, crs)
    cells = straight_line_cells(ends.start, ends.dest)
    if len(cells) > limits.max_path_cells:
        raise RequestTooLarge(f"the line has {len(cells)} cells, more than {limits.max_path_cells}")
    view, local = view_around(raster, ends)
    cells = cells - view.offset
    r = view.resistance_at(cells[:, 0], cells[:, 1])
    no_go = view.no_go[cells[:, 0], cells[:, 1]]
    first = int(np.argmax(no_go)) if no_go.any() else None
    return {
        "raster": raster.name,
        "crs": raster.crs_name,
        "cells": (cells + view.offset)[:, ::-1].tolist(),
        "resistance": r.tolist(),
        "length_m": path_length(cells, view.sampling),
        "cell_count": int(len(cells)),
        "passable": first is None,
        "first_no_go": None if first is None else cell_echo(view, tuple(cells[first])),
        "start_cell": cell_echo(view, local.start),
        "destination_cell": cell_echo(view, local.dest),
    }
