"""Interactive API docs, ``/docs`` (Swagger UI) and ``/redoc`` (ReDoc), from packaged files.

FastAPI's own pages load Swagger UI and ReDoc from a CDN (and ReDoc's fonts from Google), so they
are blank offline. The same pages here take their scripts, styles and icon from the
``fastapi-offline`` package's ``static/`` folder, served at ``/docs-assets/``, and a
Content-Security-Policy keeps the browser on this host (ReDoc's sidebar otherwise fetches its
logo from cdn.redoc.ly; blocked, the logo hides itself). Kept out of the OpenAPI spec.
"""

from __future__ import annotations

from pathlib import Path

import fastapi_offline
from fastapi import APIRouter, Request
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse

from planning.errors import NotFound

ASSETS_DIR = Path(fastapi_offline.__file__).resolve().parent / "static"
ASSETS_URL = "/docs-assets"
ASSETS = {"swagger-ui-bundle.js": "text/javascript; charset=utf-8",
          "swagger-ui.css": "text/css; charset=utf-8",
          "redoc.standalone.js": "text/javascript; charset=utf-8",
          "favicon.png": "image/png"}
"""The files the two pages use, by name, with their media types."""

SAME_HOST_ONLY = ("default-src 'self'; script-src 'self' 'unsafe-inline'; "
                  "style-src 'self' 'unsafe-inline'; img-src 'self' data:; "
                  "worker-src 'self' blob:; font-src 'self' data:")
"""The pages' Content-Security-Policy: everything from this host (their inline start-up script
and styles included), nothing from elsewhere."""

router = APIRouter(include_in_schema=False)


def _same_host_only(page: HTMLResponse) -> HTMLResponse:
    page.headers["Content-Security-Policy"] = SAME_HOST_ONLY
    return page


def _urls(request: Request) -> tuple[str, str]:
    """(the spec's URL, the assets' URL) under the app's root path."""
    root = request.scope.get("root_path", "")
    return f"{root}{request.app.openapi_url}", f"{root}{ASSETS_URL}"


@router.get("/docs")
def swagger_ui(request: Request) -> HTMLResponse:
    spec, assets = _urls(request)
    return _same_host_only(get_swagger_ui_html(openapi_url=spec, title=f"{request.app.title} - Swagger UI",
                               swagger_js_url=f"{assets}/swagger-ui-bundle.js",
                               swagger_css_url=f"{assets}/swagger-ui.css",
                               swagger_favicon_url=f"{assets}/favicon.png"))


@router.get("/redoc")
def redoc(request: Request) -> HTMLResponse:
    spec, assets = _urls(request)
    return _same_host_only(get_redoc_html(openapi_url=spec, title=f"{request.app.title} - ReDoc",
                          redoc_js_url=f"{assets}/redoc.standalone.js",
                          redoc_favicon_url=f"{assets}/favicon.png", with_google_fonts=False))


@router.get(ASSETS_URL + "/{name}")
def asset(name: str) -> FileResponse:
    if name not in ASSETS:
        raise NotFound(f"no docs asset {name!r}", field="name", value=name,
                       limit=sorted(ASSETS))
    return FileResponse(ASSETS_DIR / name, media_type=ASSETS[name],
                        headers={"Cache-Control": "public, max-age=86400"})
