"""Scenarios: obstacles placed on a raster during an exercise, and the raster they make.

An obstacle is a GeoJSON geometry (polygon; line with ``width_m``; point with
``radius_m``) and an effect on the cells it touches. A cell is changed when the
(buffered) geometry touches it at all (``rasterize(all_touched=True)``): a blown bridge
or a minefield must close every cell it reaches, not only those whose centre it covers.

Effects, applied obstacle after obstacle (later ones win where they overlap):

* ``no_go``: the cell becomes NO-GO (value ``max_cost``);
* ``go``: cost 0 (a bridge or ford: passable even over water or nodata);
* ``set V``: value ``V`` (``V >= max_cost`` is NO-GO);
* ``add V`` / ``multiply F``: the value changed and clipped to ``0..max_cost - 1``; a
  NO-GO cell stays NO-GO.

Integer rasters round the result to the nearest integer.

The changed raster (:func:`derive`) keeps the base values in one file-backed array per
base raster, mapped copy-on-write: a scenario holds privately only the 4 KiB pages its
obstacles touch (plus its NO-GO mask and, once asked for, its component labels).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import tempfile
import threading
from dataclasses import dataclass, field
from typing import IO

import numpy as np
import rasterio.features
import rasterio.warp
import shapely.geometry
from affine import Affine

from service.errors import InvalidInput, ObstacleTooLarge, UnsupportedCombination
from service.raster import scenario_tables
from service.raster.memory import CostRaster

PAGE_BYTES = 4096
#: A scenario's own reuse cache of search trees (the raster's is 256 MiB by default):
#: fifty scenarios must not each hold as much as the raster.
SCENARIO_CACHE_BYTES = 32 << 20
ID_PATTERN = r"^[a-z0-9_-]{1,64}$"
POLYGONS = ("Polygon", "MultiPolygon")
LINES = ("LineString", "MultiLineString")
POINTS = ("Point", "MultiPoint")


@dataclass(frozen=True)
class Effect:
    """``kind`` one of no_go, go, set, add, multiply; ``value`` for the last three."""

    kind: str
    value: float = 0.0

    def apply(self, values: np.ndarray, max_cost: int, no_go: np.ndarray) -> np.ndarray:
        """The new values of cells ``values`` (their NO-GO flags ``no_go``)."""
        out = values.astype(np.float64)
        if self.kind == "no_go":
            out[:] = max_cost
        elif self.kind == "go":
            out[:] = 0.0
        elif self.kind == "set":
            out[:] = min(self.value, max_cost)
        else:
            changed = out + self.value if self.kind == "add" else out * self.value
            changed = np.clip(changed, 0.0, max_cost - 1)
            out = np.where(no_go, max_cost, changed)
        return out


@dataclass(frozen=True)
class Obstacle:
    id: str
    geometry: dict
    effect: Effect
    crs: str | None = None
    width_m: float | None = None
    radius_m: float | None = None


@dataclass(frozen=True)
class Change:
    """What one obstacle did: cells touched and their bounding window (rows, cols)."""

    id: str
    cells: int
    window: tuple[int, int, int, int]
    list: list[tuple[int, int]] | None = None


def obstacle_mask(raster: CostRaster, obstacle: Obstacle, max_cells: int):
    """``(mask, (row0, row1, col0, col1))``: the cells the obstacle touches, in their
    bounding window (``None`` window if it touches none).

    Raises
    ------
    InvalidInput
        A geometry of the wrong kind, a line without ``width_m``, a point without
        ``radius_m``, or a CRS that cannot be read.
    ObstacleTooLarge
        If it touches more than ``max_cells`` cells.
    """
    shape = _buffered(raster, obstacle)
    rows, cols = raster.shape
    minx, miny, maxx, maxy = shape.bounds
    inverse = ~raster.transform
    corners = [inverse @ (x, y) for x in (minx, maxx) for y in (miny, maxy)]
    c0 = max(int(math.floor(min(c for c, _ in corners))) - 1, 0)
    c1 = min(int(math.ceil(max(c for c, _ in corners))) + 1, cols)
    r0 = max(int(math.floor(min(r for _, r in corners))) - 1, 0)
    r1 = min(int(math.ceil(max(r for _, r in corners))) + 1, rows)
    if r0 >= r1 or c0 >= c1:
        return np.zeros((0, 0), dtype=bool), None
    if (r1 - r0) * (c1 - c0) > 4 * max_cells + 64:
        raise ObstacleTooLarge(_too_large(obstacle, (r1 - r0) * (c1 - c0), max_cells))
    mask = rasterio.features.rasterize(
        [(shapely.geometry.mapping(shape), 1)],
        out_shape=(r1 - r0, c1 - c0),
        transform=raster.transform @ Affine.translation(c0, r0),
        all_touched=True,
        fill=0,
        dtype="uint8",
    ).astype(bool)
    count = int(mask.sum())
    if count > max_cells:
        raise ObstacleTooLarge(_too_large(obstacle, count, max_cells))
    if count == 0:
        return mask, None
    return mask, (r0, r1, c0, c1)


def _too_large(obstacle: Obstacle, cells: int, max_cells: int) -> str:
    return (
        f"obstacle {obstacle.id!r} touches about {cells} cells, more than the limit of "
        f"{max_cells} (COSTRASTERKIT_MAX_OBSTACLE_CELLS); split it or make it smaller"
    )


def _buffered(raster: CostRaster, obstacle: Obstacle):
    """The obstacle as a shapely geometry in the raster's CRS, lines and points buffered."""
    geometry = obstacle.geometry
    kind = geometry.get("type") if isinstance(geometry, dict) else None
    if kind not in POLYGONS + LINES + POINTS:
        raise InvalidInput(
            f"obstacle {obstacle.id!r}: geometry type {kind!r} is not one of "
            f"{', '.join(POLYGONS + LINES + POINTS)}"
        )
    if obstacle.crs is not None:
        try:
            geometry = rasterio.warp.transform_geom(obstacle.crs, raster.crs, geometry)
        except Exception as exc:  # rasterio raises several kinds for a bad CRS or shape
            raise InvalidInput(
                f"obstacle {obstacle.id!r}: cannot reproject from {obstacle.crs!r}: {exc}"
            ) from None
    try:
        shape = shapely.geometry.shape(geometry)
    except Exception as exc:  # shapely's errors for malformed coordinates vary
        raise InvalidInput(f"obstacle {obstacle.id!r}: bad geometry: {exc}") from None
    if kind in LINES or kind in POINTS:
        size = obstacle.width_m if kind in LINES else obstacle.radius_m
        if size is None:
            need = "width_m" if kind in LINES else "radius_m"
            raise InvalidInput(f"obstacle {obstacle.id!r}: a {kind} needs {need} (metres)")
        shape = shape.buffer(size / 2 if kind in LINES else size)
    if shape.is_empty or not shape.is_valid:
        raise InvalidInput(f"obstacle {obstacle.id!r}: the geometry is empty or invalid")
    return shape


