"""The map page's tools, each checked in Chromium against the API's own answers: the first
view, relief, lon/lat, typed / dragged / linked points, export, markers, layout, bugs."""

from __future__ import annotations

import io
import json
import xml.etree.ElementTree as ET

import httpx
import numpy as np
import pytest
from PIL import Image

from service.raster.files import load_raster
from tests.conftest import DEFAULT_RASTERS
from tests.page.browser import browser_fixture, size
from tests.page.test_page import (
    DESTINATION,
    START,
    VIEW,
    canvas_offset,
    open_page,
    text,
    wait_for,
)

POINTS = {"start": list(START), "destination": list(DESTINATION), "max_speed_mps": 4}
LINK = (
    f"{VIEW}&start={START[0]},{START[1]}&dest={DESTINATION[0]},{DESTINATION[1]}"
    "&speed=4&step=60&eps=12.5&alt=1&path=least_cost"
)


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    driver = browser_fixture(tmp_path_factory)
    try:
        yield driver
    finally:
        driver.quit()


def computed(driver, before: int) -> None:
    wait_for(driver, f"costMap.state.computed > {before} && !costMap.state.computing")
    wait_for(driver, "costMap.state.frames > costMap.state.computedAtFrame")


def open_link(driver, url: str) -> dict:
    open_page(driver, url)
    computed(driver, 0)
    return driver.execute_script("return costMap.state")


def test_first_view_fits_the_passable_land(browser, default_server):
    open_page(browser, f"{default_server.url}/map")
    raster = load_raster(DEFAULT_RASTERS / "goteborg.tif")
    labels = raster.components(False)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    rows, cols = np.nonzero(labels == sizes.argmax())  # the main land, not every islet
    (x0, y1), (x1, y0) = raster.cell_centres(
        np.array([rows.min(), rows.max() + 1]), np.array([cols.min(), cols.max() + 1])
    ) - np.array([raster.res_x / 2, -raster.res_y / 2])
    land = browser.execute_script("return costMap.state.land")
    assert land == pytest.approx([x0, y0, x1, y1], abs=1e-6)
    assert httpx.get(f"{default_server.url}/rasters/goteborg").json()["land_bounds"] == land
    window = ~raster.no_go[rows.min() : rows.max() + 1, cols.min() : cols.max() + 1]
    assert window.mean() > 0.5  # more than half of the first view is land (13 % overall)
    shown = browser.execute_script("return costMap.view.bbox()")
    assert (
        shown[0] <= land[0] and shown[1] <= land[1] and shown[2] >= land[2] and shown[3] >= land[3]
    )
    tight = min(
        (shown[2] - shown[0]) / (land[2] - land[0]), (shown[3] - shown[1]) / (land[3] - land[1])
    )
    assert tight == pytest.approx(1.04, abs=0.01)  # the whole land, a 4 % margin
    assert "x=" in browser.current_url


def test_relief_lies_under_the_costs_as_the_api_draws_it(browser, default_server):
    open_page(browser, f"{default_server.url}/map#{VIEW}")
    wait_for(browser, "costMap.state.reliefs > 0")
    bbox, width = browser.execute_script("return [costMap.relief.bbox, costMap.relief.image.width]")
    query = {"bbox": ",".join(str(v) for v in bbox), "width": width}
    with httpx.Client(base_url=default_server.url, timeout=60) as api:
        shade = np.asarray(
            Image.open(io.BytesIO(api.get("/rasters/goteborg/relief.png", params=query).content))
        )[..., 0]
        cost = np.asarray(
            Image.open(
                io.BytesIO(
                    api.get(
                        "/rasters/goteborg/preview.png", params={**query, "legend": "false"}
                    ).content
                )
            ).convert("RGB")
        )
    canvas = np.array(
        browser.execute_script("""
        const c = document.getElementById('canvas');
        return Array.from(c.getContext('2d').getImageData(0, 0, c.width, c.height).data);"""),
        dtype=np.uint8,
    ).reshape(shade.shape[0], shade.shape[1], 4)[..., :3]
    # multiply at half strength: cost x (0.5 + 0.5 x illumination); away from the corners
    # (zoom buttons, scale bar, readouts)
    rows, cols = np.mgrid[60 : shade.shape[0] - 60 : 17, 60 : shade.shape[1] - 80 : 23]
    want = cost[rows, cols] * (0.5 + 0.5 * shade[rows, cols, None] / 255)
    error = np.abs(canvas[rows, cols].astype(float) - want).max(axis=-1)
    plain = np.abs(canvas[rows, cols].astype(float) - cost[rows, cols]).max(axis=-1)
    # (a pixel's worth of misregistration shows on colour edges: most pixels are exact)
    assert np.quantile(error, 0.75) <= 3 and np.median(plain) > 20, (error, plain)
    assert shade.std() > 5  # there is relief to see here

    # a raster without elevation: the box is off and nothing is asked
    from selenium.webdriver.support.ui import Select

    reliefs = browser.execute_script("return costMap.state.reliefs")
    Select(browser.find_element("id", "raster")).select_by_value("helsinki")
    wait_for(browser, "costMap.state.raster === 'helsinki' && costMap.state.previews > 1")
    assert browser.execute_script("return document.getElementById('relief').disabled")
    assert browser.execute_script("return costMap.state.reliefs") == reliefs


