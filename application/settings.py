"""What planning and simulating answers depend on, read once from ``BACKHOE_*`` environment
variables (pydantic-settings). The service's own settings extend these (``service.settings``).

| variable | default | meaning |
| --- | --- | --- |
| ``BACKHOE_MODELS_DIR`` | unset | folder of machine data files added to the embedded ``planning/models/`` (same id: replaces it) |
| ``BACKHOE_DEFAULT_MACHINE`` | ``boreks2201`` | machine used when a request names none |
| ``BACKHOE_MAX_SAMPLES`` | ``100000`` | most samples an answer may hold (at least 2) |
| ``BACKHOE_PLAN_BUDGET_S`` | ``10`` | wall-time budget of one plan, s (1 to 3,600) |
| ``BACKHOE_SIMULATION_BUDGET_S`` | ``30`` | wall-time budget of one simulation, s (1 to 3,600) |
"""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, ValidationError
from pydantic_settings import BaseSettings, SettingsConfigDict

from planning.machine.catalog import default_models_dir
from planning.planners.problem import DEFAULT_MAX_SAMPLES

PREFIX = "BACKHOE_"
MAX_BUDGET_S = 3600.0
"""s: the longest wall-time budget a plan or a simulation may be given."""


class ApplicationSettings(BaseSettings):
    """The settings answers depend on (``BACKHOE_`` + the field name, upper case)."""

    model_config = SettingsConfigDict(env_prefix=PREFIX, frozen=True, extra="forbid")

    models_dir: Path = Field(default_factory=default_models_dir)
    default_machine: str = "boreks2201"
    max_samples: int = Field(DEFAULT_MAX_SAMPLES, ge=2)
    plan_budget_s: float = Field(10.0, ge=1.0, le=MAX_BUDGET_S)
    simulation_budget_s: float = Field(30.0, ge=1.0, le=MAX_BUDGET_S)

    @classmethod
    def from_environment(cls, **overrides):
        """Settings from ``BACKHOE_*`` environment variables; ``overrides`` (field values) win.

        Raises ``ValueError`` naming each variable that does not parse or is out of range."""
        try:
            return cls(**overrides)
        except ValidationError as error:
            raise ValueError("; ".join(_named(item) for item in error.errors())) from None

    def replace(self, **changes):
        """A copy with ``changes`` (validated like the environment)."""
        return type(self).from_environment(**{**self.model_dump(), **changes})


def _named(item: dict) -> str:
    name = PREFIX + ".".join(str(part) for part in item["loc"][:1]).upper()
    return f"{name}={str(item.get('input'))[:100]!r}: {item['msg']}"
