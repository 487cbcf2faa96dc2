"""Conversions between the /simulate schemas and the simulation library."""

from __future__ import annotations

from application.encoding import columns
from planning.kinematics.cylinders import cylinder_derivatives
from planning.machine.model import JOINTS
from planning.simulation.controller import GAIN_SETS, Controller, PidGains
from planning.simulation.soil import SOILS, Soil


def controller_of(spec) -> Controller:
    """The library's controller for a controller schema."""
    if spec.kind == "none":
        return Controller("none", None, spec.sample_time)
    base = GAIN_SETS[spec.gains]
    overrides = [getattr(spec, name) for name in JOINTS]
    if any(o.model_fields_set for o in overrides):
        gains = {key: tuple(getattr(o, key) if getattr(o, key) is not None
                            else getattr(base, key)[j] for j, o in enumerate(overrides))
                 for key in ("kp", "ki", "kd", "n")}
        base = PidGains(f"{base.name}+overrides", **gains)
    return Controller("pid", base, spec.sample_time, spec.load_compensation)


def soil_of(spec) -> Soil | None:
    """The library's soil for a soil schema (a category, or a resistance of one's own)."""
    if spec is None:
        return None
    if spec.specific_cutting_resistance is not None:     # the schema gives exactly one
        return Soil("custom", spec.specific_cutting_resistance, spec.normal_ratio)
    base = SOILS[spec.category]
    return Soil(base.name, base.specific_cutting_resistance_pa, spec.normal_ratio,
                base.description)


def simulation_payload(machine, result) -> dict:
    """The ``SimulateResponse`` payload (numpy arrays, serialised by ``NumpyJSONResponse``)."""
    j, c, s = result.joints, result.cylinders, result.summary
    # Each cylinder moves one joint: joint rate = rod rate / (dL/dtheta), and by virtual work the
    # joint torque of the rod force is force * dL/dtheta.
    desired_slope = cylinder_derivatives(machine, j.desired)[1]
    actual_slope = cylinder_derivatives(machine, j.actual)[1]
    joint_series = {"desired": j.desired, "actual": j.actual,
                    "desired_velocity": c.velocity_desired / desired_slope,
                    "actual_velocity": c.velocity_actual / actual_slope,
                    "effort": c.force * actual_slope}
    joints = {name: dict(zip(joint_series, series)) for name, *series in
              zip(JOINTS, *(columns(value) for value in joint_series.values()))}
    cylinder_series = {key: getattr(c, key) for key in (
        "desired", "actual", "error", "force", "pressure_piston", "pressure_rod", "command")}
    cylinder_series["desired_velocity"] = c.velocity_desired
    cylinder_series["actual_velocity"] = c.velocity_actual
    cylinders = {name: dict(zip(cylinder_series, series)) for name, *series in
                 zip(JOINTS, *(columns(value) for value in cylinder_series.values()))}
    tip = {key: getattr(result.tip, key) for key in ("desired_x", "desired_y", "actual_x",
                                                     "actual_y", "error_x", "error_y")}
    figures = {name: {"max_abs_error": float(s.max_abs_error[i]),
                      "rms_error": float(s.rms_error[i]),
                      "peak_force": float(s.peak_force[i]),
                      "peak_pressure": float(s.peak_pressure[i]),
                      "valve_saturated": bool(s.valve_saturated[i]),
                      "relief_opened": bool(s.relief_opened[i]),
                      "oil_column_hz": float(s.oil_column_hz[i])}
               for i, name in enumerate(JOINTS)}
    return {
        "machine": machine.id, "t": result.t, "joints": joints, "cylinders": cylinders,
        "tip": tip,
        "summary": {
            "controller": s.controller,
            "actuator": s.actuator, "cylinders": figures,
            "tip_max_abs_error_x": s.tip_max_abs_error_x,
            "tip_max_abs_error_y": s.tip_max_abs_error_y,
            "tip_rms_error_x": s.tip_rms_error_x, "tip_rms_error_y": s.tip_rms_error_y,
            "saturated": s.saturated, "oil_column_coupled_hz": s.oil_column_coupled_hz,
            "simulated_time": s.simulated_time_s, "wall_time": s.wall_time_s,
            "real_time_factor": s.real_time_factor, "plant_steps": s.plant_steps,
        },
    }
