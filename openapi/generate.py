"""Write the app's OpenAPI schema to openapi/openapi.json (run after changing any schema).

    python -m openapi.generate          # or: make openapi
"""

from __future__ import annotations

import json
from pathlib import Path

from service.app import app

TARGET = Path(__file__).resolve().parent / "openapi.json"


def render() -> str:
    """The spec as committed: sorted keys, two-space indent, trailing newline."""
    return json.dumps(app.openapi(), indent=2, sort_keys=True) + "\n"


if __name__ == "__main__":
    TARGET.write_text(render())
    print(f"wrote {TARGET}")
