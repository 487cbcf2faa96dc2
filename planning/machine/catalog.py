"""The machines a process knows: every ``*.toml`` of the embedded models and of an extra folder.

The Boreks 2201 ships inside the package (``planning/models/``, package data), so the default
machine is there after any install. ``BACKHOE_MODELS_DIR`` names a folder whose files add
machines, or replace an embedded one of the same id.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

from planning.errors import UnknownMachine
from planning.machine.loading import load_machine
from planning.machine.model import Machine

EMBEDDED_MODELS_DIR = Path(__file__).resolve().parents[1] / "models"
"""The machine files shipped inside the package: ``planning/models/``."""


def default_models_dir() -> Path:
    """``$BACKHOE_MODELS_DIR`` if set, else the embedded ``planning/models/``."""
    return Path(os.environ.get("BACKHOE_MODELS_DIR", EMBEDDED_MODELS_DIR))


class MachineCatalog:
    """Machines by id, loaded lazily and kept for the life of the catalog.

    The files are the embedded models and those of ``models_dir`` (default
    ``default_models_dir()``); a file of ``models_dir`` replaces an embedded one of the same id.
    """

    def __init__(self, models_dir: str | Path | None = None) -> None:
        self.models_dir = Path(models_dir) if models_dir is not None else default_models_dir()
        self._machines: dict[str, Machine] = {}
        self._lock = threading.Lock()

    def files(self) -> dict[str, Path]:
        """Machine id -> the data file it is loaded from."""
        found = {p.stem: p for p in EMBEDDED_MODELS_DIR.glob("*.toml")}
        found.update({p.stem: p for p in self.models_dir.glob("*.toml")})
        return found

    def ids(self) -> list[str]:
        """Ids of the machines on disk, sorted."""
        return sorted(self.files())

    def get(self, machine_id: str) -> Machine:
        """The machine ``machine_id``; ``UnknownMachine`` (naming the known ids) if there is none."""
        with self._lock:
            if machine_id not in self._machines:
                files = self.files()
                if machine_id not in files:
                    raise UnknownMachine(f"unknown machine '{machine_id}'; known: {sorted(files)}",
                                         field="machine", value=machine_id, limit=sorted(files))
                self._machines[machine_id] = load_machine(files[machine_id])
            return self._machines[machine_id]
