"""Pictures without HTTP: the worst-cell sampling (against its per-pixel reference),
frames, the colour ramp, overlays."""

from __future__ import annotations

import io

import numpy as np
import pytest
from affine import Affine
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image
from rasterio.crs import CRS

from service.errors import InvalidInput, PointOutsideRaster
from service.ops.options import Limits, RouteOptions
from service.raster.files import load_raster
from service.raster.memory import CostRaster
from service.render import draw, preview, ramp
from service.render.frame import MAX_SIDE_PX, Frame, fit_frame, parse_bbox, sample_shades
from service.render.reference import reference_shades
from service.render.route import route_bbox, route_png
from tests.conftest import DEFAULT_RASTERS, ORIGIN, corridor

SWEREF = CRS.from_epsg(3006)


def raster_of(values, res=(10.0, 10.0), name="t", max_cost=90, nodata=None) -> CostRaster:
    transform = Affine(res[0], 0, ORIGIN[0], 0, -res[1], ORIGIN[1])
    return CostRaster(
        name=name,
        values=np.asarray(values),
        transform=transform,
        crs=SWEREF,
        max_cost=max_cost,
        nodata=nodata,
    )


def colours_of(image: Image.Image) -> set[tuple[int, ...]]:
    pixels = np.asarray(image)
    return {tuple(int(v) for v in p) for p in pixels.reshape(-1, pixels.shape[-1])}


def test_native_size_is_the_shade_of_each_cell():
    raster = raster_of(corridor())
    frame = fit_frame(raster.bounds, 12, 1024)
    assert (frame.width, frame.height) == (12, 10)
    shades = sample_shades(raster, frame)
    assert shades.tolist() == ramp.shade_of(raster.values, raster.no_go, 90).tolist()
    assert shades[5, 8] == 0 and shades[0, 8] == ramp.NO_GO_INDEX  # the gap, the wall


def test_scaling_down_keeps_a_one_cell_wall():
    values = np.zeros((100, 100), dtype=np.uint8)
    values[:, 37] = 90  # one cell wide, far from any pixel edge of a 7-pixel picture
    raster = raster_of(values)
    shades = sample_shades(raster, fit_frame(raster.bounds, 7, 1024))
    no_go_columns = np.flatnonzero((shades == ramp.NO_GO_INDEX).all(axis=0))
    assert no_go_columns.tolist() == [2]
    assert (np.delete(shades, 2, axis=1) == 0).all()


def test_scaling_up_repeats_cells_and_outside_is_transparent():
    raster = raster_of(np.array([[0, 45], [89, 90]], dtype=np.uint8))
    minx, miny, maxx, maxy = raster.bounds
    frame = Frame((minx - 10, miny, maxx, maxy), 12, 8)  # one cell's width to the west
    shades = sample_shades(raster, frame)
    assert (shades[:, :4] == ramp.OUTSIDE_INDEX).all()
    expected = np.repeat(np.repeat(ramp.shade_of(raster.values, raster.no_go, 90), 4, 0), 4, 1)
    assert shades[:, 4:].tolist() == expected.tolist()


def test_nodata_below_max_cost_is_no_go_in_a_block():
    values = np.full((4, 4), 30, dtype=np.uint8)
    values[1, 1] = 0
    raster = raster_of(values, nodata=0)
    shades = sample_shades(raster, fit_frame(raster.bounds, 2, 1024))
    assert (
        shades[0, 0] == ramp.NO_GO_INDEX
        and shades[1, 1] == ramp.shade_of(np.array([30]), np.array([False]), 90)[0]
    )


@st.composite
def frames(draw_):
    rows, cols = draw_(st.integers(1, 30)), draw_(st.integers(1, 30))
    values = np.array(
        draw_(st.lists(st.integers(0, 95), min_size=rows * cols, max_size=rows * cols)),
        dtype=np.uint8,
    ).reshape(rows, cols)
    raster = raster_of(values, res=(draw_(st.sampled_from([1.0, 10.0, 25.0])), 10.0))
    minx, miny, maxx, maxy = raster.bounds
    span_x, span_y = maxx - minx, maxy - miny
    x0 = minx + span_x * draw_(st.floats(-0.5, 0.9))
    y0 = miny + span_y * draw_(st.floats(-0.5, 0.9))
    box = (
        x0,
        y0,
        x0 + span_x * draw_(st.floats(0.05, 1.6)),
        y0 + span_y * draw_(st.floats(0.05, 1.6)),
    )
    return raster, Frame(box, draw_(st.integers(1, 50)), draw_(st.integers(1, 50)))