def test_lon_lat_readout_is_the_api_geojson(browser, default_server):
    from selenium.webdriver.common.action_chains import ActionChains

    state = open_link(browser, f"{default_server.url}/map#{LINK}")
    path = state["results"]["route"]["path"]
    geo = httpx.post(
        f"{default_server.url}/rasters/goteborg/route",
        json={**POINTS, "format": "geojson"},
        timeout=60,
    ).json()
    page = browser.execute_script("return arguments[0].map(([x, y]) => costMap.lonLat(x, y))", path)
    np.testing.assert_allclose(page, geo["geometry"]["coordinates"], atol=1e-8)  # < 1 mm
    canvas = browser.find_element("id", "canvas")
    ActionChains(browser).move_to_element_with_offset(canvas, -200, 120).perform()
    wait_for(browser, "document.getElementById('pointer').textContent.includes('°')")
    x, y = browser.execute_script(
        "const c = document.getElementById('canvas');"
        "return costMap.screenToMap(c.clientWidth / 2 - 200,"
        " c.clientHeight / 2 + 120)"
    )
    lon, lat = browser.execute_script("return costMap.lonLat(arguments[0], arguments[1])", x, y)
    assert text(browser, "pointer").endswith(f"(EPSG:3006) · {lat:.5f}° N, {lon:.5f}° E")


def test_typed_points_and_the_link_show_the_same_route(browser, default_server):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    open_page(browser, f"{default_server.url}/map#{VIEW}")
    done = browser.execute_script("return costMap.state.computed")
    for field, (x, y) in (("start-input", START), ("destination-input", DESTINATION)):
        element = browser.find_element(By.ID, field)
        element.clear()
        element.send_keys(f"{x}, {y}", Keys.TAB)
    computed(browser, done)
    state = browser.execute_script("return costMap.state")
    route = httpx.post(
        f"{default_server.url}/rasters/goteborg/route", json=POINTS, timeout=60
    ).json()
    assert state["start"] == list(START) and state["destination"] == list(DESTINATION)
    assert state["results"]["route"]["cost_m"] == route["cost_m"]
    link = browser.current_url
    assert "start=314575.00%2C6405775.00" in link and "dest=319575.00%2C6395775.00" in link

    browser.find_element(By.ID, "speed").clear()
    browser.find_element(By.ID, "speed").send_keys("2.5", Keys.TAB)
    wait_for(browser, "location.hash.includes('speed=2.5')")
    link = browser.current_url
    again = open_link(browser, link)  # a reload or a shared link: the same route and speed
    slow = httpx.post(
        f"{default_server.url}/rasters/goteborg/route",
        json={**POINTS, "max_speed_mps": 2.5},
        timeout=60,
    ).json()
    assert again["start"] == list(START) and again["destination"] == list(DESTINATION)
    assert again["results"]["route"]["travel_time_s"] == slow["travel_time_s"]
    assert browser.find_element(By.ID, "speed").get_attribute("value") == "2.5"


def test_dragging_the_start_plans_again(browser, default_server):
    from selenium.webdriver.common.action_chains import ActionChains

    state = open_link(browser, f"{default_server.url}/map#{LINK}")
    canvas = browser.find_element("id", "canvas")
    dx, dy = canvas_offset(browser, START)
    done = state["computed"]
    ActionChains(browser).move_to_element_with_offset(
        canvas, dx, dy
    ).click_and_hold().move_by_offset(30, 20).pause(0.4).move_by_offset(30, 20).pause(
        0.4
    ).release().perform()
    computed(browser, done)
    wait_for(browser, "!costMap.state.computing")
    state = browser.execute_script("return costMap.state")
    moved = np.subtract(state["start"], START)
    assert moved == pytest.approx([60 * 16, -40 * 16], abs=2 * 16)  # 16 m a pixel
    assert state["computed"] >= done + 2  # planned while moving, and on the drop
    route = httpx.post(
        f"{default_server.url}/rasters/goteborg/route",
        json={**POINTS, "start": state["start"]},
        timeout=60,
    ).json()
    assert state["results"]["route"]["path"] == route["path"]
    assert state["destination"] == list(DESTINATION)


