"""Machine models as data."""

from __future__ import annotations

import math

import numpy as np
from fastapi import APIRouter, Depends, Query, Request

from application.convert import machine_detail
from application.schemas.machines import MachineDetail, MachineSummary, Workspace
from planning.kinematics.workspace import tip_workspace
from planning.machine.catalog import MachineCatalog
from service.dependencies import get_catalog
from service.responses import NumpyJSONResponse
from service.routes import ERRORS

router = APIRouter(tags=["machines"])


@router.get("/machines", operation_id="list_machines", response_model=list[MachineSummary],
            summary="Machines this service can plan for")
def list_machines(catalog: MachineCatalog = Depends(get_catalog)) -> list[dict]:
    return [{"id": m.id, "name": m.name, "estimated": m.estimated}
            for m in (catalog.get(i) for i in catalog.ids())]


@router.get("/machines/{machine_id}", operation_id="get_machine", response_model=MachineDetail,
            responses=ERRORS, summary="One machine model: pins, limits, cylinders, masses")
def get_machine(machine_id: str, request: Request,
                catalog: MachineCatalog = Depends(get_catalog)) -> dict:
    return machine_detail(catalog.get(machine_id))


@router.get("/machines/{machine_id}/workspace", operation_id="get_workspace",
            response_model=Workspace, responses=ERRORS,
            summary="The tooth tip's reachable region at one bucket angle")
def get_workspace(machine_id: str,
                  bucket_angle: float = Query(ge=-4 * math.pi, le=4 * math.pi,
                                              description="psi, the bucket frame's world angle, "
                                                          "rad."),
                  catalog: MachineCatalog = Depends(get_catalog)) -> NumpyJSONResponse:
    """Computed by ``planning.kinematics.workspace.tip_workspace`` (the page draws it)."""
    machine = catalog.get(machine_id)
    outlines = tip_workspace(machine, bucket_angle)
    return NumpyJSONResponse({"machine": machine.id, "bucket_angle": bucket_angle,
                              "outlines": [{"x": np.ascontiguousarray(o[:, 0]),
                                            "y": np.ascontiguousarray(o[:, 1])}
                                           for o in outlines]})
