"""``/docs`` (Swagger UI) and ``/redoc`` served with no request leaving the host.

FastAPI's own pages load their scripts and styles from a CDN, fonts from Google and a
favicon from fastapi.tiangolo.com: offline, ``/docs`` is a white page. These pages use
the same HTML (``fastapi.openapi.docs``) with every asset taken from the installed
``fastapi-offline`` package (Swagger UI 5.x, which renders OpenAPI 3.1, and ReDoc 2.x),
mounted at :data:`ASSETS_URL`, under the ``/static/`` prefix that needs no token.
"""

from __future__ import annotations

from pathlib import Path

import fastapi_offline
from fastapi import FastAPI, Request
from fastapi.openapi.docs import (
    get_redoc_html,
    get_swagger_ui_html,
    get_swagger_ui_oauth2_redirect_html,
)
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles
from starlette.routing import Mount

#: swagger-ui-bundle.js, swagger-ui.css, redoc.standalone.js, favicon.png
ASSETS = Path(fastapi_offline.__file__).resolve().parent / "static"
ASSETS_URL = "/static/docs"
DOCS_URL, REDOC_URL, OAUTH2_REDIRECT_URL = "/docs", "/redoc", "/docs/oauth2-redirect"
#: No online validator badge (Swagger UI would ask validator.swagger.io for it).
SWAGGER_PARAMETERS = {"validatorUrl": None}
#: The browser may fetch nothing but from this service: ReDoc 2.x draws its maker's logo
#: from cdn.redoc.ly whatever its options, and this keeps that request from being made.
#: Inline scripts and styles are the pages' own (FastAPI's HTML, Swagger UI's and ReDoc's
#: styles); ReDoc's search runs in a worker made from a blob.
CSP = (
    "default-src 'self'; script-src 'self' 'unsafe-inline'; style-src 'self' "
    "'unsafe-inline'; img-src 'self' data:; font-src 'self' data:; worker-src 'self' blob:; "
    "connect-src 'self'; frame-ancestors 'self'"
)


def install(app: FastAPI) -> None:
    """Replace FastAPI's CDN docs pages (if any) with offline ones and mount their assets.

    Works whether the app was built with ``docs_url=None, redoc_url=None`` or not.
    """
    cdn_pages = {app.docs_url, app.redoc_url, app.swagger_ui_oauth2_redirect_url} - {None}
    app.router.routes[:] = [
        r for r in app.router.routes if getattr(r, "path", None) not in cdn_pages
    ]
    app.docs_url = app.redoc_url = None
    # First, so that the page's own ``/static`` mount (wherever installed) does not
    # swallow ``/static/docs/...``.
    app.router.routes.insert(
        0, Mount(ASSETS_URL, app=StaticFiles(directory=ASSETS), name="docs-assets")
    )

    def offline(page: HTMLResponse) -> HTMLResponse:
        page.headers["Content-Security-Policy"] = CSP
        return page

    def url(request: Request, path: str) -> str:
        return request.scope.get("root_path", "").rstrip("/") + path

    @app.get(DOCS_URL, include_in_schema=False)
    def swagger_ui(request: Request) -> HTMLResponse:
        return offline(
            get_swagger_ui_html(
                openapi_url=url(request, app.openapi_url or "/openapi.json"),
                title=f"{app.title} — API",
                swagger_js_url=url(request, f"{ASSETS_URL}/swagger-ui-bundle.js"),
                swagger_css_url=url(request, f"{ASSETS_URL}/swagger-ui.css"),
                swagger_favicon_url=url(request, f"{ASSETS_URL}/favicon.png"),
                oauth2_redirect_url=url(request, OAUTH2_REDIRECT_URL),
                swagger_ui_parameters=SWAGGER_PARAMETERS,
            )
        )

    @app.get(OAUTH2_REDIRECT_URL, include_in_schema=False)
    def swagger_ui_redirect() -> HTMLResponse:
        return get_swagger_ui_oauth2_redirect_html()

    @app.get(REDOC_URL, include_in_schema=False)
    def redoc(request: Request) -> HTMLResponse:
        return offline(
            get_redoc_html(
                openapi_url=url(request, app.openapi_url or "/openapi.json"),
                title=f"{app.title} — API reference",
                redoc_js_url=url(request, f"{ASSETS_URL}/redoc.standalone.js"),
                redoc_favicon_url=url(request, f"{ASSETS_URL}/favicon.png"),
                with_google_fonts=False,
            )
        )
