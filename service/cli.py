"""``costrasterkit serve | build | info``."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from service import __version__
from service.errors import RasterLoadError


def _settings(args: argparse.Namespace):
    from service.config import Settings

    given = {
        k: v
        for k, v in (
            ("rasters", args.rasters),
            ("profiles", args.profiles),
            ("host", args.host),
            ("port", args.port),
            ("workers", args.workers),
        )
        if v is not None
    }
    return Settings(**given)


def serve(args: argparse.Namespace) -> int:
    """Load every raster first (a bad file stops here, named), then serve."""
    import uvicorn

    from service.api.app import create_app
    from service.api.state import read_rasters

    settings = _settings(args)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    access = logging.getLogger("costrasterkit.access")
    access.propagate = False  # one bare JSON object per line
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(message)s"))
    access.addHandler(handler)
    for note in settings.deprecations():
        logging.getLogger("costrasterkit").warning("deprecated setting: %s", note)
    try:
        registry = read_rasters(settings)
    except RasterLoadError as exc:
        print(f"costrasterkit serve: error: {exc.detail}", file=sys.stderr)
        return 2
    for raster in registry:
        meta = raster.metadata()
        print(
            f"loaded {meta['name']}: {meta['width']}x{meta['height']} cells, "
            f"{meta['crs']}, {meta['no_go_share']:.1%} NO-GO",
            file=sys.stderr,
        )
    for name, reason in registry.problems.items():
        print(f"skipped {name}: {reason}", file=sys.stderr)
    _warn_if_exposed(settings)
    if settings.workers > 1:
        from service.api.prefork import serve_workers

        return serve_workers(settings, registry)
    app = create_app(settings, registry=registry)
    uvicorn.run(
        app,
        host=settings.host,
        port=settings.port,
        log_level="info",
        access_log=not settings.access_log,  # ours is structured; not both
        timeout_graceful_shutdown=settings.graceful_shutdown_s,
    )
    return 0


def _warn_if_exposed(settings) -> None:
    """A bind beyond loopback without a token lets anyone on the network in: say so loudly."""
    import ipaddress

    host = settings.host.strip("[]")
    try:
        loopback = host == "localhost" or ipaddress.ip_address(host).is_loopback
    except ValueError:
        loopback = False
    if not loopback and settings.token is None:
        logging.getLogger("costrasterkit").warning(
            "!!! binding to %s WITHOUT a token: anyone who can reach port %d can use this "
            "service. Set COSTRASTERKIT_TOKEN (and keep it secret), or bind to 127.0.0.1. !!!",
            settings.host,
            settings.port,
        )


def info(args: argparse.Namespace) -> int:
    """Print the metadata of a raster file, or of every raster in a folder, as JSON."""
    from dataclasses import replace

    from service.config import Settings
    from service.raster.files import open_raster, with_elevation
    from service.raster.registry import STACK_SUFFIX, Registry

    load = Settings().load_options()
    path = Path(args.path)
    try:
        if path.is_dir() and path.suffix == STACK_SUFFIX:
            from service.raster.stacks import compose_stack, load_profiles

            profiles = load_profiles(args.profiles or path.parent / "profiles")
            rasters: list = list(compose_stack(path, profiles).values())
        elif path.is_dir():
            rasters = list(Registry.from_folder(path, replace(load, profiles=args.profiles)))
        else:
            rasters = [with_elevation(open_raster(path, lazy_min_cells=load.lazy_min_cells), path)]
    except RasterLoadError as exc:
        print(f"costrasterkit info: error: {exc.detail}", file=sys.stderr)
        return 2
    print(json.dumps([r.metadata() for r in rasters], indent=2))
    return 0


def build(args: argparse.Namespace) -> int:
    from service.build import run_build

    return run_build(args)


def parser(with_build: bool = True) -> argparse.ArgumentParser:
    """The command line; ``with_build=False`` leaves the builder (and its GIS imports) out
    of ``serve`` and ``info``, listing ``build`` only by name."""
    p = argparse.ArgumentParser(prog="costrasterkit", description=__doc__)
    p.add_argument("--version", action="version", version=f"costrasterkit {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("serve", help="serve the rasters of a folder over HTTP")
    s.add_argument(
        "--rasters",
        type=Path,
        help="folder of *.tif and *.layers stacks, or s3://bucket/prefix of *.tif "
        "(env COSTRASTERKIT_RASTERS; AWS_* variables configure S3)",
    )
    s.add_argument(
        "--profiles",
        type=Path,
        help="unit-class profiles for the stacks "
        "(default: RASTERS/profiles; env COSTRASTERKIT_PROFILES)",
    )
    s.add_argument("--host", help="bind address, default 127.0.0.1 (COSTRASTERKIT_HOST)")
    s.add_argument("--port", type=int, help="port, default 8000 (COSTRASTERKIT_PORT)")
    s.add_argument(
        "--workers",
        type=int,
        help="worker processes on the one port, forked after loading so they share the "
        "rasters; default 1 (COSTRASTERKIT_WORKERS)",
    )
    s.set_defaults(func=serve)

    b = sub.add_parser(
        "build", help="build cost rasters or a layer stack from a DEM, forest and map vectors"
    )
    if with_build:
        from service.build import add_build_arguments

        add_build_arguments(b)
    b.set_defaults(func=build)

    i = sub.add_parser("info", help="print raster metadata as JSON")
    i.add_argument("path", help="a cost raster GeoTIFF, an AREA.layers stack, or a folder")
    i.add_argument("--profiles", type=Path, help="profiles for stacks (default: beside them)")
    i.set_defaults(func=info)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = parser(with_build=not argv or argv[0] in ("build", "-h", "--help")).parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