def content_hash(raster: CostRaster) -> str:
    """blake2b of the values, the transform and the CRS: which file a scenario was made on."""
    digest = hashlib.blake2b(digest_size=16)
    digest.update(np.ascontiguousarray(raster.values).tobytes())
    digest.update(repr(tuple(raster.transform)).encode())
    digest.update(str(raster.crs).encode())
    digest.update(f"{raster.max_cost}:{raster.nodata}".encode())
    return digest.hexdigest()


@dataclass(eq=False)
class Derived:
    """A scenario applied: the changed raster and what each obstacle did."""

    raster: CostRaster
    changes: list[Change]
    #: ``"base"``: every change raised cost, the base raster's landmark tables serve;
    #: ``"customised"``: some change lowered cost, a copy of them lowered where it did
    #: (:mod:`~service.engine.landmark_repair`, in the background once the base's are
    #: ready); ``"none"``: plain octile A* (the base has no tables, or they are larger
    #: than ``tables_bytes``).
    landmarks: str
    cells_changed: int
    base: CostRaster = field(repr=False)

    private_pages: int = 0
    #: No cell turned NO-GO or passable: the base's component labels serve.
    shares_labels: bool = False
    #: Flat ids of the cells the obstacles touched.
    cells: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64), repr=False)
    tables_bytes: int = 256 << 20
    #: Set once customising has started, and once it has ended.
    customising: threading.Event = field(default_factory=threading.Event, repr=False)
    customised: threading.Event = field(default_factory=threading.Event, repr=False)

    @property
    def nbytes(self) -> int:
        """Private bytes by construction: the copied 4 KiB pages of values and NO-GO
        mask, the codes when they are not the values, the component labels of its own,
        the search trees its reuse cache holds, its customised landmark tables (search
        workspaces, paged in as searches touch them, are not counted)."""
        raster = self.raster
        arrays = [] if self.shares_labels else raster.components_made()
        if not np.may_share_memory(raster.codes, raster.values):
            arrays.append(raster.codes)
        cached = int(raster.router.cache.stats()["bytes"])
        tables = raster.router.landmarks if self.landmarks == "customised" else None
        own = tables.nbytes if tables is not None else 0
        return self.private_pages * PAGE_BYTES + sum(int(a.nbytes) for a in arrays) + cached + own

    def sync_landmarks(self) -> None:
        """Once the base's landmark tables are ready: hand them on (``"base"``), or start
        customising a copy of them in the background (``"customised"``)."""
        scenario_tables.sync(self)

    def wait_landmarks(self, timeout: float | None = None) -> bool:
        """Whether customised tables are in place (waiting up to ``timeout``)."""
        return self.customised.wait(timeout) and self.raster.router.landmarks is not None


