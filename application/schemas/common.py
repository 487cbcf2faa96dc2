"""Building blocks shared by the request and response models."""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Optional

from pydantic import BaseModel, ConfigDict, Field, create_model, model_validator
from pydantic_core import PydanticCustomError

from planning.machine.model import JOINTS

MAX_BATCH = 100_000
"""Most samples a batch field (kinematics inputs) may hold."""


class Schema(BaseModel):
    """Strict base: unknown fields are errors, NaN and infinities are refused, so are strings and
    booleans where a number is expected (and numbers where a string or a boolean is), and a value
    that is not an object is refused with the shape expected and an example."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)

    example: ClassVar[Optional[str]] = None
    """A JSON example of the object, quoted when a value of another shape is given."""
    alternatives: ClassVar[tuple[dict, ...]] = ()
    """JSON schemas of other shapes ``accept`` turns into the object, for the OpenAPI spec."""

    @classmethod
    def accept(cls, data: Any) -> Any:
        """``data`` in another accepted shape (see ``alternatives``) as the object; else as is."""
        return data

    @classmethod
    def shape(cls) -> str:
        """The shape expected, in words, with the example."""
        text = "an object with the fields " + ", ".join(cls.model_fields)
        return text + (f", e.g. {cls.example}" if cls.example else "")

    @model_validator(mode="before")
    @classmethod
    def _expected_shape(cls, data: Any) -> Any:
        data = cls.accept(data)
        if not isinstance(data, (dict, BaseModel)):
            raise ValueError(f"expected {cls.shape()}; got {describe(data)}")
        return data

    @classmethod
    def __get_pydantic_json_schema__(cls, core_schema, handler):
        schema = handler(core_schema)
        if cls.alternatives:
            definition = handler.resolve_ref_schema(schema)
            title, description = definition.pop("title", None), definition.pop("description", None)
            shapes = [*cls.alternatives, dict(definition)]
            definition.clear()
            definition.update({key: value for key, value in
                               (("title", title), ("description", description)) if value})
            definition["anyOf"] = shapes
        return schema


def brief(value: Any, width: int = 60) -> str:
    """The text of a value for an error message, cut to ``width`` characters."""
    text = repr(value)
    return text if len(text) <= width else text[:width - 3] + "..."


def describe(value: Any) -> str:
    """A short description of a JSON value for an error message: its kind and its text."""
    kind = {str: "a string", bool: "a boolean", int: "a number", float: "a number",
            list: "a list", type(None): "null"}.get(type(value), type(value).__name__)
    return kind if value is None else f"{kind} {brief(value)}"


BOUND = 1e4
"""Largest magnitude any request number may have (m, rad, s...): far beyond any real machine,
small enough that squares and products stay finite."""

Bounded = Annotated[float, Field(ge=-BOUND, le=BOUND)]
Batch = Annotated[list[Bounded], Field(min_length=1, max_length=MAX_BATCH)]
Pair = Annotated[list[Bounded], Field(min_length=2, max_length=2)]
Triple = Annotated[list[Bounded], Field(min_length=3, max_length=3)]


def one_of_given(*names: str, exactly_one: bool) -> dict:
    """JSON-schema fragment stating that exactly one (``exactly_one``) or at least one of the
    fields ``names`` is given and not null: the rule a model validator enforces, written into the
    spec so that clients and spec-driven tests know it too. Stated with ``not`` (none given; two
    given) rather than ``oneOf``/``anyOf`` of partial schemas, so that code generators still see
    one plain object type."""
    def given(*fields):
        return {"required": list(fields),
                "properties": {name: {"not": {"type": "null"}} for name in fields}}

    absent = {"properties": {name: {"type": "null"} for name in names}}
    rules = [absent]
    if exactly_one:
        rules += [given(a, b) for i, a in enumerate(names) for b in names[i + 1:]]
    return {"not": {"anyOf": rules}}


def per_joint(name: str, item: Any, what: str, doc: str) -> type[Schema]:
    """A schema with one required ``item`` per joint (boom, stick, bucket)."""
    fields = {joint: (item, Field(description=f"{joint.capitalize()}: {what}")) for joint in JOINTS}
    return create_model(name, __base__=Schema, __doc__=doc, **fields)


class JointVector(Schema):
    """One number per joint; the unit is stated by the field that holds it."""

    example: ClassVar[str] = '{"boom": 0.0, "stick": 0.1, "bucket": 0.0}'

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


OVERRIDE_RANGE = (1e-6, 1e3)
"""Smallest and largest value of a per-cylinder override (a limit, in its field's unit)."""


class OptionalCylinderVector(Schema):
    """An optional number per cylinder; ``null`` keeps the machine's value. One number applies to
    all three cylinders."""

    example: ClassVar[str] = '{"boom": 0.3, "stick": null, "bucket": 0.2}, or 0.3 for all three'
    alternatives: ClassVar[tuple[dict, ...]] = (
        {"type": "number", "minimum": OVERRIDE_RANGE[0], "maximum": OVERRIDE_RANGE[1],
         "description": "One value for all three cylinders."},)

    @classmethod
    def accept(cls, data: Any) -> Any:
        if isinstance(data, (int, float)) and not isinstance(data, bool):
            low, high = OVERRIDE_RANGE
            if not low <= data <= high:
                raise PydanticCustomError(      # a ValueError's, with the range as its limit
                    "value_error", f"Value error, one number for all three cylinders must lie in "
                    f"[{low:g}, {high:g}]; got {data!r}", {"limit": [low, high]})
            return {"boom": data, "stick": data, "bucket": data}
        return data

    boom: Optional[float] = Field(None, ge=OVERRIDE_RANGE[0], le=OVERRIDE_RANGE[1],
                                  description="Boom cylinder, in the unit of the parent field; "
                                              "null: the machine's.")
    stick: Optional[float] = Field(None, ge=OVERRIDE_RANGE[0], le=OVERRIDE_RANGE[1],
                                   description="Stick cylinder, in the unit of the parent field; "
                                               "null: the machine's.")
    bucket: Optional[float] = Field(None, ge=OVERRIDE_RANGE[0], le=OVERRIDE_RANGE[1],
                                    description="Bucket cylinder, in the unit of the parent "
                                                "field; null: the machine's.")

    def as_list(self) -> list[Optional[float]]:
        return [self.boom, self.stick, self.bucket]


class ErrorDetail(Schema):
    """One problem with one input."""

    field: str = Field(description="Dotted path of the input, e.g. `path.waypoints.1.2`.")
    message: str = Field(description="What is wrong with it.")
    value: Any = Field(None, description="The offending value, when there is one.")
    limit: Any = Field(None, description="The bound it broke (SI units, as the schema states "
                                         "it: a maximum, a minimum, a length, the allowed "
                                         "values), when there is one.")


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
