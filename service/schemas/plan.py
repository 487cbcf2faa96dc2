"""``POST /plan``: request and response of the trajectory planner."""

from __future__ import annotations

from typing import Annotated, Literal, Optional

from pydantic import Field

from planning.planners import PLANNERS
from service.schemas.common import JointVector, OptionalCylinderVector, Schema, per_joint

MethodName = Literal[tuple(PLANNERS)]  # type: ignore[valid-type]

Waypoint = Annotated[list[float], Field(min_length=3, max_length=3)]


class JointPathSpec(Schema):
    """Joint-space waypoints visited in order, rest to rest unless boundary states are given."""

    kind: Literal["joint"] = Field("joint", description="Path kind: `joint` waypoints.")
    waypoints: list[Waypoint] = Field(
        min_length=2, max_length=1000,
        description="[[theta2, theta3, theta4], ...] joint angles, rad: boom from world x, stick "
                    "from boom x, bucket from stick x, counter-clockwise positive.")


class LimitOverrides(Schema):
    """Tighter rod limits than the machine's, per cylinder; omitted entries keep the machine's."""

    max_speed: OptionalCylinderVector = Field(default_factory=OptionalCylinderVector,
                                              description="Rod speed limit, m/s.")
    max_acceleration: OptionalCylinderVector = Field(default_factory=OptionalCylinderVector,
                                                     description="Rod acceleration limit, m/s^2.")


class PlanRequest(Schema):
    machine: Optional[str] = Field(None, description="Machine id; the default machine if omitted.")
    method: MethodName = Field("quintic", description="Time law: `quintic` is the paper's (21).")
    path: JointPathSpec = Field(description="The geometric path to follow.")
    duration: Optional[float] = Field(None, gt=0, le=3600,
                                      description="Total duration, s. Omitted: the shortest the "
                                                  "rod limits allow.")
    sample_time: float = Field(0.005, ge=1e-4, le=1.0,
                               description="Time between samples, s (the paper's Ts = 5 ms).")
    start_velocity: JointVector = Field(default_factory=JointVector,
                                        description="Joint velocity at the start, rad/s.")
    start_acceleration: JointVector = Field(default_factory=JointVector,
                                            description="Joint acceleration at the start, rad/s^2.")
    end_velocity: JointVector = Field(default_factory=JointVector,
                                      description="Joint velocity at the end, rad/s.")
    end_acceleration: JointVector = Field(default_factory=JointVector,
                                          description="Joint acceleration at the end, rad/s^2.")
    limits: LimitOverrides = Field(default_factory=LimitOverrides,
                                   description="Optional tighter rod limits.")

    model_config = {
        "json_schema_extra": {"examples": [{
            "method": "quintic",
            "path": {"kind": "joint", "waypoints": [[0.0, -1.5708, -1.0472],
                                                    [0.3491, -1.0472, -0.3491]]},
        }]},
    }


class JointSeries(Schema):
    angle: list[float] = Field(description="Joint angle, rad.")
    velocity: list[float] = Field(description="Joint velocity, rad/s.")
    acceleration: list[float] = Field(description="Joint acceleration, rad/s^2.")
    jerk: list[float] = Field(description="Joint jerk, rad/s^3.")


class CylinderSeries(Schema):
    length: list[float] = Field(description="Length pin to pin, m.")
    displacement: list[float] = Field(description="Length minus fully retracted length, m.")
    velocity: list[float] = Field(description="Rod velocity, m/s (positive extends).")
    acceleration: list[float] = Field(description="Rod acceleration, m/s^2.")


class TipSeries(Schema):
    x: list[float] = Field(description="Tooth tip x, world frame, m.")
    y: list[float] = Field(description="Tooth tip y, world frame, m.")
    bucket_angle: list[float] = Field(description="Bucket angle psi in the world, rad.")


JointsPlan = per_joint("JointsPlan", JointSeries, "joint motion samples (rad, rad/s, rad/s^2, "
                       "rad/s^3).", "Joint motion.")
CylindersPlan = per_joint("CylindersPlan", CylinderSeries, "cylinder motion samples (m, m/s, "
                          "m/s^2).", "Cylinder motion.")


class CylinderPeak(Schema):
    peak_speed: float = Field(description="Largest |rod velocity| on a dense grid, m/s.")
    max_speed: float = Field(description="Rod speed limit used, m/s.")
    peak_acceleration: float = Field(description="Largest |rod acceleration| on a dense grid, "
                                                 "m/s^2.")
    max_acceleration: float = Field(description="Rod acceleration limit used, m/s^2.")


CylinderPeaks = per_joint("CylinderPeaks", CylinderPeak, "peaks and limits (m/s, m/s^2).",
                          "Peak rod speed and acceleration per cylinder, with the limits used.")


class PlanSummary(Schema):
    method: str = Field(description="Time law used.")
    duration: float = Field(description="Planned duration, s.")
    shortest_duration: float = Field(description="Shortest duration this method allows on this "
                                                 "path under the limits, s.")
    sample_count: int = Field(description="Number of samples in every series.")
    sample_time: float = Field(description="Time between samples, s.")
    cylinders: CylinderPeaks = Field(description="Peak rod speed and acceleration, with limits.")
    segment_durations: list[float] = Field(default_factory=list,
                                           description="Duration of each waypoint segment, s.")


class PlanResponse(Schema):
    machine: str = Field(description="Machine id used.")
    t: list[float] = Field(description="Sample times from 0 to the duration, s.")
    joints: JointsPlan = Field(description="Joint angles and derivatives per sample.")
    cylinders: CylindersPlan = Field(description="Cylinder lengths and derivatives per sample.")
    tip: TipSeries = Field(description="Tooth tip pose per sample (m, m, rad).")
    summary: PlanSummary = Field(description="Duration, peaks and limits.")
