"""``costrasterkit build``: the options and the glue to :mod:`service.build.pipeline`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from service.build.grid import BuildError
from service.build.layers import STACK_SUFFIX, Layers
from service.build.pipeline import (
    FOREST_UNITS,
    BuildReport,
    build_layer_stack,
    build_layers,
    resolve_profile,
    write_cost_raster,
)
from service.build.profiles import Profile, load_profile
from service.build.progress import Progress

EPILOG = f"""\
--out AREA{STACK_SUFFIX} writes a layer stack (a folder the service composes with the
profiles of its raster folder at start-up) instead of a cost raster. With several --profile
files, --out must hold {{profile}}, e.g. --out rasters/helsinki-{{profile}}.tif.
"""


def _pair(kind: str):
    def parse(text: str) -> tuple[str, float]:
        name, sep, number = text.partition("=")
        try:
            if not sep or not name:
                raise ValueError
            return name, float(number)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected CLASS={kind}, got {text!r}") from None

    return parse


def add_build_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``costrasterkit build`` to ``parser``."""
    parser.epilog = EPILOG
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    add = parser.add_argument
    add("--out", required=True, help=f"output GeoTIFF, or AREA{STACK_SUFFIX} for a layer stack")
    add("--dem", help="DEM, any GDAL raster (e.g. rasters/source/N57E011.hgt.zip)")
    add("--forest", help="forest density raster, any GDAL raster")
    add(
        "--forest-units",
        choices=sorted(FOREST_UNITS),
        default="fraction",
        help="forest raster values: fraction 0..1 (default) or percent 0..100",
    )
    add(
        "--vegetation",
        nargs="+",
        action="extend",
        default=[],
        metavar="VECTORS",
        help="vegetation polygons, a density per class (natural/landuse/landcover)",
    )
    add(
        "--vegetation-density",
        type=_pair("DENSITY"),
        action="append",
        default=[],
        metavar="CLASS=DENSITY",
        help="density 0..1 of a vegetation class (repeatable)",
    )
    add(
        "--no-go",
        nargs="+",
        action="extend",
        default=[],
        metavar="[CLASS=]VECTORS",
        help="NO-GO areas (buildings, water, wetland); class = file stem unless given",
    )
    add(
        "--go",
        nargs="+",
        action="extend",
        default=[],
        metavar="VECTORS",
        help="roads (GO), lines with a class attribute (see --road-attribute)",
    )
    add("--road-attribute", default="highway", help="attribute naming a road's class")
    add(
        "--road-width",
        type=_pair("METRES"),
        action="append",
        default=[],
        metavar="CLASS=METRES",
        help="full width of a road class, '*' for unknown ones",
    )
    add("--crs", help="projected target CRS in metres (default: the DEM's if projected)")
    add("--resolution", type=float, help="cell size in metres (default: the DEM's)")
    add(
        "--bounds",
        type=float,
        nargs=4,
        metavar=("MINX", "MINY", "MAXX", "MAXY"),
        help="extent in the target CRS (default: the raster inputs' overlap)",
    )
    add("--sea-level", type=float, help="heights at or below are NO-GO, m (default 0 with --dem)")
    add(
        "--profile",
        action="append",
        default=[],
        metavar="FILE",
        help="unit-class profile, TOML or JSON (repeatable; default: the thesis recipe)",
    )
    add("--max-cost", type=int, help="NO-GO value of the thesis recipe, 1..255 (default 90)")
    add("--quiet", action="store_true", help="no progress bars")


def _outputs(out: str, names: list[str]) -> list[str]:
    if len(names) > 1 and "{profile}" not in out:
        raise BuildError(
            f"incompatible options: {len(names)} --profile files need an --out "
            "holding {profile}, e.g. --out area-{profile}.tif"
        )
    if len(set(names)) != len(names):
        raise BuildError(f"two --profile files share a name ({', '.join(names)}); rename one")
    return [out.replace("{profile}", name) for name in names]


def _inputs(args: argparse.Namespace) -> dict:
    return {
        "dem_path": args.dem, "forest_path": args.forest, "forest_units": args.forest_units,
        "vegetation_paths": tuple(args.vegetation),
        "vegetation_density": dict(args.vegetation_density), "no_go_paths": tuple(args.no_go),
        "go_paths": tuple(args.go), "road_attribute": args.road_attribute,
        "road_widths_m": dict(args.road_width), "sea_level_m": args.sea_level,
        "crs": args.crs, "resolution_m": args.resolution,
        "bounds": tuple(args.bounds) if args.bounds else None,
    }  # fmt: skip


def build_from_args(args: argparse.Namespace) -> list[BuildReport]:
    """Everything ``costrasterkit build`` does, short of printing."""
    progress = Progress.for_terminal(args.quiet)
    if Path(args.out).suffix == STACK_SUFFIX:
        if args.profile or args.max_cost is not None:
            raise BuildError(
                f"incompatible options: --out {args.out} writes a layer stack, to "
                "which profiles apply when served; drop --profile/--max-cost"
            )
        return [build_layer_stack(args.out, progress=progress, **_inputs(args))]
    profiles: list[Profile | None] = [load_profile(p) for p in args.profile] or [None]
    chosen = [resolve_profile(p, args.max_cost) for p in profiles]
    outs = _outputs(args.out, [p.name for p in chosen]) if args.profile else [args.out]
    layers: Layers = build_layers(progress=progress, **_inputs(args))
    reports = []
    with progress.stage("composing profiles", len(chosen)) as bar:
        for out, profile in zip(outs, chosen):
            reports.append(write_cost_raster(out, layers, profile))
            bar.update()
    return reports


def run_build(args: argparse.Namespace) -> int:
    """Run ``costrasterkit build``: print a line per output, return 0 (2 on a BuildError)."""
    try:
        reports = build_from_args(args)
    except BuildError as exc:
        print(f"costrasterkit build: error: {exc}", file=sys.stderr)
        return 2
    for note in reports[0].notes:
        print(f"note: {note}", file=sys.stderr)
    for report in reports:
        rows, cols = report.shape
        minx, miny, maxx, maxy = report.bounds
        line = (
            f"wrote {report.out_path}: {rows} x {cols} cells of {_size(report.resolution_m)} m, "
            f"{report.crs}, bounds {minx:.0f} {miny:.0f} {maxx:.0f} {maxy:.0f}"
        )
        if report.profile:
            line += f", NO-GO {report.share_no_go:.1%} (value {report.max_cost})"
            if report.share_road:
                line += f", roads {report.share_road:.1%}"
            line += f", profile {report.profile}"
        print(line)
    return 0


def _size(resolution_m) -> str:
    """``50`` for square cells, ``10 x 20`` for others."""
    if isinstance(resolution_m, list | tuple):
        return " x ".join(f"{v:g}" for v in resolution_m)
    return f"{resolution_m:g}"
