"""``POST /simulate``: run a plan on the dynamic model (Pinocchio, hydraulics, digital PID)."""

from __future__ import annotations

from typing import Any, ClassVar, Literal, Optional, Union

from pydantic import Field

from application.schemas.common import Schema, per_joint
from application.schemas.plan import PlanRequest, ResponseFormat, SoilSpec


class GainOverrides(Schema):
    """Gains of equation (22) for one cylinder; omitted entries keep the chosen gain set's."""

    kp: Optional[float] = Field(None, ge=0, le=1e4, description="Proportional gain k_p, 1/s "
                                                                "(rod velocity per rod error).")
    ki: Optional[float] = Field(None, ge=0, le=1e6, description="Integral gain k_i, 1/s^2.")
    kd: Optional[float] = Field(None, ge=0, le=1e3, description="Derivative gain k_d, -.")
    n: Optional[float] = Field(None, ge=0, le=1e4, description="Derivative filter coefficient "
                                                               "N, 1/s (N Ts must stay below 2).")


class PidControllerSpec(Schema):
    """Per cylinder, the digital PID of equation (22) on the rod displacement error, its output a
    rod velocity added to the plan's (feedforward)."""

    kind: Literal["pid"] = Field(description="`pid`: feedforward plus equation (22).")
    gains: Literal["tuned", "paper_table1"] = Field(
        "tuned", description="Gain set: `tuned` (default; tuned on this plant, see README) or "
                             "`paper_table1` (Table 1 of the paper; unstable on this plant).")
    boom: GainOverrides = Field(default_factory=GainOverrides, description="Boom overrides.")
    stick: GainOverrides = Field(default_factory=GainOverrides, description="Stick overrides.")
    bucket: GainOverrides = Field(default_factory=GainOverrides, description="Bucket overrides.")
    sample_time: float = Field(0.005, ge=1e-3, le=0.05, description="Controller sample time Ts, "
                                                                     "s (the paper's 5 ms).")
    load_compensation: bool = Field(
        False, description="Valves follow the measured load too: each cylinder's net force from "
                           "its chamber pressures and the planned force, each through a 0.1 s "
                           "first-order filter, differ by what the plan did not know (a stronger "
                           "soil, a heavier bucket), and the valve inverse is taken at the "
                           "planned force plus that difference. Hydraulic actuator only.")


class NoControllerSpec(Schema):
    """Feedforward only: the plan's rod velocities turned into valve commands."""

    kind: Literal["none"] = Field(description="`none`: feedforward only.")
    sample_time: float = Field(0.005, ge=1e-3, le=0.05, description="Command sample time, s.")


ControllerSpec = Union[PidControllerSpec, NoControllerSpec]


class SimulatedPlan(PlanRequest):
    """A /plan request inside /simulate. Its answer is the simulation's, so its own `format`
    stays `columns`; the /simulate request has a `format` of its own."""

    format: Literal["columns"] = Field(
        "columns", description="Must stay `columns`: give `format` on the /simulate request.")


class SimulateRequest(Schema):
    machine: Optional[str] = Field(None, description="Machine id; the plan's, else the default.")
    plan: SimulatedPlan = Field(description="A /plan request body (or `{\"scenario\": name}`).")
    controller: ControllerSpec = Field(default_factory=lambda: PidControllerSpec(kind="pid"),
                                       discriminator="kind",
                                       description="`{\"kind\": \"pid\"}` or `{\"kind\": "
                                                   "\"none\"}`.")
    actuator: Literal["hydraulic", "force"] = Field(
        "hydraulic", description="`hydraulic`: valve, chambers and oil compressibility; `force`: "
                                 "an ideal force actuator, for comparison.")
    payload: float = Field(0.0, ge=0, le=5000, description="Soil in the bucket, kg.")
    soil: Optional[SoilSpec] = Field(None, description="Digging resistance; none if omitted.")
    model_error: float = Field(1.0, ge=0.2, le=5.0, description="Plant masses over the "
                                                                "controller's nominal ones, -.")
    plant_step: float = Field(1e-3, ge=1e-4, le=1e-3, description="Plant integration step, s.")
    format: ResponseFormat = Field(
        "columns", description="Shape of a JSON answer: `columns`, SimulateResponse; "
                               "`joint_trajectory`, the simulated motion as a ROS 2 "
                               "trajectory_msgs/JointTrajectory (actual angles, rates, and the "
                               "cylinders' joint torques as effort). `Accept: text/csv` answers "
                               "a CSV table instead. The plan's own `format` must stay unset.")
    hold_time: float = Field(0.0, ge=0, le=30, description="Time simulated past the plan's end "
                                                           "holding its last pose, s.")
    supply: Literal["constant", "pump"] = Field(
        "constant", description="`constant`: the valves' supply at the main relief pressure, "
                                "unlimited flow; `pump`: the machine file's fixed-displacement "
                                "pump (pump_flow_m3ps, m^3/s) into a supply line "
                                "(supply_volume_m3, m^3), its pressure a state (Pa), the main "
                                "relief dumping what the valves do not take. The controller's "
                                "feedforward plans for the planned load: the plan's `load` when "
                                "stated, else this request's payload and soil.")

    example: ClassVar[str] = '{"plan": {"scenario": "paper-digging"}, "soil": "II"}'

    @classmethod
    def accept(cls, data: Any) -> Any:
        if isinstance(data, dict) and "plan" not in data and {"path", "scenario"} & set(data):
            raise ValueError('this looks like a /plan body: /simulate takes it as its "plan", '
                             'e.g. {"plan": {"scenario": "paper-digging"}, "payload": 200}')
        return data

    model_config = {"json_schema_extra": {"examples": [
        {"plan": {"scenario": "paper-digging"}, "controller": {"kind": "pid"}},
        {"plan": {"scenario": "paper-levelling"}, "controller": {"kind": "none"},
         "payload": 200, "soil": "II"},
    ]}}


