"""``/docs`` (Swagger UI) and ``/redoc`` (ReDoc) render in headless Chromium with every request
to another host blocked: their scripts, styles and icon are served by the app itself."""

from __future__ import annotations

import json
import urllib.request

import pytest

from tests.live_server import live_server


@pytest.fixture(scope="module")
def open_server():
    """A server without an API key (the docs pages fetch the spec without one)."""
    with live_server("/healthz", {"BACKHOE_WARM_UP": "0", "BACKHOE_LOG_LEVEL": "warning"}) as url:
        yield url


@pytest.fixture()
def offline(browser, open_server):
    """A browser page that may reach the server only; (page, the requests it made elsewhere)."""
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    elsewhere: list[str] = []

    def route(request_route):
        if request_route.request.url.startswith(open_server):
            request_route.continue_()
        else:
            elsewhere.append(request_route.request.url)
            request_route.abort()

    context.route("**/*", route)
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    try:
        yield page, elsewhere, errors
    finally:
        context.close()


def _operations(url: str) -> list[tuple[str, str]]:
    with urllib.request.urlopen(url + "/openapi.json", timeout=30) as response:
        spec = json.loads(response.read())
    return [(method.upper(), path) for path, item in spec["paths"].items() for method in item]


def test_swagger_ui_renders_every_operation_offline(offline, open_server):
    page, elsewhere, errors = offline
    page.goto(open_server + "/docs")
    operations = _operations(open_server)
    # a locator, not wait_for_function: its polling evaluates with eval, which the docs' CSP
    # forbids once the first check fails (a loaded machine)
    page.locator(".opblock").nth(len(operations) - 1).wait_for(state="attached", timeout=30_000)
    shown = page.evaluate("""() => [...document.querySelectorAll('.opblock')].map((b) => [
        b.querySelector('.opblock-summary-method').textContent.trim(),
        b.querySelector('.opblock-summary-path').getAttribute('data-path')])""")
    assert sorted(map(tuple, shown)) == sorted(operations)
    assert page.title() == "backhoe-planner - Swagger UI"
    assert elsewhere == [] and errors == []


def test_redoc_renders_every_operation_offline(offline, open_server):
    page, elsewhere, errors = offline
    page.goto(open_server + "/redoc")
    operations = _operations(open_server)
    page.wait_for_selector("h2", timeout=30_000)
    text = page.inner_text("body")
    for method, path in operations:
        assert path in text, path
    assert "SI units throughout" in text  # the app's description, from the spec
    assert elsewhere == [] and errors == []
