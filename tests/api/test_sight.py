"""Elevation beside cost rasters, viewsheds, concealed routes and slope_distance, through
uvicorn and the registry."""

from __future__ import annotations

import math

import calls as concealed
import numpy as np
import pytest
import rasterio
from rasterio.io import MemoryFile

from service.engine.reference import reference_least_cost, reference_least_cost_3d
from service.errors import RasterLoadError, RequestTooLarge
from service.raster.memory import CostRaster
from service.raster.registry import LoadOptions, Registry
from tests.conftest import REPO, corridor, corridor_heights, write_raster

#: A 2 m eye at col 4, row 0 of the corridor: the 6 m ridge of row 3 hides rows 4..9
#: west of the wall (with a 2 m target).
OBSERVER = {"point": [4, 0], "eye_height_m": 2, "target_height_m": 2, "range_m": 1000}


def slowness() -> np.ndarray:
    values = corridor().astype(np.float64)
    return np.where(values >= 90, np.inf, 1.0 / (1.0 - np.minimum(values, 89) / 90.0))


def mask_of(tiff: bytes) -> tuple[np.ndarray, rasterio.Affine]:
    with MemoryFile(tiff) as memory, memory.open() as src:
        return src.read(1), src.transform


def test_rasters_say_whether_they_have_elevation(api):
    assert api.get("/rasters/corridor").json()["has_elevation"] is True
    assert api.get("/rasters/walled").json()["has_elevation"] is False


def test_viewshed_summary_and_geotiff_agree(api):
    answer = api.post("/rasters/corridor/viewshed", json={"observers": [OBSERVER], "crs": "pixel"})
    assert answer.status_code == 200, answer.text
    body = answer.json()
    # Rows 0..3 (ridge included) and the three cells east of the ridge's end seen past it.
    assert body["visible_cells"] == 4 * 12 + 3
    assert body["visible_area_m2"] == body["visible_cells"] * 100.0
    assert body["observers"][0]["ground_m"] == 0.0 and body["earth_curvature"] is False
    tiff = api.post(
        "/rasters/corridor/viewshed",
        json={"observers": [OBSERVER], "crs": "pixel", "format": "geotiff"},
    )
    assert tiff.status_code == 200 and tiff.headers["content-type"] == "image/tiff"
    mask, transform = mask_of(tiff.content)
    assert mask.shape == (10, 12) and int(mask.sum()) == body["visible_cells"]
    assert mask[:4].all() and not mask[6:].any()
    assert transform.c == 600000.0 and transform.f == 6700000.0
    got = api.get(
        "/rasters/corridor/viewshed.tif",
        params={"observer": "4,0", "crs": "pixel", "range_m": 1000},
    )
    assert got.status_code == 200, got.text
    assert np.array_equal(mask_of(got.content)[0], mask)


def test_a_short_range_crops_the_geotiff_window(api):
    small = {**OBSERVER, "range_m": 20}
    tiff = api.post(
        "/rasters/corridor/viewshed",
        json={"observers": [small], "crs": "pixel", "format": "geotiff"},
    )
    mask, transform = mask_of(tiff.content)
    assert mask.shape == (3, 5)  # rows 0..2, cols 2..6
    assert transform.c == 600020.0
    assert int(mask.sum()) == 5 + 3 + 1  # centres at most 20 m away


def test_concealed_route_hides_behind_the_ridge_and_reports_real_costs(api):
    body = {
        "start": [0, 1],
        "destination": [7, 1],
        "crs": "pixel",
        "observers": [OBSERVER],
        "max_speed_mps": 4,
    }
    answer = api.post("/rasters/corridor/route/concealed", json=body)
    assert answer.status_code == 200, answer.text
    route = answer.json()
    seen = (
        mask_of(
            api.post(
                "/rasters/corridor/viewshed",
                json={"observers": [OBSERVER], "crs": "pixel", "format": "geotiff"},
            ).content
        )[0]
        == 1
    )
    weighted = np.where(seen, slowness() * 6.0, slowness())
    assert route["weighted_cost_m"] == pytest.approx(
        reference_least_cost(weighted, (1, 0), (1, 7), (10.0, 10.0)), rel=1e-12
    )
    cells = [
        (round((6700000 - y) / 10 - 0.5), round((x - 600000) / 10 - 0.5)) for x, y in route["path"]
    ]
    s = slowness()
    steps = list(zip(cells[:-1], cells[1:]))
    real = sum(10 * math.hypot(a[0] - b[0], a[1] - b[1]) * (s[a] + s[b]) / 2 for a, b in steps)
    exposed = sum(
        10 * math.hypot(a[0] - b[0], a[1] - b[1]) * (s[a] * seen[a] + s[b] * seen[b]) / 2
        for a, b in steps
    )
    assert route["cost_m"] == pytest.approx(real, rel=1e-12)
    assert route["exposed_cost_m"] == pytest.approx(exposed, rel=1e-12)
    assert route["weighted_cost_m"] == pytest.approx(real + 5 * exposed, rel=1e-12)
    assert route["exposed_time_s"] == pytest.approx(exposed / 4)
    assert route["exposed_share"] == pytest.approx(exposed / real)
    assert max(r for r, _ in cells) >= 4  # it dipped behind the ridge
    plain = api.post("/rasters/corridor/route/concealed", json={**body, "exposure_weight": 0})
    assert plain.json()["cost_m"] == pytest.approx(210.0)
    assert plain.json()["exposed_share"] == pytest.approx(1.0)
    assert route["exposed_share"] < 1.0 and route["cost_m"] > 210.0
    feature = api.post("/rasters/corridor/route/concealed", json={**body, "format": "geojson"})
    assert feature.json()["type"] == "Feature"
    assert feature.json()["properties"]["exposed_cost_m"] == pytest.approx(exposed)


