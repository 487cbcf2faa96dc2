"""The README's examples, run: every ``curl`` against a real server, every Python block in process.

A ``sh`` block's ``curl`` is sent as written (method, headers, body; the host and port are the
live server's); its status must be 200 or the ``# → NNN`` written after it. The next ``json``
block, if any comes before the next ``sh`` block, is the answer shortened: ``...`` stands for
elided list items, object members or a value, objects may hold fewer members than the answer,
``...`` in a string stands for any text, and numbers agree to the digits shown. A ``text`` block
is lines, each a prefix (up to ``...``) of an answer line, in order.
"""

from __future__ import annotations

import json
import math
import re
import shlex
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from tests.live_server import live_server

README = Path(__file__).resolve().parents[1] / "README.md"
BASE = "http://127.0.0.1:8000"
ANY = "\u2026"
"""What an elision ``...`` becomes: any value, or a gap in a list."""

BLOCK = re.compile(r"^```(\w+)[^\n]*\n(.*?)^```", re.S | re.M)


def blocks(text: str) -> list[tuple[str, str]]:
    """(language, body) of every fenced block, in order."""
    return [(m.group(1), m.group(2)) for m in BLOCK.finditer(text)]


def shell_lines(body: str) -> list[str]:
    """The command lines of a shell block: continuations joined, newlines in quotes kept."""
    lines, current, quote = [], [], None
    for c in body.replace("\\\n", " "):
        if quote:
            quote = None if c == quote else quote
        elif c in "'\"":
            quote = c
        elif c == "\n":
            lines.append("".join(current))
            current = []
            continue
        current.append(c)
    return [line for line in [*lines, "".join(current)] if line.strip()]


def curl_examples(text: str) -> list[tuple[str, str | None, str | None]]:
    """(curl command, answer language, answer) for every curl of the README."""
    found, listed = [], blocks(text)
    for k, (language, body) in enumerate(listed):
        if language != "sh" or "curl " not in body:
            continue
        commands = [c for c in shell_lines(body) if c.startswith("curl ")]
        answer = listed[k + 1] if k + 1 < len(listed) and listed[k + 1][0] != "sh" else None
        for index, command in enumerate(commands):
            last = index == len(commands) - 1
            found.append((command, *(answer if last and answer else (None, None))))
    return found


def request_of(command: str, base: str) -> tuple[urllib.request.Request, int]:
    """The request a curl command line sends, and the status it expects."""
    status = re.search(r"#\s*→\s*(\d{3})", command)
    words = shlex.split(command, comments=True)
    method, headers, data, url = "GET", {}, None, None
    it = iter(words[1:])
    for word in it:
        if word == "-X":
            method = next(it)
        elif word == "-H":
            name, _, value = next(it).partition(":")
            headers[name.strip()] = value.strip()
        elif word == "-d":
            data = next(it).encode()
            method = "POST" if method == "GET" else method
        elif word in ("-o", ">"):
            next(it)
        elif word.startswith("http"):
            url = word.replace(BASE, base)
        elif word != "-s":
            raise AssertionError(f"curl option {word!r} is not understood by this test: {command}")
    assert url, command
    return (urllib.request.Request(url, data=data, headers=headers, method=method),
            int(status.group(1)) if status else 200)


def shortened(text: str):
    """The README's shortened JSON as a value, each ``...`` an ``ANY`` (dropped in objects)."""
    out, stack, in_string, i = [], [], False, 0
    while i < len(text):
        c = text[i]
        if in_string:
            out.append(c)
            if c == "\\":
                out.append(text[i + 1])
                i += 1
            elif c == '"':
                in_string = False
        elif text.startswith("...", i):
            previous = "".join(out).rstrip()[-1:]
            if previous == ":" or stack[-1:] == ["["]:
                out.append(json.dumps(ANY))
            i += 3
            continue
        else:
            in_string = c == '"'
            if c in "[{":
                stack.append(c)
            elif c in "]}":
                stack.pop()
            out.append(c)
        i += 1
    cleaned = re.sub(r",(\s*[}\]])", r"\1", re.sub(r"([{,])(\s*,)+", r"\1", "".join(out)))
    return json.loads(cleaned)


def digits(number: float, text: str) -> float:
    """Half a unit of the last digit ``number`` is written with in ``text``."""
    match = re.search(r"-?\d+\.(\d+)", text)
    return 0.5 * 10.0 ** -len(match.group(1)) if match else 0.5


