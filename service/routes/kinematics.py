"""Batch conversion between joint angles, cylinder lengths and tip poses."""

from __future__ import annotations

import numpy as np
from fastapi import APIRouter, Request
from fastapi.responses import Response

from application.encoding import columns
from application.schemas.kinematics import KinematicsRequest, KinematicsResponse
from planning.errors import InvalidProblem
from planning.kinematics.cylinders import cylinder_lengths, joint_angles, rod_displacements
from planning.kinematics.pins import world_pins
from planning.kinematics.tip import check_joint_angles, joints_for_tip, tip_pose
from planning.machine.model import JOINTS
from service.body import BodyRoute, large_bodies, validated
from service.dependencies import resolve_machine
from service.responses import NumpyJSONResponse
from service.routes import ERRORS
from service.settings import Settings
from service.work import process_catalog

router = APIRouter(tags=["kinematics"], route_class=BodyRoute)

MAX_POINT_SAMPLES = 10_000
"""Most samples a request with ``points: true`` may convert: each sample answers the positions of
13 pins (a 10,000-sample answer is about 6 MB of JSON)."""


def convert_in_process(settings: Settings, body: KinematicsRequest, _budget_s: float) -> bytes:
    """The /kinematics answer, in a worker process of the fast lane."""
    return _converted(settings, body)


def convert_from_bytes(settings: Settings, body: bytes, _accept: str | None,
                       _budget_s: float) -> tuple[bytes, str]:
    """The /kinematics answer to a large body, in a worker process (``service/body.py``)."""
    return _converted(settings, validated(KinematicsRequest, body)), "application/json"


def _converted(settings: Settings, request: KinematicsRequest) -> bytes:
    machine = process_catalog(settings.models_dir).get(request.machine or
                                                       settings.default_machine)
    return _convert(machine, request)


@router.post("/kinematics", operation_id="convert_kinematics", response_model=KinematicsResponse,
             responses=ERRORS, summary="Joint angles <-> cylinder lengths <-> tip poses")
@large_bodies("kinematics", "plan_budget_s", convert_from_bytes)
async def convert(body: KinematicsRequest, request: Request) -> Response:
    resolve_machine(request, body.machine)       # a 404 before a worker is kept waiting
    settings = request.app.state.settings
    content = await request.app.state.executor.run_in_process(
        "kinematics", "batch", settings.plan_budget_s, convert_in_process, settings, body,
        fast=True, arrived=request.state.arrived)
    return Response(content, media_type="application/json")


def _convert(machine, body: KinematicsRequest) -> bytes:
    given = body.joints or body.cylinders or body.tip
    samples = len(next(iter(dict(given).values())))
    if body.points and samples > MAX_POINT_SAMPLES:
        raise InvalidProblem(f"points: true answers the pins of at most {MAX_POINT_SAMPLES} "
                             f"samples, got {samples}: convert fewer samples per request, or "
                             "leave points out", field="points", value=samples,
                             limit=MAX_POINT_SAMPLES)
    if body.joints is not None:
        q = np.column_stack([getattr(body.joints, name) for name in JOINTS])
        check_joint_angles(machine, q, field="joints")
    elif body.cylinders is not None:
        lengths = np.column_stack([getattr(body.cylinders, name) for name in JOINTS])
        q = joint_angles(machine, lengths, field="cylinders")
    else:
        pose = np.column_stack([body.tip.x, body.tip.y, body.tip.bucket_angle])
        q = joints_for_tip(machine, pose, field="tip")
    lengths = cylinder_lengths(machine, q)
    displacement = rod_displacements(machine, lengths)
    tip = tip_pose(machine, q)
    angles, lengths, displacement = columns(q), columns(lengths), columns(displacement)
    x, y, psi = columns(tip)
    points = ({name: {"x": np.ascontiguousarray(p[:, 0]), "y": np.ascontiguousarray(p[:, 1])}
               for name, p in world_pins(machine, q).items()} if body.points else None)
    return NumpyJSONResponse({
        "machine": machine.id,
        "joints": {name: {"angle": angles[j]} for j, name in enumerate(JOINTS)},
        "cylinders": {name: {"length": lengths[j], "displacement": displacement[j]}
                      for j, name in enumerate(JOINTS)},
        "tip": {"x": x, "y": y, "bucket_angle": psi},
        "points": points,
    }).body
