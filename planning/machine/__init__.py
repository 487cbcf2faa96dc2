"""Machine models: the data type, the loader that validates a data file, and the catalog."""

from planning.machine.model import JOINTS, Body, Cylinder, Machine

__all__ = ["JOINTS", "Body", "Cylinder", "Machine"]