class JointTrack(Schema):
    desired: list[float] = Field(description="Planned joint angle, rad.")
    actual: list[float] = Field(description="Simulated joint angle, rad.")
    desired_velocity: list[float] = Field(description="Planned joint rate, rad/s.")
    actual_velocity: list[float] = Field(description="Simulated joint rate, rad/s.")
    effort: list[float] = Field(description="Joint torque of the net cylinder force (force x "
                                            "dL/dtheta), N m.")


class CylinderTrack(Schema):
    desired: list[float] = Field(description="Planned rod displacement, m.")
    actual: list[float] = Field(description="Simulated rod displacement, m.")
    error: list[float] = Field(description="Desired minus actual rod displacement, m.")
    desired_velocity: list[float] = Field(description="Planned rod velocity, m/s (positive "
                                                      "extends).")
    actual_velocity: list[float] = Field(description="Simulated rod velocity, m/s.")
    force: list[float] = Field(description="Net hydraulic force, positive extending, N.")
    pressure_piston: list[float] = Field(description="Piston chamber pressure (gauge), Pa.")
    pressure_rod: list[float] = Field(description="Rod chamber pressure (gauge), Pa.")
    command: list[float] = Field(description="Valve command held from this sample, -1..1.")


class TipTrack(Schema):
    desired_x: list[float] = Field(description="Planned tip x, world frame, m.")
    desired_y: list[float] = Field(description="Planned tip y, world frame, m.")
    actual_x: list[float] = Field(description="Simulated tip x (FK of simulated joints), m.")
    actual_y: list[float] = Field(description="Simulated tip y (FK of simulated joints), m.")
    error_x: list[float] = Field(description="Desired minus actual tip x, m.")
    error_y: list[float] = Field(description="Desired minus actual tip y, m.")


JointsTrack = per_joint("JointsTrack", JointTrack, "joint angles (rad).", "Joint tracking.")
CylindersTrack = per_joint("CylindersTrack", CylinderTrack, "rod tracking (m, N, Pa).",
                           "Cylinder tracking.")


class CylinderFigures(Schema):
    max_abs_error: float = Field(description="Largest |rod displacement error|, m.")
    rms_error: float = Field(description="RMS rod displacement error, m.")
    peak_force: float = Field(description="Largest |net hydraulic force|, N.")
    peak_pressure: float = Field(description="Largest chamber pressure, Pa.")
    valve_saturated: bool = Field(description="The valve command reached +-1 at some sample.")
    relief_opened: bool = Field(description="A port relief opened at some plant step.")
    oil_column_hz: float = Field(description="Oil-column natural frequency at the start pose, "
                                             "the other joints locked, Hz.")


CylindersFigures = per_joint("CylindersFigures", CylinderFigures, "tracking figures.",
                             "Per-cylinder figures.")


class SimulationSummarySchema(Schema):
    controller: str = Field(description="Controller kind and gain set used (`pid:tuned`, `none`, "
                                        "...; `+load_compensation` when it is on).")
    actuator: str = Field(description="Actuator model used.")
    cylinders: CylindersFigures = Field(description="Errors, peaks and flags of each cylinder.")
    tip_max_abs_error_x: float = Field(description="Largest |tip error| in x, m.")
    tip_max_abs_error_y: float = Field(description="Largest |tip error| in y, m.")
    tip_rms_error_x: float = Field(description="RMS tip error in x, m.")
    tip_rms_error_y: float = Field(description="RMS tip error in y, m.")
    saturated: bool = Field(description="Any valve saturated or any relief opened.")
    oil_column_coupled_hz: list[float] = Field(description="The chain's three oil-column modes "
                                                           "at the start pose, Hz.")
    simulated_time: float = Field(description="Simulated time, s.")
    wall_time: float = Field(description="Wall time of the simulation, s.")
    real_time_factor: float = Field(description="Simulated time over wall time, -.")
    plant_steps: int = Field(description="Plant integration steps taken.")


class SimulateResponse(Schema):
    machine: str = Field(description="Machine id used.")
    t: list[float] = Field(description="Controller sample times, s.")
    joints: JointsTrack = Field(description="Planned and simulated joint angles.")
    cylinders: CylindersTrack = Field(description="Planned and simulated cylinder quantities.")
    tip: TipTrack = Field(description="Planned and simulated tooth tip.")
    summary: SimulationSummarySchema = Field(description="Errors, peaks, saturation, timing.")
