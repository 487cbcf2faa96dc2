"""The web page at ``/`` in a real headless Chromium against a real server.

One walk through the page: no key, then the key; plan one method and check the arm (drawn to
scale from the server's pins, moving with the time slider), the tooth path and the nine rod plots
with their limit lines; compare two methods; simulate; download CSV and JointTrajectory files; a
too-short duration shown as an error.
Screenshots go to ``tests/browser/artifacts/``.
"""

from __future__ import annotations

import json
import math
import re
import urllib.request
from pathlib import Path

from tests.browser.conftest import API_KEY, ARTIFACTS

JOINTS = ("boom", "stick", "bucket")
PINS = {"O1", "A1", "A2", "O2", "B1", "B2", "O3", "C1", "C2", "C3", "C4"}


def _get(url: str, key: str | None = None):
    request = urllib.request.Request(url, headers={"X-API-Key": key} if key else {})
    with urllib.request.urlopen(request, timeout=30) as response:
        return response.status, response.headers.get("content-type", ""), response.read()


def _post(url: str, body: dict) -> dict:
    request = urllib.request.Request(url, data=json.dumps(body).encode(), method="POST",
                                     headers={"Content-Type": "application/json",
                                              "X-API-Key": API_KEY})
    with urllib.request.urlopen(request, timeout=30) as response:
        return json.loads(response.read())


def _act(page, selector: str, timeout: float = 120_000) -> None:
    """Click and wait until the page reports the action finished (``body[data-done]``)."""
    done = page.evaluate("document.body.dataset.done")
    page.click(selector)
    page.wait_for_function(f"document.body.dataset.done !== '{done}'", timeout=timeout)


def _set_time(page, t: float) -> None:
    page.eval_on_selector("#time-slider", """(slider, t) => {
        slider.value = String(t); slider.dispatchEvent(new Event('input', {bubbles: true}));
    }""", t)


def _arm(page) -> dict:
    return page.evaluate("""() => {
        const attr = (sel, name) => document.querySelector(sel).getAttribute(name);
        const pins = {};
        for (const c of document.querySelectorAll('#arm circle.pin')) {
            pins[c.dataset.pin] = [Number(c.getAttribute('cx')), Number(c.getAttribute('cy'))];
        }
        const bar = document.querySelector('#scale-bar line');
        return {
            boom: attr('#arm-boom', 'points'), stick: attr('#arm-stick', 'points'),
            bucket: attr('#arm-bucket', 'd'),
            cylinders: ['boom', 'stick', 'bucket'].map((j) => [
                attr(`#cyl-${j}-rod`, 'x1'), attr(`#cyl-${j}-rod`, 'y1'),
                attr(`#cyl-${j}-rod`, 'x2'), attr(`#cyl-${j}-rod`, 'y2')].map(Number)),
            rocker: ['x1', 'y1', 'x2', 'y2'].map((a) => Number(attr('#arm-rocker', a))),
            link: ['x1', 'y1', 'x2', 'y2'].map((a) => Number(attr('#arm-link', a))),
            pins,
            metre: Number(bar.getAttribute('x2')) - Number(bar.getAttribute('x1')),
            trace: document.querySelector('.tip-trace').getAttribute('d'),
            cursor: Number(document.querySelector('#plot-velocity-stick .cursor').getAttribute('x1')),
        };
    }""")


def _plots(page, selector: str) -> dict:
    """Per plot: title, axis labels, and per series its stroke and number of path vertices."""
    return page.evaluate("""(selector) => {
        const out = {};
        for (const svg of document.querySelectorAll(selector + ' svg.plot')) {
            out[svg.id] = {
                title: svg.dataset.title,
                labels: [...svg.querySelectorAll('text.label')].map((t) => t.textContent),
                series: [...svg.querySelectorAll('path.series')].map((p) => ({
                    label: p.dataset.label, stroke: p.getAttribute('stroke'),
                    vertices: (p.getAttribute('d').match(/[ML]/g) || []).length})),
                limits: [...svg.querySelectorAll('line.speed-limit')].map((l) => Number(l.dataset.value)),
                cursor: !!svg.querySelector('line.cursor'),
            };
        }
        return out;
    }""", selector)


