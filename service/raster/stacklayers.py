"""The named layers of a raster composed from a layer stack, as objectives weigh them.

A raster composed from ``<area>.layers/`` keeps its stack's layers (shared by every
profile of the stack) so that a route's objective may weigh them. Each layer is a value
per cell:

* ``forest``: forest density, ``0..1`` (the stack's whole percent / 100);
* ``slope``: Horn slope in degrees (float32; ``0`` where the height is unknown);
* one per feature class of the stack (``buildings``, ``water``, ``residential``, ...):
  ``1`` where the class lies, else ``0``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, eq=False)
class StackLayers:
    """The layer values of one stack: ``forest_pct`` (uint8), ``slope_deg`` (float32),
    ``features`` (uint32 bit mask) with ``classes`` (name -> bit); any may be missing."""

    source: str
    forest_pct: np.ndarray | None = field(default=None, repr=False)
    slope_deg: np.ndarray | None = field(default=None, repr=False)
    features: np.ndarray | None = field(default=None, repr=False)
    classes: dict[str, int] = field(default_factory=dict)

    @classmethod
    def of(cls, layers, source: str) -> StackLayers:
        """From a :class:`service.build.layers.Layers` read from disk."""
        slope = layers.slope_deg()
        if slope is not None:
            slope = np.nan_to_num(slope.astype(np.float32), nan=0.0)
            slope.setflags(write=False)
        return cls(
            source=source,
            forest_pct=layers.forest_pct,
            slope_deg=slope,
            features=layers.features,
            classes={c.name: c.bit for c in layers.classes},
        )

    @property
    def names(self) -> list[str]:
        """The layers an objective may name, sorted."""
        names = list(self.classes)
        if self.forest_pct is not None:
            names.append("forest")
        if self.slope_deg is not None:
            names.append("slope")
        return sorted(set(names))

    @property
    def nbytes(self) -> int:
        arrays = (self.forest_pct, self.slope_deg, self.features)
        return sum(int(a.nbytes) for a in arrays if a is not None)

    def values(self, name: str, window: tuple[int, int, int, int] | None = None) -> np.ndarray:
        """The layer ``name`` as float64 per cell, over ``window`` ``(row0, row1, col0,
        col1)`` or the whole grid (``KeyError`` if there is no such layer)."""
        part = (
            (slice(None), slice(None))
            if window is None
            else (
                slice(window[0], window[1]),
                slice(window[2], window[3]),
            )
        )
        if name == "forest" and self.forest_pct is not None:
            return self.forest_pct[part].astype(np.float64) / 100.0
        if name == "slope" and self.slope_deg is not None:
            return self.slope_deg[part].astype(np.float64)
        if name in self.classes and self.features is not None:
            bit = np.uint32(1 << self.classes[name])
            return ((self.features[part] & bit) != 0).astype(np.float64)
        raise KeyError(name)
