"""The machines a process knows: every ``*.toml`` in a models folder, each loaded once."""

from __future__ import annotations

import os
import threading
from pathlib import Path

from planning.errors import UnknownMachine
from planning.machine.loading import load_machine
from planning.machine.model import Machine

DEFAULT_MODELS_DIR = Path(__file__).resolve().parents[2] / "models"
"""The repository's ``models/`` folder (override with ``BACKHOE_MODELS_DIR``)."""


def default_models_dir() -> Path:
    """``$BACKHOE_MODELS_DIR`` if set, else the repository's ``models/``."""
    return Path(os.environ.get("BACKHOE_MODELS_DIR", DEFAULT_MODELS_DIR))


class MachineCatalog:
    """Machines by id, loaded lazily from ``models_dir`` and kept for the life of the catalog."""

    def __init__(self, models_dir: str | Path | None = None) -> None:
        self.models_dir = Path(models_dir) if models_dir is not None else default_models_dir()
        self._machines: dict[str, Machine] = {}
        self._lock = threading.Lock()

    def ids(self) -> list[str]:
        """Ids of the machines on disk, sorted."""
        return sorted(p.stem for p in self.models_dir.glob("*.toml"))

    def get(self, machine_id: str) -> Machine:
        """The machine ``machine_id``; ``UnknownMachine`` (naming the known ids) if there is none."""
        with self._lock:
            if machine_id not in self._machines:
                if machine_id not in self.ids():
                    raise UnknownMachine(f"unknown machine '{machine_id}'; known: {self.ids()}",
                                         field="machine", value=machine_id, limit=self.ids())
                self._machines[machine_id] = load_machine(self.models_dir / f"{machine_id}.toml")
            return self._machines[machine_id]
