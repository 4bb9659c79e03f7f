"""Vector inputs: rasterizing known polygons and lines, road widths, reprojection."""

from __future__ import annotations

import numpy as np
import pytest
import rasterio

from service.build import BuildError, build_layers
from tests.builder.build_helpers import (
    COLS,
    NORTH,
    RES,
    ROWS,
    WEST,
    box,
    row_line,
    to_lonlat,
    write_geojson,
    write_gpkg,
    write_plane_dem,
)

BOUNDS = (WEST, NORTH - ROWS * RES, WEST + COLS * RES, NORTH)


def layers_of(**inputs):
    inputs.setdefault("crs", "EPSG:3006")
    inputs.setdefault("resolution_m", RES)
    inputs.setdefault("bounds", BOUNDS)
    return build_layers(**inputs)


def masks(layers) -> dict[str, np.ndarray]:
    return {f"{c.kind}:{c.name}": layers.mask(c) for c in layers.classes}


def test_polygons_burn_the_cells_whose_centres_they_hold(tmp_path):
    polygons = [box(2, 3, 6, 7), box(10.4, 1.4, 12.6, 2.6)]  # 4x4 cells; 3 centres x 2 centres
    path = write_geojson(tmp_path / "buildings.geojson", polygons)
    layers = layers_of(no_go_paths=(str(path),))
    mask = masks(layers)["area:buildings"]
    assert mask.sum() == 16 + 6
    assert mask[3:7, 2:6].all() and mask[1:3, 10:13].all()
    assert layers.classes[0].source == "buildings.geojson"


def test_class_names_from_stem_or_given(tmp_path):
    a = write_geojson(tmp_path / "Lakes 2024.geojson", [box(0, 0, 1, 1)])
    b = write_gpkg(tmp_path / "marsh.gpkg", [box(1, 0, 3, 1)])
    layers = layers_of(no_go_paths=(str(a), f"wetland={b}"))
    assert {k: int(v.sum()) for k, v in masks(layers).items()} == {
        "area:lakes_2024": 1, "area:wetland": 2}  # fmt: skip


@pytest.mark.parametrize(("width_m", "rows"), [(2.0, 1), (12.0, 1), (25.0, 3), (45.0, 5)])
def test_roads_are_buffered_to_their_width_and_never_vanish(tmp_path, width_m, rows):
    # Centres of neighbouring rows lie 10 m, 20 m away: a road w wide holds those < w/2 away.
    path = write_geojson(tmp_path / "roads.geojson", [row_line(8)], [{"highway": "primary"}])
    layers = layers_of(go_paths=(str(path),), road_widths_m={"primary": width_m})
    mask = masks(layers)["road:primary"]
    assert mask.sum() == rows * COLS
    assert mask[8].all()
    assert layers.classes[0].width_m == width_m


def test_road_classes_take_default_widths_and_the_link_of_their_parent(tmp_path):
    lines = [row_line(2), row_line(10), row_line(16)]
    props = [{"highway": "motorway_link"}, {"highway": "footway"}, {}]
    path = write_gpkg(tmp_path / "roads.gpkg", lines, highway=[p.get("highway") for p in props])
    layers = layers_of(go_paths=(str(path),))
    widths = {c.name: c.width_m for c in layers.classes}
    assert widths == {"motorway_link": 14.0, "footway": 2.0, "road": 5.0}
    counts = {k: int(v.sum()) for k, v in masks(layers).items()}
    assert counts == {"road:motorway_link": 1 * COLS, "road:footway": COLS, "road:road": COLS}


def test_a_diagonal_line_burns_an_unbroken_chain(tmp_path):
    import shapely

    line = shapely.LineString(
        [(WEST + 0.5 * RES, NORTH - 0.5 * RES), (WEST + 19.5 * RES, NORTH - 19.5 * RES)]
    )
    path = write_geojson(tmp_path / "walls.geojson", [line])
    mask = masks(layers_of(no_go_paths=(str(path),)))["area:walls"]
    assert all(mask[i, i] for i in range(ROWS))
    rows, cols = np.nonzero(mask)
    assert set(rows) == set(range(ROWS))


