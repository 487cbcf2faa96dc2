"""Simulating a plan on the dynamic model."""

from __future__ import annotations

from typing import Union

from fastapi import APIRouter, Request
from fastapi.responses import Response

from service.body import BodyRoute
from service.convert import check_moves, with_scenario
from service.responses import MEDIA_TYPES, negotiate
from service.routes import media_responses
from service.schemas.plan import CSV_DESCRIPTION, RosJointTrajectory
from service.schemas.simulate import SimulateRequest, SimulateResponse
from service.work import simulate_in_process

router = APIRouter(tags=["simulation"], route_class=BodyRoute)


@router.post("/simulate", operation_id="simulate_plan",
             response_model=Union[SimulateResponse, RosJointTrajectory],
             responses=media_responses("The simulation: SimulateResponse, or the simulated motion "
                                       "as a RosJointTrajectory with `format: joint_trajectory`. "
                                       + CSV_DESCRIPTION),
             summary="Simulate a plan: Pinocchio dynamics, hydraulic cylinders, digital PID (22)")
async def simulate(body: SimulateRequest, request: Request) -> Response:
    media = negotiate(request.headers.get("accept"))
    settings = request.app.state.settings
    request.app.state.catalog.get(body.machine or body.plan.machine or settings.default_machine)
    check_moves(with_scenario(body.plan).path)     # cheap: refused before a worker is taken
    content = await request.app.state.executor.run_in_process(
        "simulate", "simulate", settings.simulation_budget_s, simulate_in_process, settings,
        body.model_dump(exclude_unset=True), media)
    return Response(content, media_type=MEDIA_TYPES[media])
