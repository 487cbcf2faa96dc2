"""A real uvicorn server and Debian's Chromium (driven by Playwright) for the page tests."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tests.live_server import live_server

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync"]
ARTIFACTS = Path(__file__).resolve().parent / "artifacts"
API_KEY = "browser-test-key"


@pytest.fixture(scope="session")
def server():
    """The app under uvicorn in a subprocess, with an API key; yields its base URL. The page is
    under test, not the budgets: generous ones, so a loaded machine (worker processes starting on
    the first heavy plan) cannot turn a plan into a 503."""
    with live_server("/healthz", {"BACKHOE_WARM_UP": "0", "BACKHOE_LOG_LEVEL": "warning",
                                  "BACKHOE_API_KEY": API_KEY, "BACKHOE_PLAN_BUDGET_S": "120",
                                  "BACKHOE_SIMULATION_BUDGET_S": "300"}) as url:
        yield url


@pytest.fixture()
def browser():
    # Function scope: Playwright's sync API keeps an event loop running in this thread while it
    # is started, which other tests' TestClient (anyio) refuses to run under.
    if not os.access(CHROMIUM, os.X_OK):
        pytest.fail(f"Chromium is missing ({CHROMIUM}): `make test` installs it "
                    "(scripts/install-browser: apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            yield chromium
        finally:
            chromium.close()


@pytest.fixture()
def page(browser):
    # Playwright's wait_for_function evaluates its predicate with eval, which the page's CSP
    # forbids; test_csp.py checks the page under its CSP.
    context = browser.new_context(viewport={"width": 1600, "height": 1000}, bypass_csp=True)
    page = context.new_page()
    problems: list[str] = []
    page.on("pageerror", lambda exc: problems.append(f"page error: {exc}"))
    page.on("console", lambda message: problems.append(f"console {message.type}: {message.text}")
            if message.type == "error" else None)
    page.problems = problems
    try:
        yield page
    finally:
        context.close()