def test_slope_distance_matches_the_3d_reference(api):
    body = {"start": [0, 0], "destination": [7, 9], "crs": "pixel", "slope_distance": True}
    route = api.post("/rasters/corridor/route", json=body).json()
    want = reference_least_cost_3d(slowness(), corridor_heights(), (0, 0), (9, 7), (10.0, 10.0))
    assert route["slope_distance"] is True
    assert route["cost_m"] == pytest.approx(want, rel=1e-12)
    flat = api.post("/rasters/corridor/route", json={**body, "slope_distance": False}).json()
    assert flat["cost_m"] < route["cost_m"]
    ways = api.get(
        "/rasters/corridor/waypoints",
        params={"start": "0,0", "destination": "7,9", "crs": "pixel", "slope_distance": "true"},
    )
    assert ways.json()["cost_m"] == pytest.approx(want, rel=1e-12)
    step = api.post(
        "/rasters/corridor/resistance", json={**body, "time_step_s": 1e5, "max_speed_mps": 4}
    ).json()
    assert step["reached_destination"] and step["slope_distance"] is True
    assert step["time_s"] == pytest.approx(want / 4, rel=1e-12)


def test_batch_items_take_slope_distance(api):
    item = {
        "start": [0, 0],
        "destination": [7, 9],
        "crs": "pixel",
        "time_step_s": 1e5,
        "max_speed_mps": 4,
    }
    answer = api.post(
        "/rasters/corridor/resistance/batch",
        json={"queries": [item, {**item, "slope_distance": True}]},
    )
    assert answer.status_code == 200, answer.text
    flat, steep = answer.json()["results"]
    assert steep["slope_distance"] is True and steep["time_s"] > flat["time_s"]
    walled = api.post(
        "/rasters/walled/resistance/batch",
        json={"queries": [{**item, "destination": [2, 2], "slope_distance": True}]},
    ).json()["results"][0]
    assert walled == {"ok": False, "code": "no_elevation", "detail": walled["detail"]}


@pytest.mark.parametrize(
    "path, extra",
    [
        ("route", {"slope_distance": True}),
        ("waypoints", {"slope_distance": True}),
        ("resistance", {"slope_distance": True, "time_step_s": 60, "max_speed_mps": 4}),
        ("route/concealed", {"observers": [OBSERVER]}),
    ],
)
def test_no_elevation_is_refused_with_its_code(api, path, extra):
    answer = api.post(
        f"/rasters/walled/{path}",
        json={"start": [0, 0], "destination": [2, 2], "crs": "pixel", **extra},
    )
    assert answer.status_code == 422, answer.text
    assert answer.json()["code"] == "no_elevation"
    assert "walled.elevation.tif" in answer.json()["detail"]
    viewshed = api.post("/rasters/walled/viewshed", json={"observers": [OBSERVER], "crs": "pixel"})
    assert viewshed.json()["code"] == "no_elevation"


@pytest.mark.parametrize(
    "body, where",
    [
        ({"observers": []}, "observers"),
        ({"observers": [{**OBSERVER, "range_m": -1}]}, "range_m"),
        ({"observers": [{**OBSERVER, "eye_height_m": "high"}]}, "eye_height_m"),
        ({"observers": [{**OBSERVER, "point": [99, 0]}], "crs": "pixel"}, "observer 0"),
    ],
)
def test_bad_observers_are_refused(api, body, where):
    answer = api.post("/rasters/corridor/viewshed", json={"crs": "pixel", **body})
    assert answer.status_code == 422 and where in answer.json()["detail"], answer.text


