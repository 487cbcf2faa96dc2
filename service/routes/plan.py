"""Trajectory planning."""

from __future__ import annotations

from typing import Union

from fastapi import APIRouter, Depends, Request
from fastapi.responses import Response

from application.scenarios import scenarios
from application.schemas.plan import CSV_DESCRIPTION, PlanRequest, PlanResponse, \
    RosJointTrajectory, Scenario
from service.body import BodyRoute, large_bodies
from service.dependencies import get_settings
from service.execution import FAST_LANE_WAYPOINTS, HEAVY_METHODS
from service.responses import MEDIA_TYPES, negotiate
from service.routes import media_responses
from service.settings import Settings
from service.work import plan_from_bytes, plan_in_process

router = APIRouter(tags=["planning"], route_class=BodyRoute)


@router.post("/plan", operation_id="plan_trajectory",
             response_model=Union[PlanResponse, RosJointTrajectory],
             responses=media_responses("The plan: PlanResponse, or a RosJointTrajectory with "
                                       "`format: joint_trajectory`. " + CSV_DESCRIPTION),
             summary="Plan a trajectory within the cylinder limits")
@large_bodies("plan", "plan_budget_s", plan_from_bytes)
async def plan(body: PlanRequest, request: Request,
               settings: Settings = Depends(get_settings)) -> Response:
    media = negotiate(request.headers.get("accept"))
    executor, arrived = request.app.state.executor, request.state.arrived
    heavy = body.method in HEAVY_METHODS or _waypoint_count(body) > FAST_LANE_WAYPOINTS
    content = await executor.run_in_process("plan", body.method, settings.plan_budget_s,
                                            plan_in_process, settings, body, media,
                                            fast=not heavy, arrived=arrived)
    return Response(content, media_type=MEDIA_TYPES[media])


def _waypoint_count(body: PlanRequest) -> int:
    """Waypoints of the request's path (2 for a levelling or digging path)."""
    return len(getattr(body.path, "waypoints", ())) or 2


@router.get("/scenarios", operation_id="list_scenarios", response_model=list[Scenario],
            response_model_exclude_unset=True,   # the preset's own fields, as a client sends them
            summary="Preset /plan requests: the paper's digging and levelling cases")
def list_scenarios() -> list[dict]:
    return [{"name": name, "description": entry["description"], "request": entry["request"]}
            for name, entry in sorted(scenarios().items())]
