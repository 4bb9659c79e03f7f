"""The scenarios of the loaded rasters, kept in a store (:mod:`.store`): an embedded
SQLite database, or PostgreSQL for several hosts.

One row per scenario: its obstacles (as JSON, exactly as put), the content hash of the
raster it was made on, and when. A PUT writes its row in one transaction before it
answers, so a crash leaves the old row or the new one, never a mix; at start-up and on
reload every row is applied again. A row whose hash differs from the raster now loaded
is *stale*: reported, and refused for queries (its cells may no longer mean the same
ground). Another process writing the database is noticed through the store's version
(SQLite's ``data_version``, a counter in PostgreSQL) before the next scenario is looked
up.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from dataclasses import dataclass

from service.errors import (
    InvalidInput,
    ScenarioNotFound,
    ScenarioStale,
    TooManyObstacles,
    TooManyScenarios,
    UnsupportedCombination,
)
from service.raster.memory import CostRaster
from service.raster.scenario import Derived, Effect, Obstacle, content_hash, derive, release

log = logging.getLogger("costrasterkit")


@dataclass(frozen=True)
class ScenarioLimits:
    max_obstacles: int = 100
    max_scenarios: int = 50
    max_obstacle_cells: int = 1_000_000
    tables_bytes: int = 256 << 20  # customised landmark tables per scenario, at most


@dataclass(eq=False)
class Entry:
    raster: str
    scenario: str
    obstacles: list[dict]
    raster_hash: str
    updated: float
    derived: Derived | None  # None when stale
    stale: bool = False


def effect_of(spec) -> Effect:
    """``"no_go"``, ``"go"`` or ``{"set"|"add"|"multiply": number}`` as an :class:`Effect`."""
    if spec in ("no_go", "go"):
        return Effect(spec)
    if isinstance(spec, dict) and len(spec) == 1:
        ((kind, value),) = spec.items()
        if kind in ("set", "add", "multiply"):
            return Effect(kind, float(value))
    raise InvalidInput(f"effect {spec!r} is not no_go, go, or one of set/add/multiply: number")


def obstacle_of(spec: dict) -> Obstacle:
    return Obstacle(
        id=spec["id"],
        geometry=spec["geometry"],
        effect=effect_of(spec["effect"]),
        crs=spec.get("crs"),
        width_m=spec.get("width_m"),
        radius_m=spec.get("radius_m"),
    )


class ScenarioBook:
    """Scenarios by (raster, scenario) for one registry; persisted under ``state_dir``."""

    def __init__(self, store, limits: ScenarioLimits | None = None) -> None:
        #: A :class:`~service.raster.store.SqliteStore` or ``PostgresStore``.
        self.store = store
        self.limits = limits or ScenarioLimits()
        self._entries: dict[tuple[str, str], Entry] = {}
        self._rasters: dict[str, CostRaster] = {}
        self._hashes: dict[str, tuple[CostRaster, str]] = {}
        self._lock = threading.RLock()
        self._version = None

    # -- the database ----------------------------------------------------------------

    def _rows(self) -> list[tuple]:
        self._version = self.store.version()
        return self.store.rows()

    def _write(self, raster: str, scenario: str, entry: Entry | None) -> None:
        row = None
        if entry is not None:
            row = (raster, scenario, json.dumps(entry.obstacles), entry.raster_hash, entry.updated)
        self.store.write(raster, scenario, row)

    # -- binding to the loaded rasters -----------------------------------------------

    def bind(self, rasters) -> None:
        """Apply every stored scenario to ``rasters`` (at start-up and after a reload)."""
        with self._lock:
            fresh = {r.name: r for r in rasters if isinstance(r, CostRaster)}
            for old in self._rasters.values():
                if fresh.get(old.name) is not old:
                    release(old)
            self._rasters = fresh
            self._entries = {}
            for row in self._rows():
                self._entries[(row[0], row[1])] = self._apply(*row)

    def refresh(self) -> None:
        """Pick up what another process committed since we last read."""
        with self._lock:
            version = self.store.version()
            if version == self._version:
                return
            fresh: dict[tuple[str, str], Entry] = {}
            for row in self._rows():
                old = self._entries.get((row[0], row[1]))
                if old is not None and (old.updated, old.raster_hash) == (row[4], row[3]):
                    fresh[(row[0], row[1])] = old
                else:
                    fresh[(row[0], row[1])] = self._apply(*row)
            self._entries = fresh

    def hash_of(self, raster: CostRaster) -> str:
        known = self._hashes.get(raster.name)
        if known is None or known[0] is not raster:
            known = (raster, content_hash(raster))
            self._hashes[raster.name] = known
        return known[1]

    def _apply(self, raster_name, scenario, obstacles_json, raster_hash, updated) -> Entry:
        obstacles = (
            json.loads(obstacles_json) if isinstance(obstacles_json, str) else obstacles_json
        )
        entry = Entry(raster_name, scenario, obstacles, raster_hash, updated, None, True)
        raster = self._rasters.get(raster_name)
        if raster is None or self.hash_of(raster) != raster_hash:
            log.warning("scenario %r of raster %r is stale", scenario, raster_name)
            return entry
        try:
            entry.derived = self._derive(raster, obstacles)
            entry.stale = False
        except Exception:  # a stored row that no longer applies must not stop the service
            log.exception("scenario %r of raster %r could not be applied", scenario, raster_name)
        return entry

    def _derive(self, raster: CostRaster, obstacles: list[dict]) -> Derived:
        limits = self.limits
        obstacles_made = [obstacle_of(o) for o in obstacles]
        return derive(raster, obstacles_made, limits.max_obstacle_cells, limits.tables_bytes)

    # -- lookups ---------------------------------------------------------------------

    def base(self, name: str) -> CostRaster:
        raster = self._rasters.get(name)
        if raster is None:
            raise UnsupportedCombination(
                f"raster {name!r} is read window by window (lazy); scenarios need a raster "
                "held in memory"
            )
        return raster

    def entry(self, raster: str, scenario: str) -> Entry:
        self.refresh()
        entry = self._entries.get((raster, scenario))
        if entry is None:
            known = ", ".join(self.names(raster)) or "none"
            raise ScenarioNotFound(
                f"raster {raster!r} has no scenario {scenario!r}; its scenarios: {known}"
            )
        return entry

    def resolve(self, raster: str, scenario: str) -> CostRaster:
        """The changed raster a query on ``scenario`` runs on."""
        entry = self.entry(raster, scenario)
        if entry.derived is None:
            raise ScenarioStale(
                f"scenario {scenario!r} was put on a different version of raster {raster!r} "
                "(the file changed since); PUT it again to apply it to the raster now loaded"
            )
        entry.derived.sync_landmarks()
        return entry.derived.raster

    def names(self, raster: str) -> list[str]:
        return sorted(s for r, s in self._entries if r == raster)

    def entries(self, raster: str) -> list[Entry]:
        self.refresh()
        return [self._entries[(raster, s)] for s in self.names(raster)]

    # -- changes ---------------------------------------------------------------------

    def put(self, raster: str, scenario: str, obstacles: list[dict]) -> Entry:
        """Replace a scenario's obstacles (validated, applied, then written)."""
        base = self.base(raster)
        if len(obstacles) > self.limits.max_obstacles:
            raise TooManyObstacles(
                f"{len(obstacles)} obstacles, more than the limit of "
                f"{self.limits.max_obstacles} a scenario may hold "
                "(COSTRASTERKIT_MAX_OBSTACLES)"
            )
        ids = [o["id"] for o in obstacles]
        if len(set(ids)) != len(ids):
            raise InvalidInput("obstacle ids must be unique within a scenario")
        derived = self._derive(base, obstacles)
        with self._lock:
            self.refresh()
            if (raster, scenario) not in self._entries and len(
                self.names(raster)
            ) >= self.limits.max_scenarios:
                raise TooManyScenarios(
                    f"raster {raster!r} holds {len(self.names(raster))} scenarios, the limit "
                    "(COSTRASTERKIT_MAX_SCENARIOS); delete one first"
                )
            entry = Entry(raster, scenario, obstacles, self.hash_of(base), time.time(), derived)
            self._write(raster, scenario, entry)
            self._entries[(raster, scenario)] = entry
            return entry

    def put_obstacle(self, raster: str, scenario: str, obstacle: dict) -> Entry:
        """Add or replace one obstacle (the scenario is made if it does not exist)."""
        with self._lock:
            self.refresh()
            current = self._entries.get((raster, scenario))
            obstacles = list(current.obstacles) if current is not None else []
            at = [i for i, o in enumerate(obstacles) if o["id"] == obstacle["id"]]
            if at:
                obstacles[at[0]] = obstacle
            else:
                obstacles.append(obstacle)
            return self.put(raster, scenario, obstacles)

    def delete_obstacle(self, raster: str, scenario: str, obstacle_id: str) -> Entry:
        with self._lock:
            current = self.entry(raster, scenario)
            kept = [o for o in current.obstacles if o["id"] != obstacle_id]
            if len(kept) == len(current.obstacles):
                raise ScenarioNotFound(
                    f"scenario {scenario!r} of raster {raster!r} has no obstacle "
                    f"{obstacle_id!r}; its obstacles: "
                    + (", ".join(o["id"] for o in current.obstacles) or "none")
                )
            return self.put(raster, scenario, kept)

    def delete(self, raster: str, scenario: str) -> None:
        with self._lock:
            self.entry(raster, scenario)
            self._write(raster, scenario, None)
            del self._entries[(raster, scenario)]