class _Backing:
    """One file per base raster holding its values and NO-GO mask, mapped copy-on-write
    by each scenario: an unlinked temporary file whose pages are shared page cache, and
    each scenario's mappings copy only the pages it writes."""

    _lock = threading.Lock()
    _files: dict[int, tuple[CostRaster, IO[bytes]]] = {}

    @classmethod
    def maps(cls, base: CostRaster) -> tuple[np.ndarray, np.ndarray]:
        with cls._lock:
            entry = cls._files.get(id(base))
            if entry is None or entry[0] is not base:
                made: IO[bytes] = tempfile.TemporaryFile(prefix="costrasterkit-scenario-")
                made.write(np.ascontiguousarray(base.values).tobytes())
                made.write(np.ascontiguousarray(base.no_go).tobytes())
                made.flush()
                entry = (base, made)
                cls._files[id(base)] = entry
        mapped = entry[1]
        values = np.memmap(mapped, dtype=base.values.dtype, mode="c", shape=base.shape)
        no_go = np.memmap(
            mapped, dtype=np.bool_, mode="c", shape=base.shape, offset=base.values.nbytes
        )
        return values, no_go

    @classmethod
    def release(cls, base: CostRaster) -> None:
        with cls._lock:
            entry = cls._files.pop(id(base), None)
        if entry is not None:
            entry[1].close()


def release(base: CostRaster) -> None:
    """Drop the backing file of a raster no longer served (its scenarios keep their maps)."""
    _Backing.release(base)


