"""The loaded rasters by name: read a folder of GeoTIFFs and layer stacks, look them up."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from service.engine.router import RouterConfig
from service.errors import RasterLoadError, RasterNotFound
from service.raster import objectstore
from service.raster.files import (
    ELEVATION_SUFFIX,
    AnyRaster,
    open_raster,
    orphan_sidecar,
    with_elevation,
)
from service.raster.memory import DEFAULT_MAX_COST

#: A layer stack is a folder ``<area>.layers`` (as ``service.build.layers`` writes it).
STACK_SUFFIX = ".layers"


@dataclass(frozen=True)
class LoadOptions:
    """How a raster folder is read (from ``service.config.Settings``)."""

    default_max_cost: int = DEFAULT_MAX_COST
    profiles: Path | None = None
    on_bad: str = "refuse"
    lazy_min_cells: int | None = None
    window_max_cells: int | None = None
    routing: RouterConfig = RouterConfig()


def _add_composed(rasters: dict, composed: dict, folder: Path) -> None:
    for name, raster in composed.items():
        if name in rasters:
            raise RasterLoadError(
                f"raster folder {str(folder)!r}: {name}.tif and the stack-composed raster "
                f"{name} ({raster.source}) share a name; rename one"
            )
    rasters.update(composed)


class Registry:
    """The loaded rasters by name; lookups raise :class:`RasterNotFound`."""

    def __init__(
        self, rasters: dict[str, AnyRaster], problems: dict[str, str] | None = None
    ) -> None:
        self._rasters = dict(sorted(rasters.items()))
        #: Files left out (``skip`` policy): file name -> why.
        self.problems = dict(problems or {})

    @classmethod
    def from_folder(cls, folder: Path, options: LoadOptions | None = None) -> Registry:
        """Load every ``*.tif`` and layer stack in ``folder``.

        A ``*.tif`` of ``lazy_min_cells`` cells or more is opened to be read window by
        window (:mod:`service.lazy`) instead of loaded.

        Layer stacks ``*.layers/`` are composed with the profiles of ``profiles``
        (default ``folder/profiles``) into ``<area>-<profile>`` (see :mod:`.stacks`).
        With ``on_bad="refuse"`` any bad file stops the load; with ``"skip"`` it is left
        out and recorded in :attr:`problems` (but at least one raster must load).

        Raises
        ------
        RasterLoadError
            Missing or empty folder, a bad file (refuse), or nothing loadable (skip).
        """
        opts = options or LoadOptions()
        folder = Path(folder)
        if not folder.is_dir():
            raise RasterLoadError(f"raster folder {str(folder)!r} does not exist")
        paths = sorted(p for p in folder.glob("*.tif") if not p.name.endswith(ELEVATION_SUFFIX))
        stacks = sorted(p for p in folder.glob(f"*{STACK_SUFFIX}") if p.is_dir())
        if not paths and not stacks:
            raise RasterLoadError(
                f"raster folder {str(folder)!r} holds no *.tif file nor *.layers stack"
            )
        rasters: dict[str, AnyRaster] = {}
        problems: dict[str, str] = {}

        def attempt(what: str, load) -> None:
            try:
                load()
            except RasterLoadError as exc:
                if opts.on_bad != "skip":
                    raise
                problems[what] = exc.detail

        for path in paths:
            attempt(
                path.name,
                lambda p=path: rasters.__setitem__(
                    p.stem,
                    with_elevation(
                        open_raster(
                            p,
                            opts.default_max_cost,
                            opts.lazy_min_cells,
                            opts.routing,
                            opts.window_max_cells,
                        ),
                        p,
                    ),
                ),
            )
        for path in sorted(folder.glob(f"*{ELEVATION_SUFFIX}")):
            attempt(path.name, lambda p=path: orphan_sidecar(p, rasters))
        if stacks:
            # The builder is imported only when there is a layer stack to compose.
            from service.raster.stacks import compose_stack, load_profiles

            found: list = []
            attempt(
                "profiles",
                lambda: found.append(load_profiles(opts.profiles or folder / "profiles")),
            )
            for path in stacks if found else ():
                attempt(
                    path.name,
                    lambda p=path: _add_composed(
                        rasters, compose_stack(p, found[0], opts.routing), folder
                    ),
                )
        if not rasters:
            raise RasterLoadError(
                f"raster folder {str(folder)!r}: no usable raster; " + "; ".join(problems.values())
            )
        return cls(rasters, problems)

    @classmethod
    def from_location(cls, location, options: LoadOptions | None = None) -> Registry:
        """:meth:`from_s3` for ``s3://bucket/prefix``, else :meth:`from_folder`."""
        s3 = objectstore.s3_location(location)
        if s3 is None:
            return cls.from_folder(location, options)
        return cls.from_s3(*s3, options)

    @classmethod
    def from_s3(cls, bucket: str, prefix: str, options: LoadOptions | None = None) -> Registry:
        """Every ``*.tif`` right under ``s3://bucket/prefix``, through GDAL's ``/vsis3/``.

        Small ones are read whole, once; from ``lazy_min_cells`` cells on (tiled, uint8 or
        uint16) they are read window by window, tile by tile, as a search needs them.
        Elevation sidecars and layer stacks are not read from object storage.

        Raises
        ------
        RasterLoadError
            The listing fails, the prefix holds no ``*.tif``, a bad file (refuse), or
            nothing loadable (skip).
        """
        opts = options or LoadOptions()
        where = f"raster folder s3://{bucket}/{prefix}"
        objectstore.configure_gdal()
        keys = [
            k for k in objectstore.list_keys(bucket, prefix) if not k.endswith(ELEVATION_SUFFIX)
        ]
        if not keys:
            raise RasterLoadError(f"{where} holds no *.tif file")
        rasters: dict[str, AnyRaster] = {}
        problems: dict[str, str] = {}
        for key in keys:
            path = objectstore.vsi_path(bucket, key)
            try:
                rasters[path.stem] = open_raster(
                    path,
                    opts.default_max_cost,
                    opts.lazy_min_cells,
                    opts.routing,
                    opts.window_max_cells,
                )
            except RasterLoadError as exc:
                if opts.on_bad != "skip":
                    raise
                problems[path.name] = exc.detail
        if not rasters:
            raise RasterLoadError(f"{where}: no usable raster; " + "; ".join(problems.values()))
        return cls(rasters, problems)

    def names(self) -> list[str]:
        return list(self._rasters)

    def __iter__(self):
        return iter(self._rasters.values())

    def __len__(self) -> int:
        return len(self._rasters)

    def get(self, name: str) -> AnyRaster:
        raster = self._rasters.get(name)
        if raster is None:
            known = ", ".join(self._rasters) or "none"
            raise RasterNotFound(f"no raster named {name!r}; loaded rasters: {known}")
        return raster
