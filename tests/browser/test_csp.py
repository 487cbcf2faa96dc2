"""The web page under its own Content-Security-Policy: it loads, plans and draws with nothing
blocked (the other page tests bypass the CSP, which Playwright's predicates need)."""

from __future__ import annotations

import time

from tests.browser.conftest import API_KEY


def _until(page, expression: str, seconds: float = 60.0) -> None:
    """Poll ``expression`` with page.evaluate (CDP, not eval in the page) until it is true."""
    deadline = time.monotonic() + seconds
    while not page.evaluate(expression):
        assert time.monotonic() < deadline, expression
        time.sleep(0.1)


def test_the_page_works_under_its_content_security_policy(browser, server):
    context = browser.new_context(viewport={"width": 1600, "height": 1000})
    page = context.new_page()
    problems: list[str] = []
    page.on("console", lambda message: problems.append(message.text)
            if message.type == "error" else None)
    try:
        answer = page.goto(server + "/")
        assert "frame-ancestors 'none'" in answer.headers["content-security-policy"]
        page.fill("#api-key", API_KEY)
        page.press("#api-key", "Enter")
        _until(page, "() => document.querySelectorAll('#scenario option').length >= 2")
        page.select_option("#scenario", "paper-digging")
        for method in ("lspb", "toppra", "min_jerk"):
            page.uncheck(f"#method-{method}")
        page.check("#method-quintic")
        done = page.evaluate("() => document.body.dataset.done")
        page.click("#plan-button")
        _until(page, f"() => document.body.dataset.done !== '{done}'")
        assert page.is_hidden("#error"), page.inner_text("#error")
        assert page.evaluate("() => document.querySelectorAll('#arm circle.pin').length") > 5
        assert not [p for p in problems if "Content Security Policy" in p
                    or "Refused" in p], problems
    finally:
        context.close()
