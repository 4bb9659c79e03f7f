"""``preview.png``: a cost raster (or a bbox of it) with the colour ramp, and its ETag."""

from __future__ import annotations

import contextlib
import hashlib
import threading
import weakref

from PIL import Image

from service.raster.memory import CostRaster
from service.render import draw
from service.render.frame import Frame, check_bbox, fit_frame, parse_bbox
from service.render.picture import Picture, encode, terrain, terrain_paletted

#: Longer side of a preview when no width is asked for.
DEFAULT_LONG_SIDE_PX = 1024
#: Bump when the pictures change for the same input, so caches let go of old ones.
RENDER_VERSION = "1"

_fingerprints: weakref.WeakKeyDictionary[CostRaster, str] = weakref.WeakKeyDictionary()
_lock = threading.Lock()


def plan(raster: CostRaster, width: int | None = None, bbox: str | None = None) -> Frame:
    """The frame a preview request shows (raises ``InvalidInput``, ``PointOutsideRaster``)."""
    if bbox is None:
        box = raster.bounds
    else:
        box = parse_bbox(bbox)
        check_bbox(raster, box)
    return fit_frame(box, width, DEFAULT_LONG_SIDE_PX)


def fingerprint(raster: CostRaster) -> str:
    """A digest of everything a picture of ``raster`` depends on (computed once)."""
    known = None
    with _lock, contextlib.suppress(TypeError):
        known = _fingerprints.get(raster)
    if known is not None:
        return known
    digest = hashlib.blake2b(digest_size=16)
    digest.update(
        repr(
            (
                raster.name,
                raster.values.shape,
                str(raster.values.dtype),
                tuple(raster.transform),
                raster.crs.to_wkt(),
                raster.max_cost,
                raster.nodata,
            )
        ).encode()
    )
    digest.update(raster.values.tobytes())
    value = digest.hexdigest()
    with _lock, contextlib.suppress(TypeError):  # a raster type without weakrefs: no cache
        _fingerprints[raster] = value
    return value


def etag(raster: CostRaster, frame: Frame, legend: bool) -> str:
    """A strong ETag: raster identity + renderer version + what was asked."""
    key = (
        f"{fingerprint(raster)}|{RENDER_VERSION}|{frame.bbox!r}|{frame.width}x"
        f"{frame.height}|{legend}"
    )
    return '"' + hashlib.blake2b(key.encode(), digest_size=16).hexdigest() + '"'


def etag_matches(if_none_match: str | None, current: str) -> bool:
    """Does an ``If-None-Match`` header name ``current`` (weak comparison, RFC 9110)?"""
    if not if_none_match:
        return False
    for tag in if_none_match.split(","):
        tag = tag.strip()
        if tag == "*" or tag.removeprefix("W/") == current:
            return True
    return False


def render(raster: CostRaster, frame: Frame, legend: bool = True) -> Picture:
    """The PNG of ``frame``, with the colour ramp's legend if asked and there is room."""
    if not legend:
        return encode(terrain_paletted(raster, frame), frame, raster)
    base = terrain(raster, frame)
    overlay = Image.new("RGBA", base.size, (0, 0, 0, 0))
    draw.legend(overlay, draw.terrain_entries())
    return encode(Image.alpha_composite(base, overlay), frame, raster)
