"""The web page at ``/``: plan, draw and simulate in a browser (static files in ``service/page/``).

Plain HTML, JS and SVG served by this app, no CDN, so it works offline. Kept out of the OpenAPI
spec; the middleware lets these paths through without the API key (the page sends the key the
user types with its own API calls).
"""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter
from fastapi.responses import FileResponse

from planning.errors import NotFound

PAGE_DIR = Path(__file__).resolve().parent.parent / "page"

_MEDIA_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
                ".css": "text/css; charset=utf-8", ".svg": "image/svg+xml",
                ".png": "image/png"}

router = APIRouter(include_in_schema=False)


def _file(name: str) -> FileResponse:
    path = PAGE_DIR / name
    media_type = _MEDIA_TYPES.get(path.suffix)
    # Only plain file names of this folder: no separators, no dot files, known types.
    if "/" in name or "\\" in name or name.startswith(".") or media_type is None \
            or not path.is_file():
        raise NotFound(f"no page file {name!r}", field="name", value=name)
    return FileResponse(path, media_type=media_type, headers={"Cache-Control": "no-cache"})


@router.get("/")
def index() -> FileResponse:
    return _file("index.html")


@router.get("/page/{name}")
def page_file(name: str) -> FileResponse:
    return _file(name)