@settings(max_examples=250, deadline=None)
@given(frames())
def test_sampling_equals_the_per_pixel_reference(case):
    raster, frame = case
    assert sample_shades(raster, frame).tolist() == reference_shades(raster, frame).tolist()


@settings(max_examples=200, deadline=None)
@given(st.integers(2, 60), st.integers(2, 60), st.data())
def test_no_go_never_vanishes_when_scaling_down(rows, cols, data):
    values = np.zeros((rows, cols), dtype=np.uint8)
    values[data.draw(st.integers(0, rows - 1)), data.draw(st.integers(0, cols - 1))] = 90
    raster = raster_of(values)
    width = data.draw(st.integers(1, cols))
    frame = Frame(raster.bounds, width, max(1, round(width * rows / cols)))
    if frame.height > rows:
        return
    assert (sample_shades(raster, frame) == ramp.NO_GO_INDEX).sum() >= 1


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("1,2,3", "four finite numbers"),
        ("1,2,3,x", "four finite numbers"),
        ("1,2,3,nan", "four finite numbers"),
        ("1,2,3,inf", "four finite numbers"),
        ("3,2,1,4", "minx < maxx"),
        ("1,4,3,4", "miny < maxy"),
        ("-1e308,0,1e308,1", "must be finite"),
    ],
)
def test_bad_bbox_text(text, message):
    with pytest.raises(InvalidInput, match=message):
        parse_bbox(text)


def _near(lo: float, hi: float):
    return st.one_of(st.floats(), st.floats(lo, hi))


@settings(max_examples=300, deadline=None)
@given(
    _near(599_900, 600_200),
    _near(6_699_850, 6_700_050),
    _near(0, 500),
    _near(0, 500),
    st.one_of(st.none(), st.integers(-5, 5000)),
)
def test_any_bbox_and_width_give_a_picture_or_a_domain_error(x, y, w, h, width):
    raster = raster_of(corridor())
    try:
        frame = preview.plan(raster, width, f"{x!r},{y!r},{x + w!r},{y + h!r}")
    except (InvalidInput, PointOutsideRaster):
        return
    shades = sample_shades(raster, frame)
    assert shades.shape == (frame.height, frame.width)
    assert 1 <= frame.width <= MAX_SIDE_PX and 1 <= frame.height <= MAX_SIDE_PX
    # where the raster covers a whole pixel or more in both directions, it shows
    (minx, miny, maxx, maxy), (rminx, rminy, rmaxx, rmaxy) = frame.bbox, raster.bounds
    overlap_px_x = (min(maxx, rmaxx) - max(minx, rminx)) / (maxx - minx) * frame.width
    overlap_px_y = (min(maxy, rmaxy) - max(miny, rminy)) / (maxy - miny) * frame.height
    if overlap_px_x >= 1 and overlap_px_y >= 1:
        assert (shades != ramp.OUTSIDE_INDEX).any()


def test_frame_limits():
    assert fit_frame((0, 0, 100, 50), None, 1024) == Frame((0.0, 0.0, 100.0, 50.0), 1024, 512)
    assert fit_frame((0, 0, 50, 100), None, 1024) == Frame((0.0, 0.0, 50.0, 100.0), 512, 1024)
    with pytest.raises(InvalidInput, match="ask for width <= 2048"):
        fit_frame((0, 0, 50, 100), MAX_SIDE_PX, 1024)
    with pytest.raises(InvalidInput, match="must be 1..4096"):
        fit_frame((0, 0, 100, 100), MAX_SIDE_PX + 1, 1024)
    with pytest.raises(InvalidInput, match="5000 px high.*no width fits"):
        fit_frame((0, 0, 1, 5000), 1, 1024)
    with pytest.raises(InvalidInput, match="inf px high"):
        fit_frame((0, 0, 1e-300, 1e300), 10, 1024)
    assert fit_frame((0, 0, 1e-300, 1e300), None, 1024).width == 1


def test_plan_refuses_a_bbox_far_larger_than_the_raster():
    raster = raster_of(corridor())  # 120 m x 100 m
    minx, miny, _, _ = raster.bounds
    assert preview.plan(raster, None, f"{minx},{miny},{minx + 120_000},{miny + 1}")
    with pytest.raises(InvalidInput, match="more than 1000 times raster 't'"):
        preview.plan(raster, None, f"{minx},{miny},{minx + 120_001},{miny + 1}")


