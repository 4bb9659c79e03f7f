"""``/docs`` and ``/redoc`` work with no network: every asset comes from this service."""

from __future__ import annotations

import re
import shutil
import time

import httpx
import pytest

from service.api.docs import ASSETS
from tests.conftest import DEFAULT_RASTERS
from tests.page.browser import browser_fixture, network_log, off_host


def test_docs_pages_name_no_other_host(server):
    for path in ("/docs", "/redoc", "/docs/oauth2-redirect"):
        page = httpx.get(server.url + path)
        assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
        assert not re.findall(r"https?://", page.text), path
        if path != "/docs/oauth2-redirect":
            assert "default-src 'self'" in page.headers["content-security-policy"]
    assets = re.findall(r'(?:src|href)="([^"]+)"', httpx.get(server.url + "/docs").text)
    assets += re.findall(r'(?:src|href)="([^"]+)"', httpx.get(server.url + "/redoc").text)
    assert sorted(set(assets)) == [
        "/static/docs/favicon.png",
        "/static/docs/redoc.standalone.js",
        "/static/docs/swagger-ui-bundle.js",
        "/static/docs/swagger-ui.css",
    ]
    for asset in assets:
        assert httpx.get(server.url + asset).status_code == 200, asset


def test_docs_serve_swagger_ui_5():
    """FastAPI writes OpenAPI 3.1, which Swagger UI renders only from 5.x on."""
    bundle = (ASSETS / "swagger-ui-bundle.js").read_text(encoding="utf-8", errors="replace")
    major = re.search(r'PACKAGE_VERSION:"(\d+)\.\d+\.\d+"', bundle)
    assert major and int(major.group(1)) >= 5


def test_docs_and_their_assets_need_no_token(tmp_path):
    from service.config import Settings
    from tests.conftest import Server

    folder = tmp_path / "rasters"
    folder.mkdir()
    shutil.copy(DEFAULT_RASTERS / "goteborg.tif", folder / "goteborg.tif")
    with Server(Settings(rasters=folder, token="docs-token")) as secured:
        for path in (
            "/docs",
            "/redoc",
            "/docs/oauth2-redirect",
            "/openapi.json",
            "/static/docs/swagger-ui-bundle.js",
            "/static/docs/favicon.png",
        ):
            assert httpx.get(secured.url + path).status_code == 200, path
        assert httpx.get(secured.url + "/rasters").status_code == 401


# -- in a browser cut off from the network ------------------------------------------------


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    driver = browser_fixture(tmp_path_factory)
    try:
        yield driver
    finally:
        driver.quit()


def wait_for(driver, condition: str, timeout_s: float = 30.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = driver.execute_script(f"return {condition};")
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(
        f"timed out waiting for {condition!r}: "
        f"{driver.execute_script('return document.body.innerText')[:500]!r}"
    )


def opblock(path: str, method: str) -> str:
    return (
        f"[...document.querySelectorAll('.opblock-{method}')].find((b) => "
        f"b.querySelector('.opblock-summary-path')?.dataset.path === '{path}')"
    )


def test_swagger_ui_renders_and_runs_a_request_offline(browser, default_server):
    network_log(browser)  # forget what came before
    browser.get(default_server.url + "/docs")
    wait_for(browser, opblock("/rasters/{name}/route", "post"))
    assert wait_for(browser, opblock("/healthz", "get"))
    assert "OAS 3.1" in browser.execute_script("return document.querySelector('.info').innerText")

    # "Try it out" + "Execute" on GET /rasters: the page shows the service's 200 answer
    browser.execute_script(
        f"{opblock('/rasters', 'get')}.querySelector('.opblock-summary-control').click()"
    )
    wait_for(browser, f"{opblock('/rasters', 'get')}.querySelector('.try-out__btn')")
    browser.execute_script(f"{opblock('/rasters', 'get')}.querySelector('.try-out__btn').click()")
    wait_for(browser, f"{opblock('/rasters', 'get')}.querySelector('.execute')")
    browser.execute_script(f"{opblock('/rasters', 'get')}.querySelector('.execute').click()")
    live = f"{opblock('/rasters', 'get')}.querySelector('.live-responses-table')"
    wait_for(browser, f"{live} && {live}.querySelector('tbody .response-col_status')")
    status = browser.execute_script(
        f"return {live}.querySelector('tbody .response-col_status').innerText.trim()"
    )
    body = browser.execute_script(
        f"return {live}.querySelector('tbody .response-col_description').innerText"
    )
    assert status == "200" and '"goteborg"' in body

    requests, blocked = network_log(browser)
    urls = list(requests.values())
    assert any(u.endswith("/static/docs/swagger-ui-bundle.js") for u in urls)
    assert any(u.endswith("/rasters") for u in urls)
    assert off_host(urls) == [] and not blocked


def test_redoc_renders_offline(browser, default_server):
    network_log(browser)
    browser.get(default_server.url + "/redoc")
    wait_for(
        browser,
        "document.querySelector('h1') && document.body.innerText.includes('Least-cost route')",
        timeout_s=60,
    )
    text = browser.execute_script("return document.body.innerText")
    assert "costrasterkit" in text and "/rasters/{name}/route" in text
    requests, blocked = network_log(browser)
    urls = list(requests.values())
    assert any(u.endswith("/static/docs/redoc.standalone.js") for u in urls)
    assert any(u.endswith("/openapi.json") for u in urls)
    # ReDoc always draws its maker's logo from cdn.redoc.ly: the page's CSP stops that
    # request in the browser, so nothing but 127.0.0.1 was asked
    sent = [requests[i] for i in requests if i not in blocked]
    assert off_host(sent) == []
    assert off_host(urls) == ["https://cdn.redoc.ly/redoc/logo-mini.svg"]
