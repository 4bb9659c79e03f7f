"""Regenerate the README's picture of the map page: ``python -m tests.page.screenshots``
(``make screenshots``). Serves rasters/ on a free port, drives headless Chromium (offline
but for 127.0.0.1) at 1400 x 900, plans the README's route with three alternatives and the
reach of a 300 s step, and writes docs/map.png reduced to 256 colours."""

from __future__ import annotations

import sys
import tempfile
import time

from PIL import Image

from service.config import Settings
from tests.conftest import DEFAULT_RASTERS, REPO, Server
from tests.page.browser import NoBrowser, start_chromium

LINK = (
    "raster=goteborg&x=317075&y=6400775&mpp=16&start=314575,6405775"
    "&dest=319575,6395775&speed=4&step=300&eps=12.5&alt=3&path=least_cost&reach=1"
)


def _wait(driver, condition: str, timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not driver.execute_script(f"return {condition};"):
        if time.monotonic() > deadline:
            raise SystemExit(f"the page did not get to {condition!r}")
        time.sleep(0.1)


def main() -> int:
    with (
        Server(Settings(rasters=DEFAULT_RASTERS)) as server,
        tempfile.TemporaryDirectory() as profile,
    ):
        try:
            driver = start_chromium(profile, 1400, 900)
        except NoBrowser as exc:
            print(exc, file=sys.stderr)
            return 1
        try:
            driver.get(f"{server.url}/map#{LINK}")
            _wait(
                driver,
                "window.costMap && costMap.state.ready && costMap.state.computed > 0"
                " && !costMap.state.computing && costMap.state.reliefs > 0",
            )
            _wait(driver, "costMap.state.frames > costMap.state.computedAtFrame")
            shot = REPO / "test-artifacts" / "map-screenshot.png"
            shot.parent.mkdir(exist_ok=True)
            driver.save_screenshot(str(shot))
        finally:
            driver.quit()
    out = REPO / "docs" / "map.png"
    # fast octree keeps the few saturated marker and route colours that median cut loses
    Image.open(shot).convert("RGB").quantize(256, method=Image.Quantize.FASTOCTREE).save(
        out, optimize=True
    )
    print(f"wrote {out.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
