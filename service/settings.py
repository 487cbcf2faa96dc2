"""Service settings, read once from environment variables and injected as a dependency.

| variable | default | meaning |
| --- | --- | --- |
| ``BACKHOE_MODELS_DIR`` | the repository's ``models/`` | folder of machine data files |
| ``BACKHOE_DEFAULT_MACHINE`` | ``boreks2201`` | machine used when a request names none |
| ``BACKHOE_MAX_SAMPLES`` | ``100000`` | most samples a response may hold |
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from planning.machine.catalog import default_models_dir


@dataclass(frozen=True)
class Settings:
    """Everything the service can be configured with."""

    models_dir: Path
    default_machine: str = "boreks2201"
    max_samples: int = 100_000

    @classmethod
    def from_environment(cls) -> "Settings":
        """Settings from ``BACKHOE_*`` environment variables (see the module docstring)."""
        return cls(models_dir=default_models_dir(),
                   default_machine=os.environ.get("BACKHOE_DEFAULT_MACHINE", "boreks2201"),
                   max_samples=int(os.environ.get("BACKHOE_MAX_SAMPLES", "100000")))
