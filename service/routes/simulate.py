"""Simulating a plan on the dynamic model."""

from __future__ import annotations

from typing import Union

from fastapi import APIRouter, Request
from fastapi.responses import Response

from application.schemas.plan import CSV_DESCRIPTION, RosJointTrajectory
from application.schemas.simulate import SimulateRequest, SimulateResponse
from service.body import BodyRoute, large_bodies
from service.responses import MEDIA_TYPES, negotiate
from service.routes import media_responses
from service.work import simulate_from_bytes, simulate_in_process

router = APIRouter(tags=["simulation"], route_class=BodyRoute)


@router.post("/simulate", operation_id="simulate_plan",
             response_model=Union[SimulateResponse, RosJointTrajectory],
             responses=media_responses("The simulation: SimulateResponse, or the simulated motion "
                                       "as a RosJointTrajectory with `format: joint_trajectory`. "
                                       + CSV_DESCRIPTION),
             summary="Simulate a plan: Pinocchio dynamics, hydraulic cylinders, digital PID (22)")
@large_bodies("simulate", "simulation_budget_s", simulate_from_bytes)
async def simulate(body: SimulateRequest, request: Request) -> Response:
    media = negotiate(request.headers.get("accept"))
    settings = request.app.state.settings
    request.app.state.catalog.get(body.machine or body.plan.machine or settings.default_machine)
    content = await request.app.state.executor.run_in_process(
        "simulate", "simulate", settings.simulation_budget_s, simulate_in_process, settings,
        body, media, arrived=request.state.arrived)
    return Response(content, media_type=MEDIA_TYPES[media])
