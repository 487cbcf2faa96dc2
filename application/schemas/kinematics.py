"""``POST /kinematics``: convert a batch between joint angles, cylinder lengths and tip poses."""

from __future__ import annotations

from typing import Any, ClassVar, Optional

from pydantic import Field, model_validator

from application.schemas.common import (BOUND, MAX_BATCH, Batch, Schema, brief, describe,
                                        one_of_given, per_joint)


class ColumnBatch(Schema):
    """A batch of samples: one list per quantity (columns), or one ``[a, b, c]`` row per sample
    in the order of the fields (as ``/plan``'s waypoints)."""

    @classmethod
    def accept(cls, data: Any) -> Any:
        if not isinstance(data, list):
            return data
        names = list(cls.model_fields)
        if data and not any(isinstance(row, list) for row in data):
            raise ValueError(f"expected a list of rows [{', '.join(names)}] (one sample is "
                             f"[{brief(data)}]), or {cls.shape()}")
        for index, row in enumerate(data):
            if not (isinstance(row, list) and len(row) == len(names)):
                raise ValueError(f"row {index}: expected [{', '.join(names)}] "
                                 f"({len(names)} numbers); got {describe(row)}")
        return {name: [row[k] for row in data] for k, name in enumerate(names)}

    @classmethod
    def rows_schema(cls, units: str) -> dict:
        """The JSON schema of the row form."""
        names = ", ".join(cls.model_fields)
        return {"type": "array", "minItems": 1, "maxItems": MAX_BATCH,
                "description": f"One row [{names}] per sample, {units}.",
                "items": {"type": "array", "minItems": 3, "maxItems": 3,
                          "items": {"type": "number", "minimum": -BOUND, "maximum": BOUND}}}


class JointBatch(ColumnBatch):
    boom: Batch = Field(description="theta2, boom angle from world x, rad.")
    stick: Batch = Field(description="theta3, stick angle from boom x, rad.")
    bucket: Batch = Field(description="theta4, bucket angle from stick x, rad.")

    example: ClassVar[str] = ('{"boom": [0.0, 0.35], "stick": [-1.57, -1.05], "bucket": [-1.05, '
                              '-0.35]}, or rows [[0.0, -1.57, -1.05], [0.35, -1.05, -0.35]]')


class CylinderBatch(ColumnBatch):
    boom: Batch = Field(description="Boom cylinder length A1A2 pin to pin, m.")
    stick: Batch = Field(description="Stick cylinder length B1B2 pin to pin, m.")
    bucket: Batch = Field(description="Bucket cylinder length C1C2 pin to pin, m.")

    example: ClassVar[str] = ('{"boom": [1.46], "stick": [1.40], "bucket": [1.25]}, or rows '
                              '[[1.46, 1.40, 1.25]]')


class TipBatch(ColumnBatch):
    x: Batch = Field(description="Tooth tip x in the world frame (from O1, away from the "
                                 "machine), m.")
    y: Batch = Field(description="Tooth tip y in the world frame (up), m.")
    bucket_angle: Batch = Field(description="psi = theta2 + theta3 + theta4, bucket frame angle "
                                            "in the world, rad.")

    example: ClassVar[str] = ('{"x": [3.0], "y": [-1.1], "bucket_angle": [-2.44]}, or rows '
                              '[[3.0, -1.1, -2.44]]')


JointBatch.alternatives = (JointBatch.rows_schema("[theta2, theta3, theta4] rad"),)
CylinderBatch.alternatives = (CylinderBatch.rows_schema("cylinder lengths pin to pin, m"),)
TipBatch.alternatives = (TipBatch.rows_schema("[x m, y m, bucket_angle rad]"),)


class KinematicsRequest(Schema):
    """Exactly one of ``joints``, ``cylinders`` or ``tip``; lists of equal length."""

    model_config = {"json_schema_extra": one_of_given("joints", "cylinders", "tip",
                                                      exactly_one=True)}

    machine: Optional[str] = Field(None, description="Machine id; the default machine if omitted.")
    joints: Optional[JointBatch] = Field(None, description="Joint angles to convert, rad.")
    cylinders: Optional[CylinderBatch] = Field(None, description="Cylinder lengths to convert, "
                                                                 "m.")
    tip: Optional[TipBatch] = Field(None, description="Tip poses to convert (m, m, rad).")
    points: bool = Field(False, description="Also answer the world position of every pin of "
                                            "every sample (m), for drawing the arm.")

    @model_validator(mode="after")
    def _one_input(self):
        given = [name for name in ("joints", "cylinders", "tip") if getattr(self, name) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of joints, cylinders, tip (got {given or 'none'})")
        batch = getattr(self, given[0])
        sizes = {name: len(values) for name, values in batch}
        if len(set(sizes.values())) != 1:
            raise ValueError(f"{given[0]}: lists must have equal lengths, got {sizes}")
        return self


class JointAngles(Schema):
    angle: list[float] = Field(description="Joint angle, rad.")


class CylinderLengths(Schema):
    length: list[float] = Field(description="Length pin to pin, m.")
    displacement: list[float] = Field(description="Rod displacement: length minus fully "
                                                  "retracted length, m.")


JointsOut = per_joint("JointsOut", JointAngles, "joint angle samples, rad.", "Joint angles.")
CylindersOut = per_joint("CylindersOut", CylinderLengths, "length samples, m.",
                         "Cylinder lengths and rod displacements.")


class TipOut(Schema):
    x: list[float] = Field(description="Tooth tip x, world frame, m.")
    y: list[float] = Field(description="Tooth tip y, world frame, m.")
    bucket_angle: list[float] = Field(description="Bucket angle psi in the world, rad.")


class PointSeries(Schema):
    x: list[float] = Field(description="Pin x, world frame, m.")
    y: list[float] = Field(description="Pin y, world frame, m.")


class KinematicsResponse(Schema):
    machine: str = Field(description="Machine id used.")
    joints: JointsOut = Field(description="Joint angles of every sample, rad.")
    cylinders: CylindersOut = Field(description="Cylinder lengths of every sample, m.")
    tip: TipOut = Field(description="Tooth tip pose of every sample (m, m, rad).")
    points: Optional[dict[str, PointSeries]] = Field(
        None, description="With `points`: pin name -> world positions per sample, m. O1 boom "
                          "foot; A1, A2 boom cylinder base and rod end; O2 boom-stick joint; B1, "
                          "B2 stick cylinder base and rod end; O3 stick-bucket joint; C1 bucket "
                          "cylinder base; C2 rocker, link and bucket cylinder rod joint; C3 "
                          "rocker pivot; C4 link pin on the bucket; tip the tooth tip.")
