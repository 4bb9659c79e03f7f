"""The map page: served offline, colours in step with the service, and in a real browser
(headless Chromium via Selenium) against a real uvicorn."""

from __future__ import annotations

import re
import shutil
import time

import httpx
import numpy as np
import pytest
import shapely

from service.api.routes.page import STATIC
from service.raster.files import load_raster
from service.render import draw, ramp
from tests.conftest import DEFAULT_RASTERS, REPO
from tests.page.browser import browser_fixture

ARTIFACTS = REPO / "test-artifacts"
START, DESTINATION = (314575.0, 6405775.0), (319575.0, 6395775.0)
#: The page's view in the tests: between the two points, 16 m per CSS pixel.
VIEW = "raster=goteborg&x=317075&y=6400775&mpp=16"


def test_page_is_served_at_root_and_map(server):
    for path in ("/", "/map"):
        r = httpx.get(server.url + path)
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
        assert '<canvas id="canvas"' in r.text
    js = httpx.get(server.url + "/static/js/main.js")
    assert js.status_code == 200 and "javascript" in js.headers["content-type"]
    missing = httpx.get(server.url + "/static/js/nope.js")
    assert missing.status_code == 404 and missing.json()["code"] == "not_found"


def test_page_needs_nothing_from_outside():
    files = [p for p in STATIC.rglob("*") if p.is_file()]
    assert {p.suffix for p in files} == {".html", ".css", ".js"}
    for path in files:
        # the GPX namespace is a name in the exported file, never fetched
        text = path.read_text().replace("'http://www.topografix.com/GPX/1/1'", "")
        assert not re.search(r"(https?:)?//[a-z0-9.-]+\.[a-z]{2,}", text, re.I), path.name
        assert "@import" not in text


def test_page_legend_colours_are_the_service_ramp():
    css = (STATIC / "map.css").read_text()

    def colour(name: str) -> tuple[int, ...]:
        found = re.search(rf"--{name}: rgb\((\d+), (\d+), (\d+)\);", css)
        assert found, name
        return tuple(int(v) for v in found.groups())

    anchors = dict(ramp.RAMP_ANCHORS)
    assert colour("go") == ramp.GO_RGB and colour("no-go") == ramp.NO_GO_RGB
    assert colour("maybe-low") == anchors[0.3] and colour("maybe-mid") == anchors[0.55]
    assert colour("maybe-high") == anchors[0.8]
    assert colour("route") == draw.ROUTE_RGB and colour("start") == draw.START_RGB
    assert colour("destination") == draw.DESTINATION_RGB
    layers = (STATIC / "js" / "layers.js").read_text()
    alternatives = re.search(r"alternatives: \[([^\]]*)\]", layers).group(1)
    alt_rgbs = [
        tuple(int(v) for v in m) for m in re.findall(r"rgb\((\d+), (\d+), (\d+)\)", alternatives)
    ]
    assert [colour(f"alt-{i}") for i in range(1, 5)] == alt_rgbs  # the legend shows all four

    def luminance(rgb):
        return 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]

    assert all(luminance(rgb) > luminance(draw.ROUTE_RGB) + 60 for rgb in alt_rgbs)  # lighter
    for name, rgb in (
        ("route", draw.ROUTE_RGB),
        ("start", draw.START_RGB),
        ("destination", draw.DESTINATION_RGB),
    ):
        assert f"{name}: 'rgb({rgb[0]}, {rgb[1]}, {rgb[2]})'" in layers


# -- in a browser ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    driver = browser_fixture(tmp_path_factory)
    try:
        yield driver
    finally:
        driver.quit()