def test_plan_refuses_a_bbox_beside_the_raster():
    raster = raster_of(corridor())
    minx, miny, maxx, maxy = raster.bounds
    with pytest.raises(PointOutsideRaster, match="does not intersect raster 't' bounds"):
        preview.plan(raster, None, f"{maxx},{miny},{maxx + 100},{maxy}")  # touching is not enough


def test_ramp_orders_shades_and_keeps_no_go_apart():
    rgb = ramp.PALETTE[: ramp.LEVELS, :3].astype(float)
    assert tuple(rgb[0]) == ramp.GO_RGB
    # darker as resistance grows (but for rounding), and NO-GO is no shade of the ramp
    luma = rgb @ [0.299, 0.587, 0.114]
    assert (np.diff(luma) <= 1.0).all() and luma[0] - luma[-1] > 150
    assert not (rgb == np.array(ramp.NO_GO_RGB)).all(axis=1).any()
    assert ramp.PALETTE[ramp.OUTSIDE_INDEX, 3] == 0


def test_etag_follows_raster_content_and_request():
    a = raster_of(corridor())
    b = raster_of(corridor())
    changed = corridor()
    changed[0, 0] = 0
    c = raster_of(changed)
    frame = preview.plan(a)
    assert preview.etag(a, frame, True) == preview.etag(b, frame, True)
    assert preview.etag(a, frame, True) != preview.etag(c, frame, True)
    assert preview.etag(a, frame, True) != preview.etag(a, frame, False)
    assert preview.etag(a, frame, True) != preview.etag(a, preview.plan(a, 50), True)


@pytest.mark.parametrize(
    ("header", "matches"),
    [
        (None, False),
        ("", False),
        ('"abc"', True),
        ('W/"abc"', True),
        ('"x", "abc"', True),
        ("*", True),
        ('"abcd"', False),
        ("abc", False),
    ],
)
def test_if_none_match(header, matches):
    assert preview.etag_matches(header, '"abc"') is matches


def test_legend_only_where_it_fits():
    raster = raster_of(np.zeros((4, 4), dtype=np.uint8))
    small = Image.open(io.BytesIO(preview.render(raster, preview.plan(raster, 40)).png))
    assert colours_of(small.convert("RGBA")) == {(*ramp.GO_RGB, 255)}
    big = Image.open(io.BytesIO(preview.render(raster, preview.plan(raster, 400)).png))
    assert (*draw.INK, 255) in colours_of(big.convert("RGBA"))


def test_route_bbox_has_margin_and_stays_on_the_raster():
    raster = load_raster(DEFAULT_RASTERS / "goteborg.tif")
    xy = np.array([[314575.0, 6405775.0], [319575.0, 6395775.0]])
    minx, miny, maxx, maxy = route_bbox(raster, xy)
    assert minx < 314575 - 25 * 50 and maxx > 319575 + 25 * 50
    assert (maxy - miny) / (maxx - minx) <= 2.0 + 1e-9
    edge = route_bbox(raster, np.array([[raster.bounds[0] + 25, raster.bounds[1] + 25]]))
    assert edge[:2] == raster.bounds[:2]


def test_route_picture_draws_path_markers_and_scale_bar():
    raster = load_raster(DEFAULT_RASTERS / "goteborg.tif")
    picture = route_png(
        raster,
        [314575, 6405775],
        [319575, 6395775],
        RouteOptions(),
        Limits(),
        max_speed_mps=4,
        epsilon_m=50,
    )
    image = Image.open(io.BytesIO(picture.png)).convert("RGB")
    assert max(image.size) == 1024 and picture.crs == "EPSG:3006"
    colours = colours_of(image)
    for colour in (draw.ROUTE_RGB, draw.START_RGB, draw.DESTINATION_RGB, draw.INK):
        assert colour in colours
    sx, sy = picture.frame.to_pixels(np.array([[314575.0, 6405775.0]]))[0]
    assert image.getpixel((int(sx), int(sy))) == draw.START_RGB


@pytest.mark.parametrize(
    ("m_per_px", "metres", "label"),
    [
        (50.0, 5000.0, "5 km"),
        (7.0, 500.0, "500 m"),
        (1.0, 100.0, "100 m"),
        (16.0, 1000.0, "1 km"),
    ],
)
def test_scale_bar_lengths(m_per_px, metres, label):
    assert draw.scale_length_m(m_per_px) == metres
    assert draw.format_length(metres) == label
