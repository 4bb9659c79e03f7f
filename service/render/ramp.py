"""The colour ramp of cost-raster pictures.

Each picture pixel gets a *shade index* (``uint8``): ``0 .. LEVELS - 1`` for passable
ground, :data:`NO_GO_INDEX` for NO-GO and :data:`OUTSIDE_INDEX` outside the raster.
Passable shades run from GO (``r = 0``) to the dearest Maybe-GO at ``sqrt(r)``, so the
low resistances that dominate real terrain (most slopes give ``r < 0.3``) stay apart.
"""

from __future__ import annotations

import numpy as np

LEVELS = 254
NO_GO_INDEX = 254
OUTSIDE_INDEX = 255

#: Anchors of the passable ramp: (position in sqrt(r), RGB). The first is GO.
RAMP_ANCHORS: tuple[tuple[float, tuple[int, int, int]], ...] = (
    (0.0, (237, 248, 217)),
    (0.3, (173, 221, 142)),
    (0.55, (250, 182, 70)),
    (0.8, (217, 95, 14)),
    (1.0, (127, 39, 4)),
)
GO_RGB = RAMP_ANCHORS[0][1]
NO_GO_RGB = (52, 73, 94)
OUTSIDE_RGBA = (0, 0, 0, 0)


def _palette() -> np.ndarray:
    """``(256, 4)`` RGBA for every shade index."""
    positions = np.array([p for p, _ in RAMP_ANCHORS])
    colours = np.array([c for _, c in RAMP_ANCHORS], dtype=np.float64)
    at = np.linspace(0.0, 1.0, LEVELS)
    rgb = np.column_stack([np.interp(at, positions, colours[:, k]) for k in range(3)])
    palette = np.zeros((256, 4), dtype=np.uint8)
    palette[:LEVELS, :3] = np.round(rgb).astype(np.uint8)
    palette[:LEVELS, 3] = 255
    palette[NO_GO_INDEX] = (*NO_GO_RGB, 255)
    palette[OUTSIDE_INDEX] = OUTSIDE_RGBA
    return palette


PALETTE = _palette()


def shade_of(values: np.ndarray, no_go: np.ndarray, max_cost: int) -> np.ndarray:
    """Shade indices of cost ``values`` (``no_go`` marks NO-GO cells).

    Examples
    --------
    >>> shade_of(np.array([0, 45, 89, 90]), np.array([False, False, False, True]), 90).tolist()
    [0, 179, 252, 254]
    """
    r = np.minimum(values.astype(np.float64) / max_cost, 1.0)
    shade = np.round(np.sqrt(r) * (LEVELS - 1)).astype(np.uint8)
    shade[no_go] = NO_GO_INDEX
    return shade


def shade_rgb(r: float) -> tuple[int, int, int]:
    """The colour of a passable cell of resistance ``r`` (``0 <= r < 1``)."""
    index = int(round(np.sqrt(min(max(r, 0.0), 1.0)) * (LEVELS - 1)))
    return tuple(int(v) for v in PALETTE[index, :3])  # type: ignore[return-value]
