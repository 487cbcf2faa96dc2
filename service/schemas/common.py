"""Building blocks shared by the request and response models."""

from __future__ import annotations

from typing import Annotated, Any, Optional

from pydantic import BaseModel, ConfigDict, Field, create_model

from planning.machine.model import JOINTS

MAX_BATCH = 100_000
"""Most samples a batch field (kinematics inputs) may hold."""


class Schema(BaseModel):
    """Strict base: unknown fields are errors, NaN and infinities are refused."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


BOUND = 1e4
"""Largest magnitude any request number may have (m, rad, s...): far beyond any real machine,
small enough that squares and products stay finite."""

Bounded = Annotated[float, Field(ge=-BOUND, le=BOUND)]
Batch = Annotated[list[Bounded], Field(min_length=1, max_length=MAX_BATCH)]
Pair = Annotated[list[Bounded], Field(min_length=2, max_length=2)]
Triple = Annotated[list[Bounded], Field(min_length=3, max_length=3)]


def per_joint(name: str, item: Any, what: str, doc: str) -> type[Schema]:
    """A schema with one required ``item`` per joint (boom, stick, bucket)."""
    fields = {joint: (item, Field(description=f"{joint.capitalize()}: {what}")) for joint in JOINTS}
    return create_model(name, __base__=Schema, __doc__=doc, **fields)


class JointVector(Schema):
    """One number per joint; the unit is stated by the field that holds it."""

    boom: float = Field(0.0, ge=-100, le=100,
                        description="Boom joint (theta2), in the unit of the parent field.")
    stick: float = Field(0.0, ge=-100, le=100,
                         description="Stick joint (theta3), in the unit of the parent field.")
    bucket: float = Field(0.0, ge=-100, le=100,
                          description="Bucket joint (theta4), in the unit of the parent field.")

    def as_list(self) -> list[float]:
        return [self.boom, self.stick, self.bucket]


class CylinderVector(Schema):
    """One number per cylinder; the unit is stated by the field that holds it."""

    boom: float = Field(0.0, ge=-100, le=100,
                        description="Boom cylinder, in the unit of the parent field.")
    stick: float = Field(0.0, ge=-100, le=100,
                         description="Stick cylinder, in the unit of the parent field.")
    bucket: float = Field(0.0, ge=-100, le=100,
                          description="Bucket cylinder, in the unit of the parent field.")

    def as_list(self) -> list[float]:
        return [self.boom, self.stick, self.bucket]


class OptionalCylinderVector(Schema):
    """An optional number per cylinder; ``null`` keeps the machine's value."""

    boom: Optional[float] = Field(None, ge=1e-6, le=1e3, description="Boom cylinder, in the unit of the "
                                                          "parent field; null: the machine's.")
    stick: Optional[float] = Field(None, ge=1e-6, le=1e3, description="Stick cylinder, in the unit of the "
                                                           "parent field; null: the machine's.")
    bucket: Optional[float] = Field(None, ge=1e-6, le=1e3, description="Bucket cylinder, in the unit of the "
                                                            "parent field; null: the machine's.")

    def as_list(self) -> list[Optional[float]]:
        return [self.boom, self.stick, self.bucket]


class ErrorDetail(Schema):
    """One problem with one input."""

    field: str = Field(description="Dotted path of the input, e.g. `path.waypoints.1.2`.")
    message: str = Field(description="What is wrong with it.")
    value: Any = Field(None, description="The offending value, when there is one.")


class ErrorBody(Schema):
    """What went wrong, for a person and for a program."""

    code: str = Field(description="Stable error class: `invalid_request`, `unreachable`, "
                                  "`infeasible`, `unknown_machine`, `not_found`, ...")
    message: str = Field(description="What failed, the value and the limit, in words.")
    field: Optional[str] = Field(None, description="Dotted path of the input at fault.")
    value: Any = Field(None, description="The offending value (SI units).")
    limit: Any = Field(None, description="The bound it broke (SI units): a shortest feasible "
                                         "duration, a stroke end, a joint range, a known list.")
    details: list[ErrorDetail] = Field(default_factory=list,
                                       description="Every problem found, for schema errors.")


class ErrorResponse(Schema):
    """The one error format of every endpoint."""

    error: ErrorBody = Field(description="The error.")
