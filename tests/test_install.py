"""The package as a user gets it: the wheel, installed into a fresh venv, run from elsewhere.

The venv sees this interpreter's site-packages for the dependencies (a ``.pth`` line), and the
wheel is installed into it with ``--no-deps``; the test checks that the code it runs is the
installed copy, not this checkout.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SOURCES = ("pyproject.toml", "README.md", "planning", "application", "service", "backhoe_cli")
"""What the wheel is built from (the Dockerfile copies the same)."""
IGNORED = shutil.ignore_patterns("__pycache__", "*.egg-info")


def _run(*argv, cwd: Path, env: dict | None = None, timeout: float = 120) -> str:
    done = subprocess.run([str(a) for a in argv], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout)
    assert done.returncode == 0, f"{argv} failed ({done.returncode}):\n{done.stdout}\n{done.stderr}"
    return done.stdout


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> tuple[Path, Path]:
    """(the wheel, the venv it is installed in)."""
    root = tmp_path_factory.mktemp("install")
    source = root / "source"  # a copy: the build writes build/ and *.egg-info where it runs
    source.mkdir()
    for name in SOURCES:
        if (REPO / name).is_dir():
            shutil.copytree(REPO / name, source / name, ignore=IGNORED)
        else:
            shutil.copy(REPO / name, source / name)
    _run(sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", root / "dist", source,
         cwd=root)
    wheel = next((root / "dist").glob("backhoe_planner-*.whl"))
    venv = root / "venv"
    _run(sys.executable, "-m", "venv", "--without-pip", venv, cwd=root)
    python = venv / "bin" / "python"
    purelib = Path(_run(python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])",
                        cwd=root).strip())
    deps = sysconfig.get_paths()["purelib"]
    (purelib / "_backhoe_test_deps.pth").write_text(f"import site; site.addsitedir({deps!r})\n")
    _run(sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "-q", wheel,
         cwd=root)
    return wheel, venv


def test_the_wheel_holds_the_models_and_no_generic_top_level_cli(installed):
    wheel, _ = installed
    names = zipfile.ZipFile(wheel).namelist()
    assert "planning/models/boreks2201.toml" in names
    assert "planning/models/boreks2201.urdf" in names
    assert "service/page/index.html" in names
    assert "application/scenarios.toml" in names
    assert not any(name.startswith("cli/") for name in names)
    assert any(name.startswith("backhoe_cli/") for name in names)


def test_installed_package_plans_from_another_directory(installed, tmp_path):
    _, venv = installed
    env = {k: v for k, v in os.environ.items() if not k.startswith("BACKHOE_")}
    where = _run(venv / "bin" / "python", "-c",
                 "import planning, application, service, backhoe_cli; "
                 "print(planning.__file__, application.__file__, service.__file__, "
                 "backhoe_cli.__file__)",
                 cwd=tmp_path, env=env)
    assert all(Path(p).is_relative_to(venv) for p in where.split()), where
    out = _run(venv / "bin" / "backhoe", "plan", "--scenario", "paper-digging",
               "--sample-time", "0.05", cwd=tmp_path, env=env)
    assert "plan: paper-digging on boreks2201" in out
    # The service starts and plans on the embedded model; a models folder adds a machine.
    extra = tmp_path / "models"
    extra.mkdir()
    source = (REPO / "planning" / "models" / "boreks2201.toml").read_text()
    (extra / "copy.toml").write_text(source.replace('id = "boreks2201"', 'id = "copy"'))
    script = (
        "from fastapi.testclient import TestClient\n"
        "from service.app import create_app\n"
        "with TestClient(create_app()) as client:\n"
        "    print(sorted(m['id'] for m in client.get('/machines').json()))\n"
        "    answer = client.post('/plan', json={'scenario': 'paper-digging', 'sample_time': 0.05,"
        " 'machine': 'copy'})\n"
        "    print(answer.status_code, answer.json()['machine'])\n")
    out = _run(venv / "bin" / "python", "-c", script, cwd=tmp_path,
               # a budget above the worker processes' start on a loaded machine
               env=env | {"BACKHOE_MODELS_DIR": str(extra), "BACKHOE_WARM_UP": "0",
                          "BACKHOE_PLAN_BUDGET_S": "120", "BACKHOE_LOG_LEVEL": "warning"})
    assert out.split("\n")[:2] == ["['boreks2201', 'copy']", "200 copy"], out