def wait_for(driver, condition: str, timeout_s: float = 30.0):
    """Poll a JavaScript expression until it is truthy (bounded)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = driver.execute_script(f"return {condition};")
        if value:
            return value
        time.sleep(0.05)
    logs = driver.execute_script("return document.getElementById('error')?.textContent")
    raise AssertionError(f"timed out waiting for {condition!r} (page error box: {logs!r})")


def open_page(driver, url: str) -> None:
    driver.get("about:blank")  # a new document even when only the #fragment differs
    driver.get(url)
    wait_for(driver, "window.costMap && costMap.state.ready && costMap.state.previews > 0")


def canvas_offset(driver, xy) -> tuple[int, int]:
    """Offset from the canvas centre (what Selenium's actions want) of a map point."""
    sx, sy = driver.execute_script("return costMap.mapToScreen(arguments[0], arguments[1])", *xy)
    w, h = driver.execute_script(
        "const c = document.getElementById('canvas');return [c.clientWidth, c.clientHeight]"
    )
    return int(round(sx - w / 2)), int(round(sy - h / 2))


def click_map(driver, xy) -> None:
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    canvas = driver.find_element(By.ID, "canvas")
    ActionChains(driver).move_to_element_with_offset(
        canvas, *canvas_offset(driver, xy)
    ).click().perform()


def plan(driver, start, destination) -> dict:
    done = driver.execute_script("return costMap.state.computed")
    click_map(driver, start)
    click_map(driver, destination)
    wait_for(driver, f"costMap.state.computed > {done} && !costMap.state.computing")
    wait_for(driver, "costMap.state.frames > costMap.state.computedAtFrame")  # on the canvas
    return driver.execute_script("return costMap.state")


def text(driver, element_id: str) -> str:
    return driver.execute_script(f"return document.getElementById('{element_id}').textContent")


def canvas_rgb(driver, points) -> list[tuple[int, int, int]]:
    return [
        tuple(p)
        for p in driver.execute_script(
            """
        const c = document.getElementById('canvas'), ctx = c.getContext('2d');
        const dpr = c.width / c.clientWidth;
        return arguments[0].map(([x, y]) => {
          const [sx, sy] = costMap.mapToScreen(x, y);
          const d = ctx.getImageData(Math.floor(sx * dpr), Math.floor(sy * dpr), 1, 1).data;
          return [d[0], d[1], d[2]];
        });""",
            [list(p) for p in points],
        )
    ]


def test_browser_plans_a_route_and_shows_the_api_figures(browser, default_server):
    open_page(browser, f"{default_server.url}/map#{VIEW}")
    state = plan(browser, START, DESTINATION)
    start, destination = state["start"], state["destination"]
    assert (
        np.hypot(*np.subtract(start, START)) < 16
        and np.hypot(*np.subtract(destination, DESTINATION)) < 16
    )
    assert text(browser, "error") == ""

    points = {"start": start, "destination": destination, "max_speed_mps": 4}
    with httpx.Client(base_url=default_server.url, timeout=60) as api:
        route = api.post("/rasters/goteborg/route", json=points).json()
        waypoints = api.post(
            "/rasters/goteborg/waypoints", json={**points, "epsilon_m": 12.5}
        ).json()["waypoints"]
        step = api.post(
            "/rasters/goteborg/resistance", json={**points, "time_step_s": 60, "path": "least_cost"}
        ).json()
    travel = route["travel_time_s"]
    assert text(browser, "travel-time") == f"{travel:.1f} s ({draw.format_duration(travel)})"
    assert text(browser, "length") == f"{route['length_m'] / 1000:.2f} km"
    assert text(browser, "mean-resistance") == f"{route['mean_resistance']:.4f}"
    assert text(browser, "waypoint-count") == f"{len(waypoints)} (tolerance 12.5 m)"
    assert text(browser, "resistance") == f"{step['resistance']:.4f}"
    assert text(browser, "speed-factor") == f"{step['speed_factor']:.4f}"
    assert state["results"]["route"]["path"] == route["path"]

    # the route is drawn where the API puts it: sample the canvas along the path, away
    # from the markers drawn on top of it
    markers = np.array([*waypoints, start, destination, step["position"]])
    path = np.array(route["path"])
    far = [p for p in path[::3] if np.min(np.hypot(*(markers - p).T)) > 12 * 16]
    assert len(far) > 20
    colours = canvas_rgb(browser, far)
    on_route = [c for c in colours if np.abs(np.subtract(c, draw.ROUTE_RGB)).max() <= 40]
    assert len(on_route) >= 0.9 * len(colours), colours[:10]
    assert canvas_rgb(browser, [start])[0] == draw.START_RGB

    ARTIFACTS.mkdir(exist_ok=True)
    assert browser.save_screenshot(str(ARTIFACTS / "map.png"))


def _duration(seconds: float) -> str:
    return f"{seconds:.1f} s ({draw.format_duration(seconds)})"


def _away_from(points, lines, metres: float) -> list:
    """The points farther than ``metres`` from every one of ``lines`` (lists of points)."""
    far = shapely.union_all(
        [shapely.LineString(line) if len(line) > 1 else shapely.Point(line[0]) for line in lines]
    ).buffer(metres)
    return [p for p in points if not far.contains(shapely.Point(p))]


def test_browser_shows_alternatives_and_the_reach_of_a_time_step(browser, default_server):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    open_page(browser, f"{default_server.url}/map#{VIEW}")
    for field, value in (("alternatives", "2"), ("time-step", "300")):
        element = browser.find_element(By.ID, field)
        element.clear()
        element.send_keys(value, Keys.TAB)
    browser.find_element(By.ID, "reach").click()
    state = plan(browser, START, DESTINATION)
    assert text(browser, "error") == ""
    points = {"start": state["start"], "destination": state["destination"], "max_speed_mps": 4}
    with httpx.Client(base_url=default_server.url, timeout=60) as api:
        route = api.post("/rasters/goteborg/route", json={**points, "alternatives": 2}).json()
        iso = api.post(
            "/rasters/goteborg/isochrone",
            json={
                "point": state["start"],
                "max_speed_mps": 4,
                "times_s": [300],
                "coordinates": "map",
            },
        ).json()

    # (a) both routes listed with the API's travel times, the second drawn in its colour
    assert len(route["alternatives"]) == 2
    shown = browser.execute_script(
        "return [...document.querySelectorAll('#alternative-list .time')].map((e) => e.textContent)"
    )
    assert shown == [_duration(a["travel_time_s"]) for a in route["alternatives"]]
    assert text(browser, "alternatives-note") == (route["alternatives_note"] or "")
    second = route["alternatives"][1]["path"]
    markers = [
        [p]
        for p in (
            points["start"],
            points["destination"],
            *state["results"]["waypoints"]["waypoints"],
        )
    ]
    far = _away_from(second[::3], [route["path"], *markers], 10 * 16)
    assert len(far) > 10
    colours = canvas_rgb(browser, far)
    light = [c for c in colours if np.abs(np.subtract(c, (120, 180, 240))).max() <= 40]
    assert len(light) >= 0.8 * len(colours), colours[:10]

    # (b) the reach polygon is the API's, in map coordinates, and is painted on the canvas
    reach = state["results"]["reach"]
    assert reach["features"] == iso["features"]
    polygon = shapely.geometry.shape(reach["features"][0]["geometry"])
    assert polygon.area == pytest.approx(iso["features"][0]["properties"]["area_m2"])
    assert polygon.contains(shapely.Point(points["start"]))
    area_km2 = iso["features"][0]["properties"]["area_m2"] / 1e6
    assert text(browser, "reach-summary") == f"{area_km2:.3f} km²"  # its area is stated
    inner = polygon.buffer(-3 * 16)
    x0, y0, x1, y1 = inner.bounds
    grid = [
        (x, y)
        for x in np.linspace(x0, x1, 25)
        for y in np.linspace(y0, y1, 25)
        if inner.contains(shapely.Point(x, y))
    ]
    inside = _away_from(grid, [*(a["path"] for a in route["alternatives"]), *markers], 12 * 16)
    assert len(inside) > 5
    filled = canvas_rgb(browser, inside)
    ARTIFACTS.mkdir(exist_ok=True)
    assert browser.save_screenshot(str(ARTIFACTS / "map-alternatives-reach.png"))
    done = browser.execute_script("return costMap.state.computed")
    browser.find_element(By.ID, "reach").click()  # off: the polygon goes, the rest stays
    wait_for(browser, f"costMap.state.computed > {done} && !costMap.state.computing")
    wait_for(browser, "costMap.state.frames > costMap.state.computedAtFrame")
    assert browser.execute_script("return costMap.state.results.reach") is None
    bare = canvas_rgb(browser, inside)
    changed = [f for f, b in zip(filled, bare) if f != b]
    assert len(changed) == len(inside), list(zip(filled, bare))[:5]


def _sea_point_in_view() -> tuple[float, float]:
    """A NO-GO cell whose 5 x 5 neighbourhood is NO-GO too, near the test view's centre."""
    raster = load_raster(DEFAULT_RASTERS / "goteborg.tif")
    col, row = (int(v) for v in raster.fractional_cell(317075, 6400775))
    window = raster.no_go[row - 100 : row + 100, col - 100 : col + 100]
    solid = np.ones_like(window)
    for dr in range(-2, 3):
        for dc in range(-2, 3):
            solid &= np.roll(np.roll(window, dr, 0), dc, 1)
    rows, cols = np.nonzero(solid[5:-5, 5:-5])
    nearest = np.argmin((rows - 95) ** 2 + (cols - 95) ** 2)
    cell_row, cell_col = row - 100 + 5 + rows[nearest], col - 100 + 5 + cols[nearest]
    x, y = raster.cell_centres(np.array([cell_row]), np.array([cell_col]))[0]
    return float(x), float(y)


def test_browser_shows_the_service_error_messages(browser, default_server):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    open_page(browser, f"{default_server.url}/map#{VIEW}")
    state = plan(browser, START, _sea_point_in_view())
    body = {"start": state["start"], "destination": state["destination"], "max_speed_mps": 4}
    detail = httpx.post(f"{default_server.url}/rasters/goteborg/route", json=body).json()["detail"]
    assert "NO-GO" in detail
    assert f"{detail} (endpoint_no_go)" in text(browser, "error")
    assert text(browser, "travel-time") == "—"

    speed = browser.find_element(By.ID, "speed")
    speed.clear()
    done = state["computed"]
    speed.send_keys("0", Keys.TAB)
    wait_for(browser, f"costMap.state.computed > {done} && !costMap.state.computing")
    assert "max_speed_mps: Input should be greater than or equal to 0.001" in text(browser, "error")


def test_browser_pans_and_zooms(browser, default_server):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.actions.wheel_input import ScrollOrigin
    from selenium.webdriver.common.by import By

    open_page(browser, f"{default_server.url}/map#{VIEW}")
    canvas = browser.find_element(By.ID, "canvas")
    before = browser.execute_script(
        "return [costMap.view.cx, costMap.view.cy, costMap.view.mpp, costMap.state.previews]"
    )
    ActionChains(browser).scroll_from_origin(ScrollOrigin.from_element(canvas), 0, -120).perform()
    wait_for(browser, f"costMap.view.mpp < {before[2]} && costMap.state.previews > {before[3]}")
    zoomed = browser.execute_script("return [costMap.view.mpp, costMap.state.previews]")
    assert zoomed[0] == pytest.approx(before[2] / 1.25)
    ActionChains(browser).move_to_element(canvas).click_and_hold().move_by_offset(
        100, 50
    ).move_by_offset(100, 50).release().perform()
    wait_for(browser, f"costMap.state.previews > {zoomed[1]}")
    cx, cy = browser.execute_script("return [costMap.view.cx, costMap.view.cy]")
    assert cx == pytest.approx(before[0] - 200 * zoomed[0], abs=zoomed[0] * 5)
    assert cy == pytest.approx(before[1] + 100 * zoomed[0], abs=zoomed[0] * 5)
    assert browser.execute_script("return costMap.state.start") is None  # a drag places nothing
    assert "mpp=" in browser.current_url  # the view is in the address, to share or reload


def test_browser_asks_for_the_token_when_the_service_needs_one(browser, tmp_path):
    from selenium.webdriver.common.by import By

    from service.config import Settings
    from tests.conftest import Server

    folder = tmp_path / "rasters"
    folder.mkdir()
    shutil.copy(DEFAULT_RASTERS / "goteborg.tif", folder / "goteborg.tif")
    with Server(Settings(rasters=folder, token="page-token")) as secured:
        browser.get("about:blank")
        browser.get(f"{secured.url}/map#{VIEW}")
        wait_for(browser, "document.getElementById('error').textContent.includes('unauthorized')")
        # no raster yet: no scale bar (the map has no units), nothing painted at all
        assert browser.execute_script("return costMap.layers.at(-1).visible") is False
        assert browser.execute_script(
            "const c = document.getElementById('canvas');"
            "return c.width === 0 || !c.getContext('2d').getImageData(0, 0, c.width, c.height)"
            ".data.some((v) => v !== 0)"
        )
        field = browser.find_element(By.ID, "token")
        field.send_keys("page-token")
        browser.execute_script(
            "document.getElementById('token').dispatchEvent(new Event('change', {bubbles: true}))"
        )
        wait_for(browser, "costMap.state.ready && costMap.state.previews > 0")
        state = plan(browser, START, DESTINATION)
        assert state["results"]["route"]["cost_m"] > 0
        assert text(browser, "error") == ""
        browser.execute_script("sessionStorage.clear()")


def test_browser_picks_a_scenario_and_plans_on_it(browser, default_server):
    bridge = {
        "id": "bridge",
        "geometry": {"type": "Point", "coordinates": [317125, 6400775]},
        "radius_m": 300,
        "effect": "no_go",
    }
    with httpx.Client(base_url=default_server.url, timeout=60) as api:
        url = "/rasters/goteborg/scenarios/page-check"
        assert api.put(url, json={"obstacles": [bridge]}).status_code == 200
        try:
            open_page(browser, f"{default_server.url}/map#{VIEW}")
            wait_for(browser, "document.getElementById('scenario').options.length > 1")
            done = browser.execute_script("return costMap.state.previews")
            browser.execute_script(
                "const s = document.getElementById('scenario'); s.value = 'page-check';"
                "s.dispatchEvent(new Event('change', {bubbles: true}));"
            )
            wait_for(browser, f"costMap.state.previews > {done} && costMap.obstacles.boxes.length")
            state = plan(browser, START, DESTINATION)
            assert state["scenario"] == "page-check" and text(browser, "error") == ""
            points = {"start": state["start"], "destination": state["destination"]}
            on = api.post(
                "/rasters/goteborg/route",
                json={**points, "max_speed_mps": 4, "scenario": "page-check"},
            ).json()
            off = api.post("/rasters/goteborg/route", json={**points, "max_speed_mps": 4}).json()
            assert state["results"]["route"]["cost_m"] == on["cost_m"] != off["cost_m"]
            assert state["results"]["route"]["scenario"] == "page-check"
            box = browser.execute_script("return costMap.obstacles.boxes[0]")
            assert box[0] < 317125 < box[2] and box[1] < 6400775 < box[3]
            ARTIFACTS.mkdir(exist_ok=True)
            assert browser.save_screenshot(str(ARTIFACTS / "map-scenario.png"))
        finally:
            api.delete(url)
