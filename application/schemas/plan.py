"""``POST /plan``: request and response of the trajectory planner."""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal, Optional, Union

from pydantic import Field, field_validator, model_validator
from pydantic_core import PydanticCustomError

from application.scenarios import scenario_request
from application.schemas.common import (Bounded, CylinderVector, JointVector,
                                        OptionalCylinderVector, Pair, Schema, Triple, describe,
                                        one_of_given, per_joint)
from application.schemas.diagnostics import MethodDiagnostics
from planning.errors import InvalidProblem
from planning.machine.model import JOINTS
from planning.planners import JERK_BOUNDING, PLANNERS, STEPPING_AT_REST
from planning.planners.problem import MAX_DURATION, MIN_DURATION, MIN_JERK_WAYPOINTS

MethodName = Literal[tuple(PLANNERS)]  # type: ignore[valid-type]

Waypoint = Triple

ResponseFormat = Literal["columns", "joint_trajectory"]


class JointPathSpec(Schema):
    """Joint-space waypoints visited in order, rest to rest unless boundary states are given."""

    kind: Literal["joint"] = Field(description="Path kind: `joint` waypoints.")
    waypoints: list[Waypoint] = Field(
        min_length=2, max_length=1000,
        description="[[theta2, theta3, theta4], ...] joint angles, rad: boom from world x, stick "
                    "from boom x, bucket from stick x, counter-clockwise positive.")


class LevellingPathSpec(Schema):
    """The teeth on a straight line at a constant bucket angle (the paper's levelling)."""

    kind: Literal["levelling"] = Field(description="Path kind: `levelling`.")
    start: Pair = Field(description="[x, y] where the teeth start, world frame, m.")
    end: Pair = Field(description="[x, y] where the teeth stop, world frame, m.")
    bucket_angle: Bounded = Field(description="Bucket angle psi = theta2 + theta3 + theta4, held "
                                            "constant, rad.")


class DiggingPathSpec(Schema):
    """The teeth on a parabola below the chord (the paper's digging), the bucket curling."""

    kind: Literal["digging"] = Field(description="Path kind: `digging`.")
    start: Pair = Field(description="[x, y] where the cut starts, world frame, m.")
    end: Pair = Field(description="[x, y] where the cut ends, world frame, m.")
    depth: float = Field(ge=-10, le=10, description="How far the parabola sags below the chord at "
                                                    "its middle, m: y(u) = chord(u) - 4 depth u "
                                                    "(1 - u), u the fraction of the way in x.")
    bucket_angle: Pair = Field(description="[psi_start, psi_end], rad, linear in u.")


TipWaypoint = Triple


class CartesianPathSpec(Schema):
    """Tip waypoints [[x, y, psi], ...] joined by a smooth spline or by straight segments."""

    kind: Literal["cartesian"] = Field(description="Path kind: `cartesian`.")
    waypoints: list[TipWaypoint] = Field(
        min_length=2, max_length=200,
        description="[[x, y, psi], ...]: tip position in the world frame (m) and bucket angle "
                    "(rad).")
    interpolation: Literal["spline", "segments"] = Field(
        "spline", description="`spline`: one C4 quintic spline through every waypoint (natural "
                              "ends; a straight line through two), traversed without stopping. "
                              "`segments`: straight lines (bucket angle linear), stopping at each "
                              "waypoint.")


class CylinderPathSpec(Schema):
    """Cylinder-space waypoints: rod lengths, planned as the joint path through the joint angles
    they give (the linkage's inverse, one angle per length in each joint's range)."""

    kind: Literal["cylinders"] = Field(description="Path kind: `cylinders` waypoints.")
    waypoints: list[Triple] = Field(
        min_length=2, max_length=1000,
        description="[[L_boom, L_stick, L_bucket], ...] cylinder lengths pin to pin, m, each "
                    "within its cylinder's [min_length, max_length] (`GET /machines`).")


PathSpec = Annotated[Union[JointPathSpec, LevellingPathSpec, DiggingPathSpec, CartesianPathSpec,
                           CylinderPathSpec],
                     Field(discriminator="kind")]