def _distance(a, b) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def _check_workspace(page, server: str, bucket_angle: float) -> None:
    """The green region is the service's workspace at the shown bucket angle, and the tooth
    tip drawn lies inside it."""
    psi = round(bucket_angle / 0.02) * 0.02
    page.wait_for_function(f"Math.abs(Number(document.querySelector('#workspace').dataset"
                           f".bucketAngle) - {psi}) < 1e-9")
    answer = json.loads(_get(f"{server}/machines/boreks2201/workspace?bucket_angle={psi:.2f}",
                             API_KEY)[2])
    drawn = page.evaluate("""() => {
        const node = document.querySelector('#workspace');
        const tip = document.querySelector('#arm-tip');
        const point = new DOMPoint(Number(tip.getAttribute('cx')), Number(tip.getAttribute('cy')));
        return {vertices: (node.getAttribute('d').match(/[ML]/g) || []).length,
                pieces: (node.getAttribute('d').match(/M/g) || []).length,
                inside: node.isPointInFill(point)};
    }""")
    assert drawn["vertices"] == sum(len(o["x"]) for o in answer["outlines"]) > 100
    assert drawn["pieces"] == len(answer["outlines"]) >= 1
    assert drawn["inside"]


def _check_axis_labels_on_top(page) -> None:
    """Every metre label of the arm view is the topmost thing at its centre."""
    hidden = page.evaluate("""() => {
        const out = [];
        for (const label of document.querySelectorAll('#axis-labels text')) {
            label.style.pointerEvents = 'bounding-box';
            const box = label.getBoundingClientRect();
            const top = document.elementFromPoint(box.x + box.width / 2, box.y + box.height / 2);
            if (top !== label) out.push(label.textContent);
        }
        return out;
    }""")
    assert hidden == []


def test_page_files_are_open_and_out_of_the_spec():
    """Without a browser: the page and its files need no key, the API still does, only the
    page's own files are served, and none of it is in the OpenAPI spec."""

    from fastapi.testclient import TestClient

    from service.app import create_app
    from service.settings import Settings

    settings = Settings.from_environment(warm_up=False, api_key="k")
    with TestClient(create_app(settings)) as client:
        index = client.get("/")
        assert index.status_code == 200 and index.headers["content-type"].startswith("text/html")
        assert '<script src="/page/app.js">' in index.text
        for name, kind in (("app.js", "text/javascript"), ("style.css", "text/css"),
                           ("index.html", "text/html")):
            response = client.get(f"/page/{name}")
            assert response.status_code == 200 and response.headers["content-type"].startswith(kind)
        assert "https://" not in client.get("/page/app.js").text + index.text  # no CDN
        for name in ("nothing.js", ".hidden.js", "%2e%2e%2fapp.py", "..%2fapp.py"):
            response = client.get(f"/page/{name}")
            assert response.status_code == 404, name
            assert response.json()["error"]["code"] == "not_found"
        assert client.get("/machines").status_code == 401
        assert client.get("/openapi.json").status_code == 401
        spec = client.get("/openapi.json", headers={"X-API-Key": "k"}).json()
        assert "/" not in spec["paths"] and not any(p.startswith("/page") for p in spec["paths"])