def matches(shown, actual, where: str = "answer") -> None:
    """Assert the README's shortened ``shown`` describes ``actual``."""
    if shown == ANY:
        return
    if isinstance(shown, dict):
        assert isinstance(actual, dict), f"{where}: {actual!r} is not an object"
        for key, value in shown.items():
            assert key in actual, f"{where}: no {key!r} in {sorted(actual)}"
            matches(value, actual[key], f"{where}.{key}")
    elif isinstance(shown, list):
        assert isinstance(actual, list), f"{where}: {actual!r} is not a list"
        if ANY in shown:
            head, tail = shown[:shown.index(ANY)], shown[len(shown) - shown[::-1].index(ANY):]
            assert len(actual) >= len(head) + len(tail), f"{where}: {len(actual)} items"
            pairs = list(zip(head, actual)) + list(zip(tail, actual[len(actual) - len(tail):]))
        else:
            assert len(shown) == len(actual), f"{where}: {len(actual)} items, {len(shown)} shown"
            pairs = list(zip(shown, actual))
        for k, (a, b) in enumerate(pairs):
            matches(a, b, f"{where}[{k}]")
    elif isinstance(shown, str):
        if "..." in shown:
            pattern = ".*".join(map(re.escape, shown.split("...")))
            assert isinstance(actual, str) and re.fullmatch(pattern, actual, re.S), (
                f"{where}: {actual!r} is not {shown!r}")
        else:
            assert shown == actual, f"{where}: {actual!r} != {shown!r}"
    elif isinstance(shown, bool) or shown is None:
        assert shown is actual, f"{where}: {actual!r} != {shown!r}"
    else:
        assert isinstance(actual, (int, float)) and not isinstance(actual, bool), where
        tolerance = digits(shown, repr(shown)) if isinstance(shown, float) else 0.0
        assert math.isclose(shown, actual, abs_tol=tolerance + 1e-12), (
            f"{where}: {actual!r} != {shown!r}")


TEXT = README.read_text()
EXAMPLES = curl_examples(TEXT)


@pytest.fixture(scope="module")
def server():
    # The README is under test, not the budgets: generous ones, so a loaded machine (worker
    # processes starting, kernels compiling on first use) cannot turn an example into a 503.
    with live_server(env={"BACKHOE_LOG_LEVEL": "warning", "BACKHOE_WARM_UP": "0",
                          "BACKHOE_PLAN_BUDGET_S": "120",
                          "BACKHOE_SIMULATION_BUDGET_S": "300"}) as url:
        yield url


def test_the_readme_has_a_curl_for_every_endpoint():
    spec = json.loads((README.parent / "openapi" / "openapi.json").read_text())
    endpoints = {path.replace("{machine_id}", "boreks2201") for path in spec["paths"]}
    curled = {re.sub(r"^http://[^/]+", "", request_of(c, BASE)[0].full_url).split("?")[0]
              for c, _, _ in EXAMPLES}
    assert endpoints - curled == set()


@pytest.mark.parametrize("command, language, answer", EXAMPLES,
                         ids=[c[:70] for c, _, _ in EXAMPLES])
def test_every_curl_example_answers_as_shown(server, command, language, answer):
    request, status = request_of(command, server)
    try:
        with urllib.request.urlopen(request, timeout=600) as response:
            code, body = response.status, response.read().decode()
    except urllib.error.HTTPError as error:
        code, body = error.code, error.read().decode()
    assert code == status, f"{command}\n-> {code}: {body[:500]}"
    if language == "json":
        matches(shortened(answer), json.loads(body))
    elif language in ("text", "csv"):
        lines = iter(body.splitlines())
        for line in answer.strip().splitlines():
            prefix = line.split("...")[0].rstrip()
            assert any(actual.startswith(prefix) for actual in lines), f"no line {prefix!r}"


def test_the_shortened_answer_format_is_strict():
    # The matcher itself: a wrong number, key or length is caught.
    shown = shortened('{"t": [0.0, 0.3, ..., 1.1648], "summary": {"method": "quin...c", ...}}')
    matches(shown, {"t": [0.0, 0.3, 0.6, 1.16482], "summary": {"method": "quintic", "x": 1}})
    for wrong in ({"t": [0.0, 0.3, 0.6, 1.1660], "summary": {"method": "quintic"}},
                  {"t": [0.0, 0.3, 1.1648], "summary": {"method": "lspb"}},
                  {"t": [0.0, 1.1648], "summary": {"method": "quintic"}},
                  {"t": [0.0, 0.3, 1.1648], "summary": {"method": "quintics"}},
                  {"t": [0.0, 0.3, 1.1648]}):
        with pytest.raises(AssertionError):
            matches(shown, wrong)


@pytest.mark.parametrize("code", [b for lang, b in blocks(TEXT) if lang == "python"])
def test_every_python_example_runs(code):
    exec(compile(code, "README.md", "exec"), {"__name__": "readme"})
