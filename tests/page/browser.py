"""Headless Chromium for the browser tests and the README screenshots, cut off from the
network: every host name but 127.0.0.1 fails to resolve, and every request is logged."""

from __future__ import annotations

import json
import os
import shutil
from urllib.parse import urlsplit

import pytest

CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    # offline but for this machine: a CDN, a font host, anything else fails
    "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",
]


def in_ci() -> bool:
    return os.environ.get("CI", "").lower() in ("1", "true", "yes")


class NoBrowser(RuntimeError):
    """chromium, chromedriver or selenium is missing."""


def start_chromium(profile_dir, width: int = 1280, height: int = 860):
    """A Selenium driver for headless Chromium at ``width x height`` CSS pixels."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    chromedriver = shutil.which("chromedriver")
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.options import Options
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        webdriver = None
    missing = [
        name
        for name, found in (
            ("chromium", chromium),
            ("chromedriver", chromedriver),
            ("selenium", webdriver),
        )
        if not found
    ]
    if missing:
        raise NoBrowser(
            f"no headless browser ({', '.join(missing)} missing): `make test` "
            "installs chromium and chromium-driver with apt-get when run as root"
        )
    options = Options()
    options.binary_location = chromium
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={profile_dir}")
    options.set_capability("goog:loggingPrefs", {"performance": "ALL", "browser": "ALL"})
    driver = webdriver.Chrome(service=Service(executable_path=chromedriver), options=options)
    size(driver, width, height)
    return driver


def size(driver, width: int, height: int) -> None:
    driver.execute_cdp_cmd(
        "Emulation.setDeviceMetricsOverride",
        {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False},
    )


def browser_fixture(tmp_path_factory, width: int = 1280, height: int = 860):
    """For a pytest fixture: the driver, or a skip (a failure under CI) saying what is missing."""
    try:
        return start_chromium(tmp_path_factory.mktemp("chromium-profile"), width, height)
    except NoBrowser as exc:
        if in_ci():
            pytest.fail(str(exc))
        pytest.skip(str(exc))


def off_host(urls: list[str]) -> list[str]:
    """The URLs among ``urls`` that would leave the machine (data: and blob: stay)."""
    return [
        u
        for u in urls
        if urlsplit(u).scheme not in ("data", "blob", "about")
        and urlsplit(u).hostname != "127.0.0.1"
    ]


def network_log(driver) -> tuple[dict[str, str], set[str]]:
    """Since the last call: the URL of every request by id, and the ids the page's
    Content-Security-Policy stopped before they were sent."""
    urls, blocked = {}, set()
    for entry in driver.get_log("performance"):
        message = json.loads(entry["message"])["message"]
        params = message.get("params", {})
        if message["method"] == "Network.requestWillBeSent":
            urls[params["requestId"]] = params["request"]["url"]
        elif message["method"] == "Network.loadingFailed" and params.get("blockedReason") in (
            "csp",
            "content-type",
        ):
            blocked.add(params["requestId"])
    return urls, blocked