def test_export_geojson_and_gpx_are_the_api_route_in_lon_lat(browser, default_server):
    open_link(browser, f"{default_server.url}/map#{LINK}")
    with httpx.Client(base_url=default_server.url, timeout=60) as api:
        route = api.post("/rasters/goteborg/route", json={**POINTS, "format": "geojson"}).json()
        wps = api.post(
            "/rasters/goteborg/waypoints", json={**POINTS, "format": "geojson", "epsilon_m": 12.5}
        ).json()
    browser.find_element("id", "export-geojson").click()
    wait_for(browser, "costMap.state.exported?.filename.endsWith('.geojson')")
    exported = browser.execute_script("return costMap.state.exported")
    doc = json.loads(exported["text"])
    assert doc["type"] == "FeatureCollection"
    assert doc["features"][0]["geometry"] == route["geometry"]
    assert doc["features"][0]["properties"]["cost_m"] == route["properties"]["cost_m"]
    points = [f["geometry"]["coordinates"] for f in doc["features"][1:]]
    assert points == wps["geometry"]["coordinates"]

    browser.find_element("id", "export-gpx").click()
    wait_for(browser, "costMap.state.exported?.filename.endsWith('.gpx')")
    gpx = ET.fromstring(browser.execute_script("return costMap.state.exported.text"))
    ns = {"g": "http://www.topografix.com/GPX/1/1"}
    lonlat = lambda e: [float(e.get("lon")), float(e.get("lat"))]  # noqa: E731
    rte = [lonlat(e) for e in gpx.findall("g:rte/g:rtept", ns)]
    trk = [lonlat(e) for e in gpx.findall("g:trk/g:trkseg/g:trkpt", ns)]
    np.testing.assert_allclose(rte, wps["geometry"]["coordinates"], atol=1e-7)
    np.testing.assert_allclose(trk, route["geometry"]["coordinates"], atol=1e-7)
    assert len(gpx.findall("g:wpt", ns)) == len(rte)


def test_markers_scale_with_zoom_and_way_points_are_light(browser, default_server):
    state = open_link(browser, f"{default_server.url}/map#{LINK}")
    scale = browser.execute_script("return costMap.markerScale()")
    browser.find_element("id", "zoom-in").click()
    wait_for(browser, f"costMap.markerScale() > {scale}")
    browser.find_element("id", "zoom-out").click()
    browser.find_element("id", "zoom-out").click()
    wait_for(browser, f"costMap.markerScale() < {scale}")
    # a way point is a small, light disc: its centre is near white, 6 px off is not it
    wps = state["results"]["waypoints"]["waypoints"]
    lone = [
        p
        for p in wps[1:-1]
        if min(np.hypot(*np.subtract(p, q)) for q in wps if q is not p) > 30 * 16
    ]
    assert lone
    wait_for(browser, "costMap.state.frames > costMap.state.computedAtFrame")
    from tests.page.test_page import canvas_rgb

    centre = canvas_rgb(browser, [lone[0]])[0]
    assert min(centre) >= 200, centre


def test_key_figures_visible_at_1400_by_900(browser, default_server):
    size(browser, 1400, 900)
    try:
        open_link(browser, f"{default_server.url}/map#{LINK}")
        for element in ("travel-time", "length", "cost", "export-gpx"):
            box = browser.execute_script(
                f"return document.getElementById('{element}').getBoundingClientRect().toJSON()"
            )
            assert 0 <= box["top"] and box["bottom"] <= 900, (element, box)
        assert browser.execute_script("return document.getElementById('panel').scrollTop") == 0
        assert text(browser, "travel-time").startswith("3086.7 s")
    finally:
        size(browser, 1280, 860)


def test_pointer_readout_is_cleared_on_a_raster_switch(browser, default_server):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.support.ui import Select

    open_page(browser, f"{default_server.url}/map#{VIEW}")
    ActionChains(browser).move_to_element(browser.find_element("id", "canvas")).move_by_offset(
        10, 10
    ).perform()
    wait_for(browser, "document.getElementById('pointer').textContent.includes('EPSG:3006')")
    Select(browser.find_element("id", "raster")).select_by_value("helsinki")
    wait_for(browser, "costMap.state.raster === 'helsinki'")
    assert text(browser, "pointer") == ""


def test_six_alternatives_are_five_and_keep_the_main_route(browser, default_server):
    from selenium.webdriver.common.keys import Keys

    state = open_link(browser, f"{default_server.url}/map#{LINK}")
    field = browser.find_element("id", "alternatives")
    field.send_keys(Keys.CONTROL, "a")
    field.send_keys("6", Keys.TAB)
    computed(browser, state["computed"])
    wait_for(browser, "!costMap.state.computing")
    assert field.get_attribute("value") == "5"
    assert "6 is out of range" in text(browser, "alternatives-clamped")
    route = httpx.post(
        f"{default_server.url}/rasters/goteborg/route",
        json={**POINTS, "alternatives": 5},
        timeout=60,
    ).json()
    state = browser.execute_script("return costMap.state")
    assert state["results"]["route"]["path"] == route["path"]  # the main route stays
    assert text(browser, "error") == ""
    items = browser.execute_script(
        "return document.querySelectorAll('#alternative-list li').length"
    )
    assert items == len(route["alternatives"])
