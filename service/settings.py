"""Service settings, read once from environment variables (pydantic-settings) and injected as a
dependency: those of the answers (``application.settings``: models dir, default machine, most
samples, plan and simulation budgets) and the service's own.

| variable | default | meaning |
| --- | --- | --- |
| ``BACKHOE_MAX_BODY_BYTES`` | ``2000000`` | largest request body accepted, bytes (at least 1,000) |
| ``BACKHOE_CONCURRENCY`` | ``2`` | worker processes per web process: half for fast work, half for heavy (at least 1 each); 1 to 64 |
| ``BACKHOE_QUEUE_LIMIT`` | ``8`` | requests that may wait per lane; past it a 503 with ``Retry-After`` at once (0 to 10,000) |
| ``BACKHOE_WORKER_MAX_RSS_MB`` | ``1500`` | a worker process whose resident memory passes this after a request is replaced, MB (at least 200) |
| ``BACKHOE_READ_TIMEOUT_S`` | ``10`` | a client that leaves a request body unfinished this long is answered 408, s (0.1 to 600) |
| ``BACKHOE_API_KEY`` | unset | when set, every endpoint but ``/healthz`` needs it in ``X-API-Key`` |
| ``BACKHOE_CORS_ORIGINS`` | unset | comma-separated origins allowed by CORS (closed when unset) |
| ``BACKHOE_LOG_LEVEL`` | ``info`` | level of the JSON request log (``warning`` silences it) |
| ``BACKHOE_WARM_UP`` | ``1`` | warm each fresh worker process (solvers, the simulator's kernel) between its requests (``0``: on first use) |
| ``BACKHOE_SPARE_WORKERS`` | ``1`` | worker processes per lane kept started and warm, to replace a killed or dead one at once (0 to 8) |
"""

from __future__ import annotations

from typing import Annotated, Literal, Optional

from pydantic import Field, field_validator
from pydantic_settings import NoDecode

from application.settings import ApplicationSettings


class Settings(ApplicationSettings):
    """Everything the service can be configured with (``BACKHOE_`` + the field name, upper case)."""

    max_body_bytes: int = Field(2_000_000, ge=1_000)
    concurrency: int = Field(2, ge=1, le=64)
    queue_limit: int = Field(8, ge=0, le=10_000)
    worker_max_rss_mb: float = Field(1500.0, ge=200.0)
    read_timeout_s: float = Field(10.0, ge=0.1, le=600.0)
    api_key: Optional[str] = None
    cors_origins: Annotated[tuple[str, ...], NoDecode] = ()
    log_level: Literal["debug", "info", "warning", "error", "critical"] = "info"
    warm_up: bool = True
    spare_workers: int = Field(1, ge=0, le=8)

    @field_validator("cors_origins", mode="before")
    @classmethod
    def _comma_separated(cls, value):
        if isinstance(value, str):
            return tuple(origin.strip() for origin in value.split(",") if origin.strip())
        return value

    @field_validator("log_level", mode="before")
    @classmethod
    def _lower(cls, value):
        return value.strip().lower() if isinstance(value, str) else value

    @field_validator("api_key", mode="before")
    @classmethod
    def _unset_when_empty(cls, value):
        return value or None
