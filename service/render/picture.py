"""A rendered picture: PNG bytes and the frame they show."""

from __future__ import annotations

import io
from dataclasses import dataclass

from PIL import Image

from service.raster.memory import CostRaster
from service.render.frame import Frame, sample_shades
from service.render.ramp import OUTSIDE_INDEX, PALETTE


@dataclass(frozen=True)
class Picture:
    png: bytes
    frame: Frame
    crs: str


def terrain(raster: CostRaster, frame: Frame) -> Image.Image:
    """The raster on ``frame`` as an RGBA image (transparent outside the raster)."""
    return Image.fromarray(PALETTE[sample_shades(raster, frame)])


def terrain_paletted(raster: CostRaster, frame: Frame) -> Image.Image:
    """The same as a paletted image: a quarter of the memory, a smaller PNG."""
    image = Image.fromarray(sample_shades(raster, frame))  # mode "L"
    image.putpalette(PALETTE[:, :3].tobytes(), rawmode="RGB")
    image.info["transparency"] = OUTSIDE_INDEX
    return image


def encode(image: Image.Image, frame: Frame, raster: CostRaster) -> Picture:
    buffer = io.BytesIO()
    transparency = image.info.get("transparency")
    if image.mode == "P" and transparency is not None:
        image.save(buffer, format="PNG", transparency=transparency)
    else:
        image.save(buffer, format="PNG")
    return Picture(buffer.getvalue(), frame, raster.crs_name)