def derive(
    base: CostRaster, obstacles: list[Obstacle], max_cells: int, tables_bytes: int = 256 << 20
) -> Derived:
    """The base raster with the obstacles applied in order (see the module docstring).

    Raises
    ------
    InvalidInput, ObstacleTooLarge
        As :func:`obstacle_mask`.
    UnsupportedCombination
        NO-GO asked of an integer raster whose type cannot hold ``max_cost``.
    """
    masks = [(o, *obstacle_mask(base, o, max_cells)) for o in obstacles]
    values, no_go = _Backing.maps(base)
    changes: list[Change] = []
    touched = []
    integer = np.issubdtype(values.dtype, np.integer)
    for obstacle, mask, window in masks:
        if window is None:
            changes.append(Change(obstacle.id, 0, (0, 0, 0, 0), []))
            continue
        r0, _, c0, _ = window
        rows, cols = np.nonzero(mask)
        rows, cols = rows + r0, cols + c0
        old = np.asarray(values[rows, cols])
        new = obstacle.effect.apply(
            old, base.max_cost, np.asarray(no_go_now(base, values, rows, cols))
        )
        if integer:
            new = np.rint(new)
            top = np.iinfo(values.dtype).max
            if top < base.max_cost and bool(np.any(new >= base.max_cost)):
                raise UnsupportedCombination(
                    f"obstacle {obstacle.id!r}: raster {base.name!r} holds {values.dtype} "
                    f"values, which cannot reach its max_cost {base.max_cost}: no cell of it "
                    "can be made NO-GO (use a large add or multiply instead)"
                )
            new = np.clip(new, 0, top)
        values[rows, cols] = new.astype(values.dtype)
        touched.append(rows * base.shape[1] + cols)
        listed = list(zip(rows.tolist(), cols.tolist())) if rows.size <= 100 else None
        bounds = (int(rows.min()), int(rows.max()) + 1, int(cols.min()), int(cols.max()) + 1)
        changes.append(Change(obstacle.id, int(rows.size), bounds, listed))
    raster = CostRaster(
        name=base.name,
        values=values,
        transform=base.transform,
        crs=base.crs,
        max_cost=base.max_cost,
        nodata=base.nodata,
        source=base.source,
        elevation=base.elevation,
        layers=base.layers,
        routing=dataclasses.replace(
            base.routing, cache_bytes=min(base.routing.cache_bytes, SCENARIO_CACHE_BYTES)
        ),
    )
    flat = np.unique(np.concatenate(touched)) if touched else np.zeros(0, dtype=np.int64)
    old_slowness = base.lut[base.codes.reshape(-1)[flat]]
    new_slowness = raster.lut[raster.codes.reshape(-1)[flat]]
    raised = bool(np.all(new_slowness >= old_slowness))
    # The NO-GO mask: the base's, mapped copy-on-write, with the changed cells set as the
    # raster's own rule (an infinite slowness) makes them; the full mask just computed
    # is dropped. Where no cell turned NO-GO or passable, connectivity is the base's:
    # its component labels serve (they are the bulk of a scenario's memory otherwise).
    rows, cols = np.divmod(flat, base.shape[1])
    no_go[rows, cols] = raster.no_go[rows, cols]
    raster.no_go = no_go
    same_regions = bool(np.array_equal(no_go[rows, cols], base.no_go[rows, cols]))
    if same_regions:
        raster.share_components(base)
    pages = np.concatenate((flat * values.itemsize, values.nbytes + flat)) // PAGE_BYTES
    derived = Derived(
        raster=raster,
        changes=changes,
        landmarks=scenario_tables.policy(base, raised, tables_bytes),
        cells_changed=int(flat.size),
        base=base,
        private_pages=int(np.unique(pages).size),
        shares_labels=same_regions,
        cells=flat,
        tables_bytes=tables_bytes,
    )
    # Raised costs only (or new NO-GO): every step costs at least what it did on the base
    # raster, so the base's landmark potentials (1-Lipschitz on the base costs, hence
    # lower bounds of base distances <= changed distances) stay admissible and
    # consistent. A lowered cost would break that: a copy is lowered where it did.
    raster.router.preprocessing_state = "off"  # never built for a scenario itself
    derived.sync_landmarks()
    return derived


def no_go_now(base: CostRaster, values: np.ndarray, rows: np.ndarray, cols: np.ndarray):
    """NO-GO flags of cells as the values changed so far make them (value or nodata)."""
    current = np.asarray(values[rows, cols])
    flags = current >= base.max_cost
    if base.nodata is not None and not np.isnan(base.nodata):
        flags |= current == base.nodata
    return flags