PATH_KINDS = [spec.model_fields["kind"].annotation.__args__[0] for spec in
              (JointPathSpec, LevellingPathSpec, DiggingPathSpec, CartesianPathSpec,
               CylinderPathSpec)]
PATH_EXAMPLE = '{"kind": "joint", "waypoints": [[0.0, -1.57, -1.05], [0.35, -1.05, -0.35]]}'


SOIL_CATEGORIES = ("I", "II", "III", "IV")


class SoilSpec(Schema):
    """Digging resistance at the teeth below the ground surface (y = -O1 height). A category
    alone may be given as a string: `"II"` is `{"category": "II"}`."""

    example: ClassVar[str] = '"II", or {"category": "II", "normal_ratio": 0.2}'
    alternatives: ClassVar[tuple[dict, ...]] = (
        {"type": "string", "enum": list(SOIL_CATEGORIES),
         "description": "A soil category alone, the same as `{\"category\": ...}`."},)

    @classmethod
    def accept(cls, data: Any) -> Any:
        return {"category": data} if isinstance(data, str) else data

    category: Optional[Literal[SOIL_CATEGORIES]] = Field(  # type: ignore[valid-type]
        None, description="Soil category; its specific cutting resistance (40, 95, 160, 240 kPa).")
    specific_cutting_resistance: Optional[float] = Field(
        None, ge=0, le=2e6, description="Specific cutting resistance, Pa (instead of a category).")
    normal_ratio: float = Field(0.2, ge=0, le=1, description="Normal over tangential force, -.")

    model_config = {"json_schema_extra": one_of_given("category", "specific_cutting_resistance",
                                                      exactly_one=True)}

    @model_validator(mode="after")
    def _one_resistance(self):
        given = [name for name in ("category", "specific_cutting_resistance")
                 if getattr(self, name) is not None]
        if len(given) != 1:
            raise PydanticCustomError(      # a ValueError's, with the rule as its limit
                "value_error", f"Value error, give a category ({', '.join(SOIL_CATEGORIES)}) "
                f"or a specific_cutting_resistance (Pa), exactly one (got "
                f"{' and '.join(given) or 'neither'})",
                {"limit": "exactly one of category, specific_cutting_resistance"})
        return self


class LoadSpec(Schema):
    """The load a plan is made for: soil in the bucket and the soil the teeth cut."""

    payload: float = Field(0.0, ge=0, le=1e4, description="Soil in the bucket, kg, a point mass "
                                                         "at the bucket's centre of mass (at "
                                                         "most twice the bucket's rated soil "
                                                         "mass).")
    soil: Optional[SoilSpec] = Field(None, description="Digging resistance at the teeth below "
                                                       "the ground; none if omitted.")


class LimitOverrides(Schema):
    """Tighter rod limits than the machine's, per cylinder; omitted entries keep the machine's."""

    max_speed: OptionalCylinderVector = Field(default_factory=OptionalCylinderVector,
                                              description="Rod speed limit, m/s.")
    max_acceleration: OptionalCylinderVector = Field(default_factory=OptionalCylinderVector,
                                                     description="Rod acceleration limit, m/s^2.")
    max_extend_speed: OptionalCylinderVector = Field(
        default_factory=OptionalCylinderVector,
        description="Rod speed limit while extending, m/s (at most max_speed).")
    max_retract_speed: OptionalCylinderVector = Field(
        default_factory=OptionalCylinderVector,
        description="Rod speed limit while retracting, m/s (at most max_speed).")
    max_jerk: OptionalCylinderVector = Field(
        default_factory=OptionalCylinderVector,
        description="Rod jerk limit, m/s^3 (the `jerk_limited` method's; other methods refuse "
                    "it).")
    max_pump_flow: Optional[float] = Field(
        None, ge=1e-6, le=10, description="Total oil flow the rods may draw, m^3/s: piston area "
                                          "x extend speed + annulus area x retract speed, summed. "
                                          "Omitted: no limit.")
    use_machine_pump_flow: bool = Field(
        False, description="Limit the total oil flow to what the machine's pump delivers "
                           "(`pump_flow_m3ps` of its model, m^3/s) less what its circuit leaks "
                           "from the supply at the main relief (both metering edges and the "
                           "piston seal of each cylinder), so that the supply holds its "
                           "pressure; with max_pump_flow too, the smaller applies.")
    dynamics: bool = Field(
        True, description="Plan within the dynamic limits for the `load`: each cylinder's "
                          "required force (rigid-body inverse dynamics, payload, soil, seal "
                          "friction) at most 0.9 x relief x piston area extending (annulus area "
                          "retracting), and each rod speed at most 0.9 x what the fully open "
                          "valve passes against that force. `false`: rod speed, acceleration and "
                          "pump flow only (the paper's kinematic planning); forces are still "
                          "reported.")


