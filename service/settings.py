"""Service settings, read once from environment variables and injected as a dependency.

| variable | default | meaning |
| --- | --- | --- |
| ``BACKHOE_MODELS_DIR`` | unset | folder of machine data files added to the embedded ``planning/models/`` (same id: replaces it) |
| ``BACKHOE_DEFAULT_MACHINE`` | ``boreks2201`` | machine used when a request names none |
| ``BACKHOE_MAX_SAMPLES`` | ``100000`` | most samples a response may hold |
| ``BACKHOE_MAX_BODY_BYTES`` | ``2000000`` | largest request body accepted, bytes |
| ``BACKHOE_PLAN_BUDGET_S`` | ``10`` | wall-time budget of one optimisation, s |
| ``BACKHOE_SIMULATION_BUDGET_S`` | ``30`` | wall-time budget of one simulation, s |
| ``BACKHOE_CONCURRENCY`` | ``2`` | fast plans computed at once per process (optimisers and simulations: half as many); more wait |
| ``BACKHOE_API_KEY`` | unset | when set, every endpoint but ``/healthz`` needs it in ``X-API-Key`` |
| ``BACKHOE_CORS_ORIGINS`` | unset | comma-separated origins allowed by CORS (closed when unset) |
| ``BACKHOE_LOG_LEVEL`` | ``info`` | level of the JSON request log (``warning`` silences it) |
| ``BACKHOE_WARM_UP`` | ``1`` | build the min-jerk solvers in the worker processes at start-up (``0``: on first use) |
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
    max_body_bytes: int = 2_000_000
    plan_budget_s: float = 10.0
    simulation_budget_s: float = 30.0
    concurrency: int = 2
    api_key: str | None = None
    cors_origins: tuple[str, ...] = ()
    log_level: str = "info"
    warm_up: bool = True

    @classmethod
    def from_environment(cls) -> "Settings":
        """Settings from ``BACKHOE_*`` environment variables (see the module docstring)."""
        env = os.environ.get
        return cls(
            models_dir=default_models_dir(),
            default_machine=env("BACKHOE_DEFAULT_MACHINE", "boreks2201"),
            max_samples=_at_least("BACKHOE_MAX_SAMPLES", env("BACKHOE_MAX_SAMPLES", "100000"),
                                  low=2),
            max_body_bytes=int(env("BACKHOE_MAX_BODY_BYTES", "2000000")),
            plan_budget_s=float(env("BACKHOE_PLAN_BUDGET_S", "10")),
            simulation_budget_s=float(env("BACKHOE_SIMULATION_BUDGET_S", "30")),
            concurrency=int(env("BACKHOE_CONCURRENCY", "2")),
            api_key=env("BACKHOE_API_KEY") or None,
            cors_origins=tuple(o.strip() for o in env("BACKHOE_CORS_ORIGINS", "").split(",")
                               if o.strip()),
            log_level=_log_level(env("BACKHOE_LOG_LEVEL", "info")),
            warm_up=_flag("BACKHOE_WARM_UP", env("BACKHOE_WARM_UP", "1")),
        )


def _flag(name: str, text: str) -> bool:
    """A yes/no environment variable: 1/true/yes/on or 0/false/no/off, any case."""
    value = text.strip().lower()
    if value in ("1", "true", "yes", "on"):
        return True
    if value in ("0", "false", "no", "off"):
        return False
    raise ValueError(f"{name}={text!r}: expected 1/true/yes/on or 0/false/no/off")


def _log_level(text: str) -> str:
    """A logging level name (debug, info, warning, error, critical), any case."""
    if text.strip().lower() not in ("debug", "info", "warning", "error", "critical"):
        raise ValueError(f"BACKHOE_LOG_LEVEL={text!r}: expected debug, info, warning, error or "
                         "critical")
    return text.strip().lower()


def _at_least(name: str, text: str, low: int) -> int:
    """An integer environment variable of at least ``low``."""
    try:
        value = int(text)
    except ValueError:
        raise ValueError(f"{name}={text!r}: expected an integer >= {low}") from None
    if value < low:
        raise ValueError(f"{name}={value}: expected an integer >= {low}")
    return value
