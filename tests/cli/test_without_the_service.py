"""The command line runs on the application layer alone: with FastAPI, Starlette and the
``service`` package made unimportable, it still plans and simulates."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

BLOCKED = """
import importlib.abc, sys

class Blocked(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("fastapi", "starlette", "service", "uvicorn"):
            raise ImportError(f"{name} is blocked: the command line must not import it")
        return None

sys.meta_path.insert(0, Blocked())
from backhoe_cli.main import main
code = main(sys.argv[1:])
assert not [m for m in sys.modules if m.split(".")[0] in ("fastapi", "starlette", "service")]
sys.exit(code)
"""


def run(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", BLOCKED, *argv], cwd=ROOT, capture_output=True,
                          text=True, timeout=600)


def test_the_blocker_blocks():
    probe = subprocess.run([sys.executable, "-c", BLOCKED.split("from backhoe_cli")[0]
                            + "import fastapi"], cwd=ROOT, capture_output=True, text=True)
    assert probe.returncode != 0 and "fastapi is blocked" in probe.stderr


def test_plans_without_fastapi(tmp_path):
    out = tmp_path / "plan.json"
    done = run("plan", "--scenario", "paper-digging", "--method", "lspb", "--sample-time",
               "0.05", "--out", str(out))
    assert done.returncode == 0, done.stderr
    payload = json.loads(out.read_text())
    assert payload["summary"]["method"] == "lspb" and payload["summary"]["scenario"] == \
        "paper-digging"
    assert payload["t"][-1] == payload["summary"]["duration"] > 0


def test_simulates_and_reports_errors_without_fastapi():
    done = run("simulate", "--scenario", "paper-levelling", "--method", "quintic",
               "--sample-time", "0.05")
    assert done.returncode == 0, done.stderr
    refused = run("plan", "--scenario", "paper-digging", "--duration", "0.01")
    assert refused.returncode == 2 and "duration" in refused.stderr