def _jerk_inputs_need_jerk_bounding() -> dict:
    """JSON-schema fragment of the rule ``planning.planners.plan`` enforces: a rod jerk limit
    (``limits.max_jerk``, a number or any cylinder's entry) or a non-zero ``start_jerk`` needs a
    method that bounds jerk, so that clients and spec-driven tests know it too. (The planner also
    lets a max_jerk equal to the machine's through; the spec is the stricter.)"""
    def entry(names: tuple[str, ...], value: dict) -> list[dict]:
        return [{"required": [name], "properties": {name: value}} for name in names]

    cylinders = ("boom", "stick", "bucket")
    max_jerk = {"anyOf": [{"type": "number"},
                          {"type": "object", "anyOf": entry(cylinders, {"type": "number"})}]}
    start_jerk = {"type": "object", "anyOf": entry(JOINTS, {"not": {"const": 0}})}
    given = {"anyOf": [
        {"required": ["limits"], "properties": {"limits": {
            "type": "object", "required": ["max_jerk"], "properties": {"max_jerk": max_jerk}}}},
        {"required": ["start_jerk"], "properties": {"start_jerk": start_jerk}}]}
    bounding = {"required": ["method"], "properties": {"method": {"enum": sorted(JERK_BOUNDING)}}}
    return {"anyOf": [{"not": given}, bounding]}     # if given, then bounding


JERK_INPUTS_NEED_JERK_BOUNDING = _jerk_inputs_need_jerk_bounding()

BOTH_BOUNDARY_SPACES = [
    {"required": [f"{end}_{rate}", f"{end}_rod_{rate}"],
     "properties": {f"{end}_rod_{rate}": {"not": {"type": "null"}}}}
    for end in ("start", "end") for rate in ("velocity", "acceleration")]
"""JSON-schema fragments of what ``PlanRequest`` refuses: a boundary rate given both in joint
space and in cylinder space (``start_velocity`` and ``start_rod_velocity``...). Joined to the
``not`` of ``one_of_given`` (schemathesis cannot generate from the same rules as separate
``not``s in an ``allOf`` beside the jerk rule)."""


