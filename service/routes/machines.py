"""Machine models as data."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Request

from planning.machine.catalog import MachineCatalog
from service.convert import machine_detail
from service.dependencies import get_catalog
from service.routes import ERRORS
from service.schemas.machines import MachineDetail, MachineSummary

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
