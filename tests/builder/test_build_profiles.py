"""Unit-class profiles: response functions, parsing, and how compose combines layers."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from affine import Affine
from rasterio.crs import CRS

from service.build import (
    THESIS,
    BuildError,
    FeatureClass,
    Grid,
    Layers,
    Response,
    compose,
    load_profile,
    parse_profile,
)

PROFILES = Path(__file__).resolve().parents[2] / "rasters" / "profiles"
X = np.array([0.0, 4.99, 5.0, 10.0, 19.99, 20.0, 30.0, 45.0])


def profile(**table):
    return parse_profile(table, default_name="test", where="profile test")


# --- response functions --------------------------------------------------------------------


def test_linear_threshold_exponential_responses():
    np.testing.assert_allclose(Response("linear", intercept=2, gain=0.5)(X), 2 + 0.5 * X)
    steps = Response("threshold", steps=((0, 1.0), (5, 0.8), (20, 0.3)))
    assert steps(X).tolist() == [1.0, 1.0, 0.8, 0.8, 0.8, 0.3, 0.3, 0.3]
    assert steps(np.array([-1.0]))[0] == 1.0  # below the first step: the first value
    exponential = Response("exponential", intercept=-1, scale=2, rate=0.1)
    np.testing.assert_allclose(exponential(X), -1 + 2 * np.exp(0.1 * X))
    limit = Response(no_go_at=20.0).no_go(X)
    assert limit.tolist() == [False] * 5 + [True] * 3
    assert Response().no_go(X) is None


def test_shipped_infantry_profile():
    p = load_profile(PROFILES / "infantry.toml")
    assert (p.name, p.combine, p.max_cost) == ("infantry", "additive", 90)
    slope = p.slope(np.array([0.0, 10.0, 20.0, 30.0]))
    np.testing.assert_allclose(slope, 6 + 3 * np.exp(0.0833 * np.array([0, 10, 20, 30])))
    assert np.rint(slope).tolist() == [9, 13, 22, 43]  # the numbers in the file's comment
    assert p.slope.no_go(np.array([49.9, 50.0])).tolist() == [False, True]
    assert p.forest(np.array([0.0, 0.5, 1.0])).tolist() == [0.0, 10.0, 20.0]
    assert (p.area_effect("wetland"), p.area_effect("buildings")) == (40.0, "no_go")
    assert p.road_effect("steps") == "go"


def test_shipped_wheeled_profile():
    p = load_profile(PROFILES / "wheeled.toml")
    assert p.combine == "multiplicative"
    assert p.slope(np.array([0.0, 4.9, 5.0, 12.0, 19.0])).tolist() == [0.5, 0.5, 0.4, 0.25, 0.12]
    assert p.slope.no_go(np.array([19.9, 20.0])).tolist() == [False, True]
    np.testing.assert_allclose(p.forest(np.array([0.0, 0.5])), [1.0, 0.4])
    assert p.forest.no_go(np.array([0.59, 0.6])).tolist() == [False, True]
    assert p.area_effect("wetland") == "no_go"
    assert (p.road_effect("primary"), p.road_effect("footway"), p.road_effect("steps")) == (
        "go", 0.4, "terrain")  # fmt: skip


def test_shipped_tracked_profile():
    p = load_profile(PROFILES / "tracked.toml")
    np.testing.assert_allclose(
        p.slope(np.array([0.0, 10.0, 20.0])), 0.8 * np.exp(-0.05 * np.array([0.0, 10.0, 20.0]))
    )
    assert p.slope.no_go(np.array([34.9, 35.0])).tolist() == [False, True]
    assert p.forest(np.array([0.1, 0.3, 0.9])).tolist() == [1.0, 0.8, 0.5]
    assert p.area_effect("wetland") == 0.3
    assert p.road_effect("footway") == "terrain"


def test_json_profile_and_defaults(tmp_path):
    path = tmp_path / "scout.json"
    path.write_text(json.dumps({"combine": "multiplicative", "areas": {"wetland": 0.5}}))
    p = load_profile(path)
    assert p.name == "scout" and p.source == "scout.json"
    np.testing.assert_allclose(p.slope(np.array([0.0, 45.0])), [1.0, 0.5])  # 1 - slope/90
    np.testing.assert_allclose(p.forest(np.array([1.0])), [2 / 3])  # 1 - 30/90 at full density
    assert p.roads_cross == ("water", "wetland", "sea")


@pytest.mark.parametrize(
    ("table", "message"),
    [({"combine": "sum"}, "combine 'sum'"), ({"max_cost": 300}, "max_cost 300"),
     ({"name": "Big Tank"}, "name 'Big Tank'"), ({"speed": 3}, "unknown keys \\['speed'\\]"),
     ({"slope": {"response": "cubic"}}, "response 'cubic'"),
     ({"slope": {"response": "threshold", "gain": 2}}, "unknown keys \\['gain'\\]"),
     ({"slope": {"response": "threshold", "steps": [[0, 1], [0, 2]]}}, "must increase"),
     ({"slope": {"gain": "steep"}}, "'steep' is not a finite number"),
     ({"areas": {"wetland": "slow"}}, "'slow' must be one of no_go, terrain"),
     ({"roads": {"footway": "no_go"}}, "must be one of go, terrain"),
     ({"areas": {"wetland": -1}}, "added cost must be >= 0"),
     ({"combine": "multiplicative", "areas": {"wetland": 1.5}}, "coefficient must be in 0..1"),
     ({"roads_cross": "water"}, "roads_cross must be a list")],
)  # fmt: skip
def test_bad_profiles_are_refused_naming_the_key(table, message):
    with pytest.raises(BuildError, match=message):
        profile(**table)


def test_unparsable_and_missing_profile_files(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("combine = \n")
    with pytest.raises(BuildError, match=f"profile {bad}: cannot be parsed"):
        load_profile(bad)
    with pytest.raises(BuildError, match="file not found"):
        load_profile(tmp_path / "none.toml")
    (tmp_path / "p.yaml").write_text("x: 1")
    with pytest.raises(BuildError, match="unknown format '.yaml'"):
        load_profile(tmp_path / "p.yaml")


# --- compose: additive and multiplicative ------------------------------------------------------

RES = 10.0
SLOPE_GRADIENT = 0.2  # atan(0.2) = 11.31 deg everywhere inside the plane


def layers(forest_pct: int = 50, classes: dict[str, list] | None = None, rows=5, cols=6):
    """A plane of 11.31 deg with uniform forest; ``classes`` = {kind:name: [cells]}."""
    grid = Grid(CRS.from_epsg(3006), Affine(RES, 0, 0, 0, -RES, 1000), cols, rows)
    x = np.arange(cols)[None, :] * RES
    elevation = np.repeat(100 + SLOPE_GRADIENT * x, rows, axis=0)
    features = np.zeros((rows, cols), dtype=np.uint32)
    table = []
    for bit, (key, cells) in enumerate((classes or {}).items()):
        kind, name = key.split(":")
        for r, c in cells:
            features[r, c] |= 1 << bit
        table.append(FeatureClass(kind, name, bit, "test"))
    return Layers(
        grid=grid,
        elevation=elevation,
        sea_level_m=0.0,
        forest_pct=np.full((rows, cols), forest_pct, np.uint8),
        features=features if table else None,
        classes=tuple(table),
    )


SLOPE = math.degrees(math.atan(SLOPE_GRADIENT))
INNER = (slice(1, -1), slice(1, -1))


def test_thesis_is_additive_slope_plus_30_forest():
    cost = compose(layers(forest_pct=50)).cost
    assert (cost[INNER] == round(SLOPE + 30 * 0.5)).all()  # 11.31 + 15 -> 26


def test_additive_sum_with_areas_and_clip():
    p = profile(slope={"gain": 2.0}, forest={"gain": 10.0}, areas={"wetland": 25.0, "mud": 90})
    result = compose(
        layers(forest_pct=40, classes={"area:wetland": [(2, 2)], "area:mud": [(2, 3)]}), p
    )
    assert result.cost[1, 1] == round(2 * SLOPE + 10 * 0.4)  # 22.6 + 4 -> 27
    assert result.cost[2, 2] == round(2 * SLOPE + 4 + 25)
    assert result.cost[2, 3] == 89  # clipped to max_cost - 1: slow, not NO-GO


def test_multiplicative_product_of_coefficients():
    p = profile(
        combine="multiplicative",
        slope={"response": "exponential", "scale": 1.0, "rate": -0.02},
        forest={"response": "threshold", "steps": [[0, 1.0], [0.5, 0.6]]},
        areas={"wetland": 0.5, "bog": 0.0},
    )
    result = compose(
        layers(forest_pct=50, classes={"area:wetland": [(2, 2)], "area:bog": [(2, 3)]}), p
    )
    c_slope = math.exp(-0.02 * SLOPE)
    assert result.cost[1, 1] == round((1 - c_slope * 0.6) * 90)
    assert result.cost[2, 2] == round((1 - c_slope * 0.6 * 0.5) * 90)
    assert result.cost[2, 3] == 90 and result.no_go[2, 3]  # a coefficient of 0 stops a unit


def test_no_go_at_limits_make_cells_no_go():
    steep = compose(layers(), profile(slope={"no_go_at": 11.0}))
    assert steep.no_go[INNER].all()
    gentle = compose(layers(), profile(slope={"no_go_at": 12.0}, forest={"no_go_at": 0.6}))
    assert not gentle.no_go[INNER].any()


def test_roads_override_terrain_cross_listed_areas_but_not_buildings():
    classes = {
        "area:water": [(2, 1), (2, 2)],
        "area:buildings": [(2, 3)],
        "road:primary": [(2, c) for c in range(6)],
        "road:steps": [(3, 2)],
        "road:track": [(4, 2)],
    }
    p = profile(roads={"steps": "terrain", "track": 12.0}, slope={"no_go_at": 5.0})
    result = compose(layers(classes=classes), p)
    assert result.cost[2].tolist() == [0, 0, 0, 90, 0, 0]  # bridge over water; no road in a house
    assert result.cost[3, 2] == 90  # steps are not a road here: the steep terrain decides
    assert result.cost[4, 2] == 12  # a numeric road class replaces the terrain's value
    assert result.on_road.sum() == 5 + 1
    closed = compose(layers(classes=classes), profile(roads_cross=[]))
    assert closed.cost[2].tolist() == [0, 90, 90, 90, 0, 0]


def test_best_road_wins_and_multiplicative_go_is_full_speed():
    classes = {"road:path": [(1, 1)], "road:primary": [(1, 1), (1, 2)]}
    p = profile(combine="multiplicative", roads={"path": 0.3})
    result = compose(layers(classes=classes), p)
    assert result.cost[1, 1] == 0 and result.cost[1, 2] == 0
    only_path = compose(layers(classes={"road:path": [(1, 1)]}), p)
    assert only_path.cost[1, 1] == round(0.7 * 90)


def test_sea_is_an_area_class_and_nodata_is_always_no_go():
    data = layers(classes={"road:ferry": [(0, 0), (1, 1)]})
    data.elevation[0, :] = -1.0  # below sea level
    data.elevation[4, 5] = np.nan
    thesis = compose(data)
    assert (thesis.cost[0, 1:] == 90).all() and thesis.cost[0, 0] == 0  # a road crosses the sea
    assert (thesis.cost[3:, 4:] == 90).all()  # nodata and the Horn window around it
    amphibious = compose(data, profile(areas={"sea": 30.0}))
    assert not amphibious.no_go[0, 1:].any()


def test_recipe_tags_name_the_layers():
    assert compose(layers()).recipe == (
        "slope_deg(horn) + 30*forest_density clip 0..89 rounded; height<=0 m or nodata -> 90"
    )
    assert THESIS.describe().startswith("profile thesis (additive)")
    assert compose(layers(), profile()).recipe.startswith("profile test (additive)")
