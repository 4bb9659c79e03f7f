"""A compact cost grid: small unsigned integer codes plus a slowness lookup table.

The engine integrates *slowness* ``1 / (1 - r)`` (``inf`` on NO-GO). Holding it as a
float64 array costs 8 bytes a cell; a cost raster has at most ``max_cost + 1``
distinct slowness values, so the grid keeps one ``uint8`` (or ``uint16``) code per
cell and a table ``lut[code] -> slowness``: a byte a cell, exact to the last bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True, eq=False)
class Grid:
    """``codes`` (2-D unsigned ints) and ``lut`` (float64, ``lut[code]`` is the slowness)."""

    codes: np.ndarray
    lut: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.codes.shape  # type: ignore[return-value]

    @cached_property
    def min_slowness(self) -> float:
        """The smallest finite slowness of any cell (1.0 if none is passable)."""
        present = np.bincount(self.codes.ravel(), minlength=self.lut.size) > 0
        finite = self.lut[present[: self.lut.size]]
        finite = finite[np.isfinite(finite)]
        return float(finite.min()) if finite.size else 1.0

    def slowness_at(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Slowness of the given cells (``inf`` on NO-GO)."""
        return self.lut[self.codes[rows, cols]]

    def slowness(self) -> np.ndarray:
        """The whole grid as a float64 slowness array (8 bytes a cell: for tests)."""
        return self.lut[self.codes]


def code_dtype(levels: int) -> np.dtype:
    """The smallest unsigned dtype that holds codes ``0..levels - 1``."""
    for dtype in (np.uint8, np.uint16, np.uint32):
        if levels - 1 <= np.iinfo(dtype).max:
            return np.dtype(dtype)
    return np.dtype(np.uint64)


def grid_from_slowness(slowness: np.ndarray) -> Grid:
    """Encode a float slowness array (``inf`` = NO-GO) as codes and a table.

    Raises
    ------
    ValueError
        If ``slowness`` is not 2-D or holds NaN or negative values.

    Examples
    --------
    >>> g = grid_from_slowness(np.array([[1.0, 2.0], [np.inf, 2.0]]))
    >>> g.codes.tolist(), g.lut.tolist()
    ([[0, 1], [2, 1]], [1.0, 2.0, inf])
    """
    s = np.asarray(slowness, dtype=np.float64)
    if s.ndim != 2:
        raise ValueError(f"slowness must be a 2-D array, got {s.ndim} dimensions")
    if np.isnan(s).any() or (s < 0.0).any():
        raise ValueError("slowness must be >= 0 or inf (NO-GO), never NaN")
    lut, inverse = np.unique(s, return_inverse=True)
    codes = inverse.reshape(s.shape).astype(code_dtype(lut.size))
    return Grid(np.ascontiguousarray(codes), lut)


def as_grid(slowness_or_grid) -> Grid:
    """A :class:`Grid` from a float slowness array, or anything with ``codes`` and ``lut``."""
    if isinstance(slowness_or_grid, Grid):
        return slowness_or_grid
    codes = getattr(slowness_or_grid, "codes", None)
    lut = getattr(slowness_or_grid, "lut", None)
    if codes is not None and lut is not None:
        return Grid(codes, lut)
    return grid_from_slowness(slowness_or_grid)
