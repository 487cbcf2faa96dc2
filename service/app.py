"""The ASGI application: ``uvicorn service.app:app``."""

from __future__ import annotations

import logging
import sys
from contextlib import asynccontextmanager

from fastapi import FastAPI, Request
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse, Response

from planning.machine.catalog import MachineCatalog
from service.errors import install_error_handlers
from service import admission
from service.admission import Admission
from service.execution import RETRY_AFTER_S, Executor
from service.metrics import Metrics
from service.middleware import ServiceMiddleware
from service.routes import docs, kinematics, machines, page, plan, simulate
from service.settings import Settings
from service.work import warm_up_steps
from service.worker import warm_between_tasks

API_VERSION = "0.1.0"


def _warm_up() -> list[str]:
    """The planning methods, their modules imported (the solvers' libraries load in the worker
    processes, ``worker.load_libraries``)."""
    from planning.planners import PLANNERS

    return sorted(PLANNERS)


def _configure_logging(level: str) -> None:
    """JSON lines from the ``backhoe`` loggers to stdout, whatever else configures logging."""
    logger = logging.getLogger("backhoe")
    if not logger.handlers:
        handler = logging.StreamHandler(sys.stdout)
        handler.setFormatter(logging.Formatter("%(message)s"))
        logger.addHandler(handler)
        logger.propagate = False
    logger.setLevel(level.upper())
    # That JSON line is the access log; uvicorn's own would log every request a second time.
    logging.getLogger("uvicorn.access").disabled = True


def create_app(settings: Settings | None = None) -> FastAPI:
    """An app with its own settings, machine catalog (every model loaded and validated),
    metrics and worker pool."""
    settings = settings or Settings.from_environment()
    _configure_logging(settings.log_level)

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        # The threads that talk to the worker processes (pickling requests and answers) hold the
        # GIL in turns of this length; 1 ms instead of Python's 5 ms keeps /healthz prompt.
        sys.setswitchinterval(0.001)
        admission.active = app.state.admission     # for service/protocol.py
        executor = app.state.executor
        executor.start((warm_between_tasks, (warm_up_steps, app.state.settings))
                       if settings.warm_up else None)
        app.state.ready = {"models": app.state.catalog.ids(), "methods": _warm_up()}
        try:
            yield
        finally:
            if admission.active is app.state.admission:
                admission.active = None
            executor.close()

    app = FastAPI(
        title="backhoe-planner",
        version=API_VERSION,
        description="Trajectory planning for the hydraulic backhoe of an excavator (reference "
                    "machine: Boreks 2201, estimated dimensions). SI units throughout: m, rad, "
                    "s, N, Pa, kg. World frame: origin at the boom foot pin O1, x away from the "
                    "machine, y up; angles counter-clockwise positive. Errors share one format: "
                    '`{"error": {"code", "message", "field", "value", "limit", "details"}}`.',
        lifespan=lifespan,
        docs_url=None, redoc_url=None,  # served from packaged files instead: service/routes/docs.py
    )
    app.state.settings = settings
    app.state.catalog = MachineCatalog(settings.models_dir)
    for machine_id in app.state.catalog.ids():
        app.state.catalog.get(machine_id)  # fail at start-up, not on a request
    app.state.catalog.get(settings.default_machine)
    app.state.metrics = Metrics()
    app.state.executor = Executor(settings.concurrency, app.state.metrics,
                                  queue_limit=settings.queue_limit,
                                  max_rss_mb=settings.worker_max_rss_mb,
                                  spares=settings.spare_workers)
    app.state.admission = Admission(app.state.executor.capacity, RETRY_AFTER_S)
    app.state.ready = None
    install_error_handlers(app)
    for module in (machines, kinematics, plan, simulate, page, docs):
        app.include_router(module.router)

    @app.get("/healthz", operation_id="health", tags=["operations"], summary="Liveness")
    async def healthz() -> dict:
        return {"status": "ok"}

    @app.get("/readyz", operation_id="ready", tags=["operations"],
             summary="Readiness: models loaded, the serving worker processes alive with their "
                     "libraries loaded (their warm-up goes on between requests)")
    async def readyz(request: Request):
        ready = request.app.state.ready
        workers = request.app.state.executor.status()
        if ready is None or not workers["ready"]:
            return JSONResponse({"status": "starting", "workers": workers}, status_code=503)
        return {"status": "ready", **ready, "worker_processes": workers["alive"],
                "workers": workers}

    @app.get("/metrics", operation_id="metrics", tags=["operations"],
             summary="Prometheus metrics", response_class=Response)
    async def metrics(request: Request) -> Response:
        return Response(request.app.state.metrics.render(),
                        media_type="text/plain; version=0.0.4")

    app.add_middleware(ServiceMiddleware, metrics=app.state.metrics, api_key=settings.api_key,
                       max_body_bytes=settings.max_body_bytes,
                       read_timeout_s=settings.read_timeout_s, routes=app.router.routes,
                       admission=app.state.admission,
                       # the CORS middleware's headers belong on every answer: no sheds outside it
                       shed_in_protocol=not settings.cors_origins)
    if settings.cors_origins:
        # Outermost (added last): a preflight never carries X-API-Key, so it is answered before
        # the key check, and the key check's 401s carry the CORS headers too.
        app.add_middleware(CORSMiddleware, allow_origins=list(settings.cors_origins),
                           allow_methods=["GET", "HEAD", "POST"], allow_headers=["*"])
    return app


app = create_app()
