"""The ASGI application: ``uvicorn service.app:app``."""

from __future__ import annotations

from contextlib import asynccontextmanager

from fastapi import FastAPI

from planning.machine.catalog import MachineCatalog
from service.errors import install_error_handlers
from service.routes import kinematics, machines, plan
from service.settings import Settings

API_VERSION = "0.1.0"


def create_app(settings: Settings | None = None) -> FastAPI:
    """An app with its own settings and machine catalog (every model loaded and validated)."""
    settings = settings or Settings.from_environment()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        yield

    app = FastAPI(
        title="backhoe-planner",
        version=API_VERSION,
        description="Trajectory planning for the hydraulic backhoe of an excavator (reference "
                    "machine: Boreks 2201, estimated dimensions). SI units throughout: m, rad, "
                    "s, N, Pa, kg. World frame: origin at the boom foot pin O1, x away from the "
                    "machine, y up; angles counter-clockwise positive.",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.catalog = MachineCatalog(settings.models_dir)
    for machine_id in app.state.catalog.ids():
        app.state.catalog.get(machine_id)  # fail at start-up, not on a request
    app.state.catalog.get(settings.default_machine)
    install_error_handlers(app)
    for module in (machines, kinematics, plan):
        app.include_router(module.router)

    @app.get("/healthz", operation_id="health", tags=["operations"], summary="Liveness")
    async def healthz() -> dict:
        return {"status": "ok"}

    return app


app = create_app()