def test_page_plans_draws_compares_simulates_and_shows_errors(server, page):
    ARTIFACTS.mkdir(exist_ok=True)
    requests: list[str] = []
    page.on("request", lambda request: requests.append(request.url))

    # The page and its files need no key; the API does.
    for path in ("/", "/page/app.js", "/page/style.css"):
        status, _, _ = _get(server + path)
        assert status == 200, path
    assert _get(server + "/page/app.js")[1].startswith("text/javascript")
    spec = json.loads(_get(server + "/openapi.json", API_KEY)[2])
    assert "/" not in spec["paths"] and not any(p.startswith("/page") for p in spec["paths"])

    page.goto(server + "/")
    page.wait_for_function("document.querySelector('#error').hidden === false")
    error = page.inner_text("#error")
    assert "401" in error and "unauthorized" in error and "X-API-Key" in error, error

    page.fill("#api-key", API_KEY)
    page.press("#api-key", "Enter")
    page.wait_for_function("document.querySelectorAll('#scenario option').length >= 2")
    assert page.is_hidden("#error")
    page.select_option("#scenario", "paper-digging")
    assert "parabolic" in page.inner_text("#scenario-description")

    # One method: toppra.
    for method in ("quintic", "lspb", "min_jerk"):
        page.uncheck(f"#method-{method}")
    page.check("#method-toppra")
    _act(page, "#plan-button")
    assert page.is_hidden("#error"), page.inner_text("#error")
    expected = _post(server + "/plan", {"scenario": "paper-digging", "method": "toppra"})
    duration = expected["summary"]["duration"]
    cards = page.eval_on_selector_all(".plan-card", "cs => cs.map(c => [c.dataset.method, "
                                      "Number(c.querySelector('.duration').dataset.duration)])")
    assert cards == [["toppra", duration]]
    assert float(page.get_attribute("#time-slider", "max")) == duration

    plots = _plots(page, "#plan-plots")
    assert len(plots) == 9
    for quantity, unit in (("displacement", "(m)"), ("velocity", "(m/s)"),
                           ("acceleration", "(m/s²)")):
        for joint in JOINTS:
            plot = plots[f"plot-{quantity}-{joint}"]
            assert plot["labels"] == ["time t (s)", f"{quantity} {unit}"]
            assert plot["cursor"]
            assert len(plot["series"]) == 1
            # One vertex per plan sample (249 at 5 ms).
            assert plot["series"][0]["vertices"] == len(expected["t"]) > 100
            if quantity == "velocity":
                limit = expected["summary"]["cylinders"][joint]["max_speed"]
                assert sorted(plot["limits"]) == [-limit, limit] == [-0.5, 0.5]
            else:
                assert plot["limits"] == []

    # The arm: every body, cylinder, the rocker and the link, every pin; to scale.
    start = _arm(page)
    assert set(start["pins"]) == PINS | {"tip"}
    machine = json.loads(_get(server + "/machines/boreks2201", API_KEY)[2])
    boom, stick, tip = machine["segment_lengths"]
    metre = start["metre"]
    assert metre > 50
    assert abs(_distance(start["pins"]["O1"], start["pins"]["O2"]) / metre - boom) < 0.01
    assert abs(_distance(start["pins"]["O2"], start["pins"]["O3"]) / metre - stick) < 0.01
    assert abs(_distance(start["pins"]["O3"], start["pins"]["tip"]) / metre - tip) < 0.01
    assert abs(_distance(start["pins"]["C3"], start["pins"]["C2"]) / metre
               - machine["linkage"]["rocker"]) < 0.01
    assert abs(_distance(start["pins"]["C2"], start["pins"]["C4"]) / metre
               - machine["linkage"]["link"]) < 0.01
    for j, joint in enumerate(JOINTS):
        x1, y1, x2, y2 = start["cylinders"][j]
        length = expected["cylinders"][joint]["length"][0]
        assert abs(math.hypot(x2 - x1, y2 - y1) / metre - length) < 0.01, joint
    # The tooth starts where the plan starts (3.6 m, -1.1 m), with O1 as the origin.
    o1, tooth = start["pins"]["O1"], start["pins"]["tip"]
    assert abs((tooth[0] - o1[0]) / metre - expected["tip"]["x"][0]) < 0.01
    assert abs(-(tooth[1] - o1[1]) / metre - expected["tip"]["y"][0]) < 0.01
    assert page.locator(".reference-path").count() == 1
    assert len(re.findall("[ML]", page.get_attribute(".reference-path", "d"))) > 50
    _check_workspace(page, server, expected["tip"]["bucket_angle"][0])
    _check_axis_labels_on_top(page)

    _set_time(page, 0.6 * duration)
    later = _arm(page)
    shown = page.evaluate("state.plans[0].frames.bucketAngle[frameIndex(state.plans[0].frames, "
                          "state.t)]")
    _check_workspace(page, server, shown)
    _check_axis_labels_on_top(page)
    assert later["stick"] != start["stick"] and later["bucket"] != start["bucket"]
    assert later["cylinders"] != start["cylinders"] and later["link"] != start["link"]
    assert later["pins"]["O1"] == start["pins"]["O1"]  # the boom foot stays put
    assert later["cursor"] > start["cursor"]
    assert len(re.findall("[ML]", later["trace"])) > len(re.findall("[ML]", start["trace"])) + 50
    assert abs(_distance(later["pins"]["O1"], later["pins"]["O2"]) / metre - boom) < 0.01
    assert "t = " in page.inner_text("#time-readout")

    # Play moves the arm on its own.
    _set_time(page, 0)
    page.click("#play-button")
    page.wait_for_function("Number(document.querySelector('#time-slider').value) > 0.05")
    page.click("#play-button")
    assert _arm(page)["stick"] != start["stick"]

    # Compare two methods: both drawn, each a colour, durations listed.
    page.check("#method-quintic")
    _act(page, "#plan-button")
    assert page.is_hidden("#error"), page.inner_text("#error")
    cards = dict(page.eval_on_selector_all(
        ".plan-card", "cs => cs.map(c => [c.dataset.method, "
                      "Number(c.querySelector('.duration').dataset.duration)])"))
    assert set(cards) == {"quintic", "toppra"} and cards["toppra"] == duration
    assert cards["quintic"] > cards["toppra"]
    assert "quintic" in page.inner_text("#arm-legend") and "toppra" in page.inner_text("#arm-legend")
    plots = _plots(page, "#plan-plots")
    for plot in plots.values():
        assert {s["label"] for s in plot["series"]} == {"quintic", "toppra"}
        assert len({s["stroke"] for s in plot["series"]}) == 2
        assert all(s["vertices"] > 100 for s in plot["series"])
    assert page.locator(".tip-trace").count() == 2
    assert float(page.get_attribute("#time-slider", "max")) == cards["quintic"]

    # Simulate the plan shown in the arm view (quintic, the first ticked).
    assert page.is_hidden("#sim-section")
    _act(page, "#simulate-button")
    assert page.is_hidden("#error"), page.inner_text("#error")
    assert page.is_visible("#sim-section")
    sims = _plots(page, "#sim-plots")
    for joint in JOINTS:
        plot = sims[f"sim-displacement-{joint}"]
        assert [s["label"] for s in plot["series"]] == ["desired", "actual"]
        assert all(s["vertices"] > 100 for s in plot["series"])
        assert plot["labels"] == ["time t (s)", "displacement (m)"]
    assert [s["label"] for s in sims["sim-rod-errors"]["series"]] == list(JOINTS)
    assert sims["sim-rod-errors"]["labels"][1] == "desired − actual (mm)"
    assert [s["label"] for s in sims["sim-tip-errors"]["series"]] == ["x", "y"]
    rows = page.eval_on_selector_all("#sim-table tbody tr",
                                     "rs => rs.map(r => [...r.cells].map(c => c.textContent))")
    assert [r[0] for r in rows] == list(JOINTS)
    errors_mm = [float(r[1]) for r in rows]
    # (under a micrometre on the nominal plant: the valve feedforward's model is its hydraulics)
    assert all(0 <= e < 50 for e in errors_mm), errors_mm
    assert "tip peak error" in page.inner_text("#sim-summary")
    simulated_path = page.get_attribute(".simulated-tip-path", "d")
    assert len(re.findall("[ML]", simulated_path)) > 100
    assert "simulated tooth path" in page.inner_text("#arm-legend")
    page.screenshot(path=str(ARTIFACTS / "page.png"), full_page=True)

    # Downloads: the plan as CSV and as a JointTrajectory, the simulation as CSV.
    def downloaded(selector: str) -> str:
        with page.expect_download() as info:
            page.click(selector)
        return Path(info.value.path()).read_text()

    table = downloaded('.plan-card[data-method="toppra"] a[data-download="csv"]').splitlines()
    assert table[0].startswith("t [s],joints.boom.angle [rad],") and len(table) == len(expected["t"]) + 1
    assert [float(v) for v in table[1].split(",")[:2]] == [0.0, expected["joints"]["boom"]["angle"][0]]
    trajectory = json.loads(downloaded('.plan-card[data-method="toppra"] '
                                       'a[data-download="joint_trajectory"]'))
    assert trajectory["joint_names"] == list(JOINTS) and len(trajectory["points"]) == len(expected["t"])
    assert trajectory["points"][-1]["positions"] == [expected["joints"][j]["angle"][-1] for j in JOINTS]
    simulated = downloaded('#sim-summary a[data-download="csv"]').splitlines()
    assert "cylinders.stick.error [m]" in simulated[0].split(",") and len(simulated) > 100
    assert page.is_hidden("#error"), page.inner_text("#error")

    # A path of one's own survives a reload of the catalog (a new API key).
    page.select_option("#path-source", "json")
    own = '{"kind": "levelling", "start": [3.0, -1.0], "end": [1.5, -1.0], "bucket_angle": -2.4}'
    page.fill("#path-json", own)
    page.press("#api-key", "Enter")
    page.wait_for_function("document.querySelector('#status').textContent === 'Ready'")
    assert page.input_value("#path-json") == own
    page.select_option("#path-source", "scenario")

    # A duration too short: the API's error, readable, with the shortest feasible duration.
    page.fill("#duration", "0.2")
    page.uncheck("#method-quintic")
    _act(page, "#plan-button")
    assert page.is_visible("#error")
    error = page.inner_text("#error")
    assert "422" in error and "infeasible" in error and "too short" in error, error
    assert "duration" in error and f"{duration:.6g}" in error, error
    # ... and what was on screen stays: both plans, the simulation.
    cards_after = page.eval_on_selector_all(".plan-card", "cs => cs.map(c => c.dataset.method)")
    assert sorted(cards_after) == ["quintic", "toppra"]
    assert page.is_visible("#sim-section") and page.locator(".simulated-tip-path").count() == 1
    assert "Plan failed; still showing" in page.inner_text("#status")
    page.screenshot(path=str(ARTIFACTS / "page-error.png"))
    print(f"\nscreenshots: {ARTIFACTS / 'page.png'}, {ARTIFACTS / 'page-error.png'}")

    # Offline: nothing but this server was asked for anything; no script errors.
    assert requests and all(url.startswith((server, "data:", "blob:" + server)) for url in requests)
    unexpected = [p for p in page.problems if not re.search(
        r"Failed to load resource: the server responded with a status of (401|422)", p)]
    assert unexpected == []


def test_a_failed_first_plan_points_to_the_message_where_it_is(server, browser):
    """With nothing planned yet, a refused plan says where its message is: on the left in the
    wide layout, above in the narrow one."""
    for width, where in ((1600, "on the left"), (900, "above")):
        context = browser.new_context(viewport={"width": width, "height": 1000},
                                      bypass_csp=True)  # see conftest.page
        try:
            page = context.new_page()
            page.goto(server + "/")
            page.fill("#api-key", API_KEY)
            page.press("#api-key", "Enter")
            page.wait_for_function("document.querySelectorAll('#scenario option').length >= 2")
            page.select_option("#scenario", "paper-digging")
            page.fill("#duration", "0.2")
            _act(page, "#plan-button")
            assert page.is_visible("#error")
            assert page.text_content("#arm-hint") == f"No plan: see the message {where}."
        finally:
            context.close()
