"""Named request presets (``scenarios.toml``): the paper's digging and levelling cases."""

from __future__ import annotations

import tomllib
from functools import lru_cache
from pathlib import Path

from planning.errors import NotFound

SCENARIOS_FILE = Path(__file__).with_name("scenarios.toml")


class UnknownScenario(NotFound):
    """No scenario of that name (a 404, like an unknown machine)."""


@lru_cache(maxsize=1)
def scenarios() -> dict[str, dict]:
    """name -> {"description", "request"} as in the file."""
    return tomllib.loads(SCENARIOS_FILE.read_text())


def scenario_request(name: str) -> dict:
    """The request body of scenario ``name``; ``UnknownScenario`` naming the known ones."""
    known = scenarios()
    if name not in known:
        raise UnknownScenario(f"unknown scenario '{name}'; known: {sorted(known)}",
                              field="scenario", value=name, limit=sorted(known))
    return known[name]["request"]
