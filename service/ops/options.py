"""The two objects every operation takes: how to seek a path, and what a request may cost.

:class:`RouteOptions` travels whole from the request schema to the engine call, so an
option cannot be dropped on the way, and every answer echoes the options it was computed
with (:meth:`RouteOptions.echo`). :class:`Limits` comes from the settings once.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Alternatives:
    """``count`` routes wanted: the optimum and up to ``count - 1`` others that cost at most
    ``max_stretch`` times it and share at most ``max_shared`` of their length (a step is
    shared within ``corridor_cells`` cells of another route)."""

    count: int = 1
    max_stretch: float = 1.3
    max_shared: float = 0.5
    corridor_cells: int = 3

    def echo(self) -> dict:
        return {
            "alternatives_requested": self.count,
            "max_stretch": self.max_stretch,
            "max_shared": self.max_shared,
            "corridor_cells": self.corridor_cells,
        }


@dataclass(frozen=True)
class Observer:
    """Someone watching: a point (request CRS), eye and target heights, range (m)."""

    point: Sequence[float]
    eye_height_m: float = 2.0
    target_height_m: float = 2.0
    range_m: float = 3000.0


@dataclass(frozen=True)
class Exposure:
    """Minimise ``time + weight * exposed time``, exposed: in a cell an observer sees."""

    observers: tuple[Observer, ...]
    weight: float = 5.0


@dataclass(frozen=True)
class Objective:
    """What a least-cost path minimises: ``time`` times travel time, plus ``exposure.weight``
    times the time observers see, plus ``weight`` times the time-integral of each named
    layer (``layers``: ``(name, weight)`` pairs), see :mod:`service.ops.objective`.

    ``crs`` is that of the observers' points (``None``: the raster's own).
    """

    time: float = 1.0
    exposure: Exposure | None = None
    layers: tuple[tuple[str, float], ...] = ()
    crs: str | None = None

    @property
    def time_only(self) -> bool:
        """No term but time: the plain search, its cost scaled by ``time``."""
        return self.exposure is None and not self.layers

    def echo(self) -> dict:
        """The weights, as the answers repeat them."""
        return {
            "time": self.time,
            "exposure_weight": None if self.exposure is None else self.exposure.weight,
            "layer": dict(self.layers),
        }


@dataclass(frozen=True)
class RouteOptions:
    """How a least-cost path is sought, for every operation that seeks one.

    ``neighbours`` 8 (king's moves) or 16 (also knight's moves); ``corner_cutting`` lets a
    diagonal pass between two NO-GO cells; ``slope_distance`` makes step lengths 3-D over
    the raster's elevation; ``alternatives`` asks for several routes; ``objective`` weighs
    more than time (time seen by observers, layers; ``None``: time alone; the concealed
    route's is ``time 1`` plus its exposure); ``snap`` moves an endpoint in NO-GO, or in a
    region the other endpoint cannot reach, to the nearest cell it can use, at most
    ``snap_max_m`` away (``None``: three of the raster's larger cell size), see
    :func:`service.ops.snapping.snap_ends`.
    """

    corner_cutting: bool = False
    neighbours: int = 8
    slope_distance: bool = False
    alternatives: Alternatives = field(default_factory=Alternatives)
    objective: Objective | None = None
    snap: bool = False
    snap_max_m: float | None = None

    @property
    def exposure(self) -> Exposure | None:
        """The objective's exposure term, if any."""
        return None if self.objective is None else self.objective.exposure

    def objective_echo(self) -> dict | None:
        """The objective's weights as answers echo them (``None`` without one)."""
        return None if self.objective is None else self.objective.echo()

    def echo(self) -> dict:
        """The options every answer repeats, as they were applied."""
        return {
            "corner_cutting": self.corner_cutting,
            "neighbours": self.neighbours,
            "slope_distance": self.slope_distance,
        }


@dataclass(frozen=True)
class Limits:
    """What one request may cost (from ``service.config.Settings``)."""

    max_path_cells: int = 5_000_000
    max_search_cells: int = 0
    cost_distance_max_cells: int = 16_000_000
    viewshed_max_samples: int = 200_000_000
    viewshed_tiff_max_cells: int = 16_000_000
    max_batch: int = 2000