def _what_a_method_refuses() -> dict:
    """JSON-schema fragment (a ``not`` of ``anyOf`` rules, for ``_refused``) of what a method
    alone refuses: ``min_jerk`` past ``MIN_JERK_WAYPOINTS`` joint (or cylinder) waypoints, and
    a ``time_weight`` (``min_jerk``'s without a duration only), and boundary rates (README
    "Boundary fields by method"), each when one of its fields, in joint or cylinder space, has
    a non-zero entry: ``lspb`` ends at rest; ``toppra``'s end acceleration is whatever its
    limits give; ``min_jerk`` plans a Cartesian path (a scenario's presets are Cartesian paths)
    from rest to rest; and a zero acceleration stated where ``lspb`` or ``toppra`` starts from
    rest or stops (``planners.STEPPING_AT_REST``: their laws step there). (A rate is zero in joint space exactly when it is in
    cylinder space, but for an acceleration at a moving end: there the linkage's curvature makes
    a zero rod acceleration a non-zero joint one, which ``toppra`` refuses with its rule's
    message.)"""
    def non_zero(*names: str) -> dict:
        entry = {"type": "object", "anyOf": [{"required": [joint], "properties": {
            joint: {"not": {"const": 0}}}} for joint in JOINTS]}
        return {"anyOf": [{"required": [f"{end}_{rate}"], "properties": {f"{end}_{rate}": entry}}
                          for end, rate in (name.split("_") for name in names)
                          for rate in (rate, "rod_" + rate)]}

    def method(name: str) -> dict:
        return {"required": ["method"], "properties": {"method": {"const": name}}}

    def stated(name: str) -> dict:
        end, rate = name.split("_")
        return {"anyOf": [{"required": [f"{end}_{rate}"]}, {"required": [f"{end}_rod_{rate}"]}]}

    stepping_at_rest = {"required": ["method"],
                        "properties": {"method": {"enum": sorted(STEPPING_AT_REST)}}}
    joint_path = {"required": ["path"], "properties": {"path": {
        "type": "object", "required": ["kind"], "properties": {"kind": {"const": "joint"}}}}}
    every_rate = ("start_velocity", "start_acceleration", "end_velocity", "end_acceleration")
    weighted = {"required": ["time_weight"], "properties": {"time_weight": {"type": "number"}}}
    many_waypoints = {"required": ["path"], "properties": {"path": {
        "type": "object", "required": ["kind", "waypoints"],
        "properties": {"kind": {"enum": ["joint", "cylinders"]},
                       "waypoints": {"type": "array", "minItems": MIN_JERK_WAYPOINTS + 1}}}}}
    return {"not": {"anyOf": [
        {"allOf": [method("lspb"), non_zero("end_velocity", "end_acceleration")]},
        {"allOf": [method("toppra"), non_zero("end_acceleration")]},
        {"allOf": [stepping_at_rest, stated("end_acceleration")]},
        {"allOf": [stepping_at_rest, stated("start_acceleration"),
                   {"not": non_zero("start_acceleration")}, {"not": non_zero("start_velocity")}]},
        {"allOf": [method("min_jerk"), {"not": joint_path}, non_zero(*every_rate)]},
        {"allOf": [method("min_jerk"), many_waypoints]},
        {"allOf": [weighted, {"not": method("min_jerk")}]},
        {"allOf": [weighted, {"required": ["duration"],
                              "properties": {"duration": {"type": "number"}}}]}]}}


WHAT_A_METHOD_REFUSES = _what_a_method_refuses()


def _refused(*fragments: dict) -> dict:
    """One ``not`` of ``one_of_given`` fragments and more refused shapes."""
    return {"not": {"anyOf": [rule for fragment in fragments
                              for rule in fragment["not"]["anyOf"]]}}