def test_vegetation_density_per_class_densest_wins(tmp_path):
    polygons = [box(0, 0, 10, 10), box(5, 5, 15, 15), box(20, 0, 25, 5), box(25, 10, 30, 20)]
    props = [
        {"landuse": "forest"},
        {"natural": "scrub", "landuse": "forest"},
        {"natural": "heath"},
        {"landuse": "quarry"},
    ]
    path = write_geojson(tmp_path / "veg.geojson", polygons, props)
    layers = layers_of(vegetation_paths=(str(path),), vegetation_density={"heath": 0.25})
    density = layers.forest_pct
    assert density[0, 0] == 80 and density[7, 7] == 80  # forest beats scrub where they overlap
    assert density[12, 12] == 50  # scrub: "natural" is tried before "landuse"
    assert density[2, 22] == 25 and density[15, 27] == 0
    assert (density > 0).sum() == 100 + 100 - 25 + 25
    assert any("quarry" in note for note in layers.notes)


def test_reprojection_round_trip_gives_the_same_cells(tmp_path):
    polygons = [box(2, 3, 6, 7), box(14, 10, 21, 18)]
    line = row_line(12, 3.2, 24.8)  # cells 3..24 of row 12
    native = write_geojson(tmp_path / "native.geojson", polygons + [line])
    lonlat = write_geojson(
        tmp_path / "lonlat.geojson", [to_lonlat(g) for g in polygons + [line]], crs="EPSG:4326"
    )
    a = masks(layers_of(no_go_paths=(f"x={native}",)))["area:x"]
    b = masks(layers_of(no_go_paths=(f"x={lonlat}",)))["area:x"]
    assert a.sum() == 16 + 56 + 22 - 7  # the line crosses the second box in 7 of its cells
    assert np.array_equal(a, b)


def test_dem_reprojection_round_trip(tmp_path):
    """A plane written in lon/lat and read back onto the grid keeps its heights."""
    native = write_plane_dem(tmp_path / "plane.tif", 0.1, -0.05)
    geographic = tmp_path / "plane_4326.tif"
    with rasterio.open(native) as src:
        from affine import Affine
        from rasterio.warp import reproject, transform_bounds

        west, south, east, north = transform_bounds(src.crs, "EPSG:4326", *src.bounds)
        res = 4e-5
        width, height = int((east - west) / res) + 1, int((north - south) / res) + 1
        profile = src.profile | {
            "crs": "EPSG:4326",
            "width": width,
            "height": height,
            "transform": Affine(res, 0, west, 0, -res, north),
        }
        with rasterio.open(geographic, "w", **profile) as dst:
            reproject(rasterio.band(src, 1), rasterio.band(dst, 1), resampling=1)
    back = layers_of(dem_path=geographic).elevation
    expected = layers_of(dem_path=native).elevation
    inner = (slice(2, -2), slice(2, -2))
    np.testing.assert_allclose(back[inner], expected[inner], atol=0.05)


def test_vectors_that_miss_the_grid_are_refused(tmp_path):
    far = write_geojson(tmp_path / "far.geojson", [box(1000, 1000, 1001, 1001)])
    with pytest.raises(BuildError, match="none of its 1 features lies on the grid") as caught:
        layers_of(no_go_paths=(str(far),))
    assert str(far) in str(caught.value)


def test_vectors_alone_take_the_union_of_their_extents(tmp_path):
    a = write_geojson(tmp_path / "a.geojson", [box(0, 0, 2, 2)])
    b = write_geojson(tmp_path / "b.geojson", [row_line(5, 1, 4)], [{"highway": "service"}])
    layers = build_layers(
        no_go_paths=(str(a),), go_paths=(str(b),), crs="EPSG:3006", resolution_m=RES
    )
    assert layers.grid.bounds == (WEST, NORTH - 6 * RES, WEST + 4 * RES, NORTH)
