"""Overlays drawn with Pillow's ImageDraw: legend, markers, scale bar, caption.

Text uses Pillow's bundled default font (``ImageFont.load_default``): no system fonts.
Draw on a transparent RGBA overlay and ``Image.alpha_composite`` it onto the picture, so
the half-opaque boxes blend rather than punch holes.
"""

from __future__ import annotations

import math
from functools import lru_cache

from PIL import Image, ImageDraw, ImageFont

from service.render.ramp import GO_RGB, NO_GO_RGB, shade_rgb

ROUTE_RGB = (214, 0, 122)
START_RGB = (26, 152, 80)
DESTINATION_RGB = (215, 25, 28)
WAYPOINT_RGB = (255, 255, 255)
INK = (20, 20, 20)
PAPER = (255, 255, 255, 215)
PAD = 8


@lru_cache(maxsize=4)
def font(size: int = 12) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    return ImageFont.load_default(size=size)


def text_size(draw: ImageDraw.ImageDraw, text: str, size: int = 12) -> tuple[int, int]:
    left, top, right, bottom = draw.textbbox((0, 0), text, font=font(size))
    return int(math.ceil(right - left)), int(math.ceil(bottom - top))


LegendRow = tuple[str, object, str]  # (swatch kind, colour, label)


def terrain_entries() -> list[LegendRow]:
    """Legend rows of the colour ramp."""
    return [
        ("box", GO_RGB, "GO (r = 0)"),
        ("ramp", None, "Maybe-GO, 0 < r < 1"),
        ("box", NO_GO_RGB, "NO-GO"),
    ]


def route_entries(with_waypoints: bool) -> list[LegendRow]:
    """Legend rows of a route picture."""
    rows: list[LegendRow] = [
        ("line", ROUTE_RGB, "least-cost route"),
        ("dot", START_RGB, "start"),
        ("square", DESTINATION_RGB, "destination"),
    ]
    if with_waypoints:
        rows.append(("ring", WAYPOINT_RGB, "way point"))
    return rows


_SWATCH_W, _ROW_H = 28, 16


def _swatch(draw: ImageDraw.ImageDraw, kind: str, colour, x: int, y: int) -> None:
    box = (x, y + 3, x + _SWATCH_W, y + _ROW_H - 3)
    cx, cy = x + _SWATCH_W // 2, y + _ROW_H // 2
    if kind == "box":
        draw.rectangle(box, fill=colour, outline=INK)
    elif kind == "ramp":
        for i in range(_SWATCH_W):
            r = ((i + 0.5) / _SWATCH_W) ** 2  # even steps of the ramp, which runs on sqrt(r)
            draw.line((x + i, box[1], x + i, box[3]), fill=shade_rgb(r))
        draw.rectangle(box, outline=INK)
    elif kind == "line":
        draw.line((x, cy, x + _SWATCH_W, cy), fill=(255, 255, 255), width=6)
        draw.line((x, cy, x + _SWATCH_W, cy), fill=colour, width=3)
    elif kind == "dot":
        start_marker(draw, cx, cy, 5)
    elif kind == "square":
        destination_marker(draw, cx, cy, 5)
    else:
        waypoint_marker(draw, cx, cy, 4)