def test_png_of_a_slope_route_draws_the_slope_true_route(api):
    body = {"start": [0, 0], "destination": [2, 2], "crs": "pixel", "slope_distance": True}
    answer = api.post("/rasters/corridor/route", json={**body, "format": "png"})
    assert answer.status_code == 200 and answer.headers["content-type"] == "image/png"
    assert answer.content.startswith(b"\x89PNG")


def test_viewshed_work_and_geotiff_size_are_bounded():
    z = np.zeros((3000, 3000), dtype=np.float32)
    big = CostRaster(
        name="big",
        values=np.zeros((3000, 3000), np.uint8),
        transform=rasterio.Affine(1, 0, 0, 0, -1, 3000),
        crs=rasterio.CRS.from_epsg(3006),
        max_cost=90,
        elevation=z,
    )
    far = [concealed.Observer((1500, 1500), range_m=1400)]
    with pytest.raises(RequestTooLarge, match="sight-line samples"):
        concealed.viewshed(big, far)
    with pytest.raises(RequestTooLarge, match="11 x 11 cells.*GeoTIFF"):
        concealed.viewshed_geotiff(
            big,
            [concealed.Observer((1500, 1500), range_m=5)],
            limits=concealed.Limits(viewshed_tiff_max_cells=100),
        )
    assert concealed.viewshed(big, [concealed.Observer((1500, 1500), range_m=5)])[
        "visible_cells"
    ] == sum(1 for r in range(-5, 6) for c in range(-5, 6) if r * r + c * c <= 25)


def test_sidecar_on_another_grid_or_alone_is_refused(tmp_path):
    folder = tmp_path / "rasters"
    folder.mkdir()
    write_raster(folder / "a.tif", corridor())
    write_raster(folder / "a.elevation.tif", np.zeros((10, 11), np.float32))
    with pytest.raises(RasterLoadError, match="another grid.*shape \\[10, 11\\] vs \\[10, 12\\]"):
        Registry.from_folder(folder)
    write_raster(folder / "a.elevation.tif", np.zeros((10, 12), np.float32), res=(5.0, 10.0))
    with pytest.raises(RasterLoadError, match="resolution"):
        Registry.from_folder(folder)
    (folder / "a.elevation.tif").unlink()
    write_raster(folder / "b.elevation.tif", np.zeros((10, 12), np.float32))
    with pytest.raises(RasterLoadError, match="no cost raster b.tif"):
        Registry.from_folder(folder)
    skipped = Registry.from_folder(folder, LoadOptions(on_bad="skip"))
    assert skipped.names() == ["a"] and "b.elevation.tif" in skipped.problems


def test_default_rasters_carry_the_stack_elevation():
    registry = Registry.from_folder(REPO / "rasters")
    with rasterio.open(REPO / "rasters" / "goteborg.layers" / "elevation.tif") as src:
        heights = src.read(1)
    for name in ("goteborg", "goteborg-infantry"):
        got = registry.get(name).elevation
        assert got is not None and np.array_equal(got, heights, equal_nan=True)
    assert registry.get("helsinki").elevation is None  # its stack has no elevation


def test_a_concealed_route_runs_from_the_exact_points(api):
    from service.engine.reference_points import reference_point_route

    p, q = [600000 + 3.5, 6700000 - 17.0], [600000 + 74.0, 6700000 - 12.5]
    watcher = {**OBSERVER, "point": [600045.0, 6699995.0]}  # the same, in map coordinates
    body = {"start": p, "destination": q, "observers": [watcher]}
    route = api.post("/rasters/corridor/route/concealed", json=body).json()
    assert route["path"][0] == pytest.approx(p) and route["path"][-1] == pytest.approx(q)
    tiff = api.post(
        "/rasters/corridor/viewshed",
        json={"observers": [OBSERVER], "crs": "pixel", "format": "geotiff"},
    ).content
    seen = mask_of(tiff)[0] == 1
    weighted = np.where(seen, slowness() * 6.0, slowness())
    at = [(6700000 - y) / 10 - 0.5 for _, y in (p, q)], [(x - 600000) / 10 - 0.5 for x, _ in (p, q)]
    pp, qq = (at[0][0], at[1][0]), (at[0][1], at[1][1])
    assert route["weighted_cost_m"] == pytest.approx(
        reference_point_route(weighted, pp, qq, (10.0, 10.0)), rel=1e-9
    )
    assert route["weighted_cost_m"] == pytest.approx(
        route["cost_m"] + 5 * route["exposed_cost_m"], rel=1e-9
    )