class PlanRequest(Schema):
    machine: Optional[str] = Field(None, description="Machine id; the default machine if omitted.")
    method: MethodName = Field("quintic", description="Time law: `quintic`, the paper's (21); "
                                                      "`lspb`, linear segments with parabolic "
                                                      "blends; `toppra`, time-optimal along the "
                                                      "path (TOPP-RA); `min_jerk`, least "
                                                      "integrated squared jerk (CasADi, Ipopt); "
                                                      "`jerk_limited`, the shortest plan within "
                                                      "the rod speed, acceleration and jerk "
                                                      "limits (CasADi, Ipopt).")
    scenario: Optional[str] = Field(None, description="A preset from `GET /scenarios` used as the "
                                                      "request; fields given here override it.")
    path: Optional[PathSpec] = Field(None, description="The geometric path to follow (required "
                                                       "unless a scenario gives it).")
    duration: Optional[float] = Field(None, ge=MIN_DURATION, le=MAX_DURATION,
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
    start_rod_velocity: Optional[CylinderVector] = Field(
        None, description="Rod velocity at the start, m/s (positive extends): instead of "
                          "start_velocity, converted at the path's first pose.")
    start_rod_acceleration: Optional[CylinderVector] = Field(
        None, description="Rod acceleration at the start, m/s^2: instead of start_acceleration.")
    end_rod_velocity: Optional[CylinderVector] = Field(
        None, description="Rod velocity at the end, m/s: instead of end_velocity.")
    end_rod_acceleration: Optional[CylinderVector] = Field(
        None, description="Rod acceleration at the end, m/s^2: instead of end_acceleration.")
    start_jerk: JointVector = Field(
        default_factory=JointVector,
        description="Joint jerk at the start, rad/s^3: `jerk_limited` only, held for the "
                    "first 0.1 ms (a replan from a previous plan's state is then continuous in "
                    "jerk; a 422 naming it when the limits cannot hold it); not given, the jerk "
                    "is free at the start. Other methods refuse a non-zero one.")
    limits: LimitOverrides = Field(default_factory=LimitOverrides,
                                   description="Optional tighter rod limits, and the dynamic "
                                               "limits' switch.")
    load: Optional[LoadSpec] = Field(
        None, description="Payload and soil the plan is made for (omitted: an empty bucket and "
                          "no soil; inside /simulate: the simulation's payload and soil).")
    format: ResponseFormat = Field(
        "columns", description="Shape of a JSON answer: `columns`, this API's PlanResponse "
                               "(series per quantity); `joint_trajectory`, a ROS 2 "
                               "trajectory_msgs/JointTrajectory (joint_names, points). "
                               "`Accept: text/csv` answers a CSV table instead.")
    time_weight: Optional[float] = Field(
        None, ge=1e-3, le=1e9,
        description="`min_jerk` without a duration: the weight on T in time_weight T + integral "
                    "of squared jerk, rad^2/s^6 (default 1e4: near the fastest plan, smooth). "
                    "Refused (422 naming it) by the other methods and with a `duration`.")

    model_config = {
        "json_schema_extra": {**_refused(one_of_given("path", "scenario", exactly_one=False),
                                         {"not": {"anyOf": BOTH_BOUNDARY_SPACES}},
                                         WHAT_A_METHOD_REFUSES),
                              "allOf": [JERK_INPUTS_NEED_JERK_BOUNDING], "examples": [
            {"method": "quintic",
             "path": {"kind": "joint", "waypoints": [[0.0, -1.5708, -1.0472],
                                                     [0.3491, -1.0472, -0.3491]]}},
            {"method": "lspb",
             "path": {"kind": "levelling", "start": [3.5, -1.1], "end": [1.0, -1.1],
                      "bucket_angle": -2.4435}},
            {"scenario": "paper-digging", "method": "lspb"},
        ]},
    }

    @model_validator(mode="before")
    @classmethod
    def _scenario_filled_in(cls, data: Any) -> Any:
        """The scenario's fields under the ones given (a field given as null: the scenario's),
        so that the request is validated once, scenario included."""
        if not isinstance(data, dict) or not isinstance(data.get("scenario"), str):
            return data
        given = {k: v for k, v in data.items() if v is not None}
        return {**scenario_request(data["scenario"]), **given}

    @field_validator("path", mode="before")
    @classmethod
    def _path_shape(cls, path: Any) -> Any:
        if path is not None and not isinstance(path, dict):
            raise ValueError(f"expected an object with a \"kind\" ({', '.join(PATH_KINDS)}) and "
                             f"its fields, e.g. {PATH_EXAMPLE}; got {describe(path)}")
        if isinstance(path, dict) and "kind" not in path:
            raise ValueError(f"give the path's \"kind\": one of {', '.join(PATH_KINDS)}, e.g. "
                             f"{PATH_EXAMPLE}")
        return path

    @model_validator(mode="after")
    def _path_or_scenario(self):
        if self.path is None and self.scenario is None:
            raise ValueError("give a path, or a scenario that has one")
        for end in ("start", "end"):
            for rate in ("velocity", "acceleration"):
                if (f"{end}_{rate}" in self.model_fields_set
                        and getattr(self, f"{end}_rod_{rate}") is not None):
                    raise ValueError(f"give {end}_{rate} (joint, rad) or {end}_rod_{rate} "
                                     f"(cylinders, m), not both")
        check_moves(self.path)
        return self


def check_moves(spec) -> None:
    """``InvalidProblem`` for a Cartesian path, or a segment of one, along which the tip pose
    (x, y, bucket angle) does not change at all: no time law can traverse a path of zero length."""
    if spec is None:
        return
    if spec.kind in ("levelling", "digging"):
        turns = spec.kind == "digging" and spec.bucket_angle[0] != spec.bucket_angle[1]
        sags = spec.kind == "digging" and spec.depth != 0.0
        if list(spec.start) == list(spec.end) and not (turns or sags):
            raise InvalidProblem(
                f"the {spec.kind} path has zero length: start and end are the same point "
                f"{list(spec.start)} and the bucket angle does not change", field="path.end",
                value=list(spec.end), limit=f"different from path.start {list(spec.start)}")
    elif spec.kind == "cartesian":
        for i, (a, b) in enumerate(zip(spec.waypoints[:-1], spec.waypoints[1:])):
            if list(a) == list(b):
                raise InvalidProblem(f"tip waypoints {i} and {i + 1} are equal: every segment "
                                     "must move", field=f"path.waypoints.{i + 1}", value=list(b),
                                     limit=f"different from path.waypoints.{i}")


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
    force: list[float] = Field(description="Net hydraulic force the motion needs, N (positive "
                                           "pushes the rod out): inverse dynamics with the "
                                           "planned payload, soil and seal friction.")


class TipSeries(Schema):
    x: list[float] = Field(description="Tooth tip x, world frame, m.")
    y: list[float] = Field(description="Tooth tip y, world frame, m.")
    bucket_angle: list[float] = Field(description="Bucket angle psi in the world, rad.")


JointsPlan = per_joint("JointsPlan", JointSeries, "joint motion samples (rad, rad/s, rad/s^2, "
                       "rad/s^3).", "Joint motion.")
CylindersPlan = per_joint("CylindersPlan", CylinderSeries, "cylinder motion samples (m, m/s, "
                          "m/s^2).", "Cylinder motion.")


class CylinderSummary(Schema):
    peak_speed: float = Field(description="Largest |rod velocity| on a dense grid, m/s.")
    max_speed: float = Field(description="Rod speed limit used, m/s.")
    peak_extend_speed: float = Field(description="Largest extending rod speed, m/s.")
    max_extend_speed: float = Field(description="Extending speed limit used, m/s.")
    peak_retract_speed: float = Field(description="Largest retracting rod speed, m/s.")
    max_retract_speed: float = Field(description="Retracting speed limit used, m/s.")
    peak_acceleration: float = Field(description="Largest |rod acceleration| on a dense grid, "
                                                 "m/s^2.")
    max_acceleration: float = Field(description="Rod acceleration limit used, m/s^2.")
    peak_force: float = Field(description="Largest |required rod force|, N.")
    max_extend_force: float = Field(description="Force available extending: main relief x "
                                                "piston area, N (plans use at most 0.9 of it).")
    max_retract_force: float = Field(description="Force available retracting: main relief x "
                                                 "annulus area, N (plans use at most 0.9 of it).")
    peak_force_ratio: float = Field(description="Largest required over available force, in the "
                                                "direction the force acts, -.")
    peak_valve_ratio: Optional[float] = Field(
        description="Largest rod speed over the speed the fully open valve passes against "
                    "that force, - (plans keep it at most 0.9 with dynamics on; null where the "
                    "open valve cannot move the rod at all against the force needed, which "
                    "only a plan made with `limits.dynamics` false can ask: the ratio is "
                    "unbounded there).")
    peak_outlet_ratio: Optional[float] = Field(
        description="Largest rod speed over the steady speed at which its outlet chamber "
                    "reaches 0.97 x the port relief against that force (a load pushing against "
                    "the motion, such as a full bucket lowered), - (plans keep it at most 1 "
                    "with dynamics on; 0 where no speed reaches it; null where even a rod at "
                    "rest is beyond it, which only a plan made with `limits.dynamics` false can "
                    "ask: the ratio is unbounded there).")
    peak_jerk: Optional[float] = Field(
        None, description="Largest |rod jerk| of the motion returned (found exactly), m/s^3: "
                          "`jerk_limited` plans "
                          "(null for methods that do not bound it).")
    max_jerk: float = Field(description="Rod jerk limit, m/s^3 (bounded by `jerk_limited`).")


CylinderSummaries = per_joint("CylinderSummaries", CylinderSummary,
                              "peaks and limits (m/s, m/s^2).",
                              "Peak rod speed and acceleration per cylinder, with the limits "
                              "used.")


class PlanSummary(Schema):
    method: str = Field(description="Time law used.")
    duration: float = Field(description="Planned duration, s.")
    shortest_duration: Optional[float] = Field(
        description="Shortest duration this method allows on this path under the limits, s "
                    "(null when the method did not need to compute it).")
    sample_count: int = Field(description="Number of samples in every series.")
    sample_time: float = Field(description="Time between samples, s.")
    cylinders: CylinderSummaries = Field(description="Peak rod speed and acceleration, with "
                                                     "limits.")
    peak_pump_flow: float = Field(description="Largest total oil flow the rods draw, m^3/s.")
    max_pump_flow: Optional[float] = Field(None, description="Pump flow limit used, m^3/s "
                                                             "(null: none).")
    diagnostics: MethodDiagnostics = Field(
        default_factory=MethodDiagnostics,
        description="What the method reports besides the motion (solver status, iterations, "
                    "solve times, trapezoid rates), each field with its unit.")
    segment_durations: list[float] = Field(default_factory=list,
                                           description="Duration of each segment, s.")
    max_path_error: Optional[float] = Field(
        None, description="Cartesian paths: largest distance between the tip (forward "
                          "kinematics of the planned joints) and the path, over the samples, m.")
    scenario: Optional[str] = Field(None, description="The scenario the request used, if any.")


class PlanResponse(Schema):
    machine: str = Field(description="Machine id used.")
    t: list[float] = Field(description="Sample times from 0 to the duration, s.")
    joints: JointsPlan = Field(description="Joint angles and derivatives per sample.")
    cylinders: CylindersPlan = Field(description="Cylinder lengths and derivatives per sample.")
    tip: TipSeries = Field(description="Tooth tip pose per sample (m, m, rad).")
    summary: PlanSummary = Field(description="Duration, peaks and limits.")


class Scenario(Schema):
    """A named /plan request."""

    name: str = Field(description="Pass as `scenario` in a /plan request.")
    description: str = Field(description="What the preset plans.")
    request: PlanRequest = Field(description="The request body it stands for.")


class RosTime(Schema):
    """builtin_interfaces/Time or Duration: whole seconds and nanoseconds."""

    sec: int = Field(description="Whole seconds, s.")
    nanosec: int = Field(description="Nanoseconds past `sec`, 0..999999999, ns.")


class RosHeader(Schema):
    stamp: RosTime = Field(description="Time stamp: zero, the trajectory starts when executed.")
    frame_id: str = Field(description="Empty: joint trajectories have no frame.")


class RosJointTrajectoryPoint(Schema):
    """trajectory_msgs/JointTrajectoryPoint, values in the order of `joint_names`."""

    positions: list[float] = Field(description="Joint angles, rad.")
    velocities: list[float] = Field(description="Joint rates, rad/s (empty when not given).")
    accelerations: list[float] = Field(description="Joint accelerations, rad/s^2 (empty when "
                                                   "not given).")
    effort: list[float] = Field(description="Joint torques, N m (empty when not given).")
    time_from_start: RosTime = Field(description="Time of this point from the start.")


class RosJointTrajectory(Schema):
    """A ROS 2 trajectory_msgs/msg/JointTrajectory as JSON (`format: joint_trajectory`)."""

    header: RosHeader = Field(description="Message header.")
    joint_names: list[str] = Field(description="`boom`, `stick`, `bucket` (theta2, theta3, "
                                               "theta4).")
    points: list[RosJointTrajectoryPoint] = Field(description="One point per sample.")


CSV_DESCRIPTION = ("With `Accept: text/csv`: one row per sample, comma separated; the header "
                   "names each column by its JSON path and unit, e.g. `t [s]`, "
                   "`cylinders.boom.velocity [m/s]`.")