def legend(image: Image.Image, entries: list[LegendRow]) -> None:
    """A boxed legend in the bottom-left corner, if the picture has room for it."""
    draw = ImageDraw.Draw(image)
    text_w = max(text_size(draw, label)[0] for _, _, label in entries)
    width = PAD + _SWATCH_W + 6 + text_w + PAD
    height = PAD + _ROW_H * len(entries) + PAD - 4
    if image.width < width + 2 * PAD or image.height < height + 2 * PAD:
        return
    left, top = PAD, image.height - PAD - height
    draw.rounded_rectangle(
        (left, top, left + width, top + height), radius=4, fill=PAPER, outline=INK
    )
    for i, (kind, colour, label) in enumerate(entries):
        y = top + PAD - 2 + i * _ROW_H
        _swatch(draw, kind, colour, left + PAD, y)
        draw.text(
            (left + PAD + _SWATCH_W + 6, y + _ROW_H // 2), label, fill=INK, font=font(), anchor="lm"
        )


def start_marker(draw: ImageDraw.ImageDraw, x: float, y: float, radius: float) -> None:
    draw.ellipse(
        (x - radius, y - radius, x + radius, y + radius),
        fill=START_RGB,
        outline=(255, 255, 255),
        width=2,
    )


def destination_marker(draw: ImageDraw.ImageDraw, x: float, y: float, half: float) -> None:
    draw.rectangle(
        (x - half, y - half, x + half, y + half),
        fill=DESTINATION_RGB,
        outline=(255, 255, 255),
        width=2,
    )


def waypoint_marker(draw: ImageDraw.ImageDraw, x: float, y: float, radius: float) -> None:
    draw.ellipse(
        (x - radius, y - radius, x + radius, y + radius), fill=WAYPOINT_RGB, outline=INK, width=2
    )


def scale_length_m(metres_per_px: float, target_px: float = 120) -> float:
    """The longest round length (1, 2 or 5 x 10^k m) that fits in ``target_px`` pixels.

    Examples
    --------
    >>> scale_length_m(50.0), scale_length_m(8.0), scale_length_m(0.3)
    (5000.0, 500.0, 20.0)
    """
    want = metres_per_px * target_px
    power = 10.0 ** math.floor(math.log10(want))
    return max(step * power for step in (1.0, 2.0, 5.0) if step * power <= want)


def format_length(metres: float) -> str:
    """``1500 -> '1.5 km'``, ``200 -> '200 m'``."""
    if metres >= 1000:
        return f"{metres / 1000:g} km"
    return f"{metres:g} m"


def format_duration(seconds: float) -> str:
    """``3086.7 -> '51 min 27 s'``, ``42 -> '42 s'``, ``7300 -> '2 h 1 min'``.

    The map page (``static/js/format.js``) writes durations the same way.
    """
    whole = math.floor(seconds + 0.5)  # half up, as JavaScript's Math.round
    hours, rest = divmod(whole, 3600)
    minutes, secs = divmod(rest, 60)
    if hours:
        return f"{hours} h {minutes} min"
    if minutes:
        return f"{minutes} min {secs} s"
    return f"{secs} s"


def scale_bar(image: Image.Image, metres_per_px: float) -> None:
    """A scale bar in the bottom-right corner."""
    draw = ImageDraw.Draw(image)
    metres = scale_length_m(metres_per_px)
    bar_px = int(round(metres / metres_per_px))
    label = format_length(metres)
    label_w, label_h = text_size(draw, label)
    right, bottom = image.width - PAD, image.height - PAD
    left = right - max(bar_px, label_w) - 2 * PAD
    top = bottom - label_h - 20
    if left < PAD or top < PAD:
        return
    draw.rounded_rectangle((left, top, right, bottom), radius=4, fill=PAPER, outline=INK)
    x0, x1, y = right - PAD - bar_px, right - PAD, bottom - 7
    draw.rectangle((x0, y - 4, x1, y), fill=INK)
    draw.rectangle((x0 + bar_px // 2, y - 4, x1, y), fill=(255, 255, 255), outline=INK)
    draw.text(((x0 + x1) / 2, y - 7), label, fill=INK, font=font(), anchor="md")


def caption(image: Image.Image, lines: list[str]) -> None:
    """Text lines in a box in the top-left corner."""
    draw = ImageDraw.Draw(image)
    sizes = [text_size(draw, line) for line in lines]
    width = max(w for w, _ in sizes) + 2 * PAD
    height = sum(16 for _ in lines) + 2 * PAD - 4
    draw.rounded_rectangle((PAD, PAD, PAD + width, PAD + height), radius=4, fill=PAPER, outline=INK)
    for i, line in enumerate(lines):
        draw.text((2 * PAD, 2 * PAD + i * 16 - 2), line, fill=INK, font=font())
