"""Conversions between the wire schemas and the planning library's types."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from application.encoding import columns
from application.schemas.plan import PlanRequest
from application.settings import ApplicationSettings
from planning.dynamics.load import Load
from planning.errors import InvalidProblem, PlanningError
from planning.kinematics.cylinders import cylinder_motion, joint_angles
from planning.machine.model import JOINTS, Machine
from planning.paths.joint_paths import refuse_repeated
from planning.paths.tip_paths import LinePath, ParabolaPath, SplinePath
from planning.planners.boundary import end_poses, joint_rates_from_rods
from planning.planners.problem import (BoundaryState, CartesianPath, JointPath, PlanProblem,
                                       PlanResult, RodLimits)


def path_of(spec, machine: Machine):
    """The planning library's path for a (validated) path schema."""
    if spec.kind == "joint":
        return JointPath(np.array(spec.waypoints, dtype=float))
    if spec.kind == "cylinders":
        lengths = np.array(spec.waypoints, dtype=float)
        refuse_repeated(lengths, "m")    # in the lengths the client gave, not their angles
        return JointPath(joint_angles(machine, lengths, field="path.waypoints", rows=True))
    if spec.kind == "levelling":
        psi = spec.bucket_angle
        return CartesianPath((LinePath(tuple(spec.start), tuple(spec.end), (psi, psi)),),
                             "levelling")
    if spec.kind == "digging":
        return CartesianPath((ParabolaPath(tuple(spec.start), tuple(spec.end), spec.depth,
                                           tuple(spec.bucket_angle)),), "digging")
    waypoints = np.array(spec.waypoints, dtype=float)
    if spec.interpolation == "spline":
        return CartesianPath((SplinePath(waypoints, machine.segment_lengths[2]),), "cartesian")
    return CartesianPath(tuple(LinePath(tuple(a[:2]), tuple(b[:2]), (a[2], b[2]))
                               for a, b in zip(waypoints[:-1], waypoints[1:])), "cartesian")


def machine_detail(machine: Machine) -> dict:
    """The ``MachineDetail`` payload of a machine."""
    constants = machine.linkage_constants
    return {
        "id": machine.id, "name": machine.name, "estimated": machine.estimated,
        "pins": {body: {name: list(point) for name, point in pins.items()}
                 for body, pins in machine.pins.items()},
        "linkage": {"rocker": machine.rocker, "link": machine.link,
                    "assembly_sign": machine.assembly_sign},
        "joint_limits": {name: machine.joint_limits[j].tolist() for j, name in enumerate(JOINTS)},
        "cylinders": {c.name: {"min_length": c.min_length, "max_length": c.max_length,
                               "stroke": c.stroke, "max_speed": c.max_speed,
                               "max_acceleration": c.max_acceleration, "max_jerk": c.max_jerk,
                               "bore": c.bore,
                               "rod": c.rod, "mass": c.mass} for c in machine.cylinders},
        "masses": {b.name: {"mass": b.mass, "com": list(b.com), "inertia": b.inertia}
                   for b in machine.bodies},
        "segment_lengths": list(machine.segment_lengths),
        "o1_height": machine.o1_height,
        "paper_constants": {name: float(value) for name, value in vars(constants).items()},
    }


def pump_flow_limit(request: PlanRequest, machine: Machine) -> float | None:
    """The pump flow limit (m^3/s) a request asks for, or None."""
    limits = [request.limits.max_pump_flow]
    if request.limits.use_machine_pump_flow:
        if "pump_flow_m3ps" not in machine.extras:
            raise InvalidProblem(f"machine {machine.id} states no pump flow",
                                 field="limits.use_machine_pump_flow", value=True)
        from planning.simulation.hydraulics import usable_pump_flow

        limits.append(usable_pump_flow(machine))
    limits = [value for value in limits if value is not None]
    return min(limits) if limits else None


def load_of(request: PlanRequest, machine: Machine, default: Load | None = None) -> Load:
    """The load a request plans for: its own ``load``, else ``default`` (the simulation's),
    else an empty bucket and no soil."""
    from application.simulation import soil_of

    if request.load is None:
        return default if default is not None else Load()
    return Load.of(machine, request.load.payload, soil_of(request.load.soil))


def boundary_state(request: PlanRequest, machine: Machine, path) -> BoundaryState:
    """The joint boundary state of a request: its joint rates, the rod rates it gives instead
    converted at the path's first or last pose."""
    rates = []
    for end, pose in (("start", 0), ("end", 1)):
        velocity, acceleration = (np.array(getattr(request, f"{end}_{rate}").as_list())
                                  for rate in ("velocity", "acceleration"))
        rods = [getattr(request, f"{end}_rod_{rate}") for rate in ("velocity", "acceleration")]
        if any(rod is not None for rod in rods):
            velocity, acceleration = joint_rates_from_rods(
                machine, end_poses(machine, path)[pose], velocity, acceleration,
                *(None if rod is None else rod.as_list() for rod in rods))
        rates += [velocity, acceleration]
    given = "start_jerk" in request.model_fields_set     # else free at the start
    stated = [bool({f"{end}_acceleration", f"{end}_rod_acceleration"} & request.model_fields_set)
              for end in ("start", "end")]
    return BoundaryState(*rates, np.array(request.start_jerk.as_list()) if given else None,
                         start_acceleration_given=stated[0], end_acceleration_given=stated[1])


def as_given(error: PlanningError, request: PlanRequest, problem: PlanProblem) -> PlanningError:
    """``error`` as the client wrote the request: when it names a joint boundary rate
    (``start_velocity``, ``start_velocity.boom``...) that the request gave as the rod rate
    (``start_rod_velocity``...), it names the rod field, with the rod rates sent as its value and
    its limit in rod rates (m/s, m/s^2) too:

    - a joint rate refused (3 rates, or one joint's: must be zero, misses the path) is converted
      by the linkage at the path's end pose (L' = L_th th', L'' = L_thth th'^2 + L_th th'');
    - a rate along the path refused as too fast (a path rate s' or s'' and the fastest one, one
      number each) gives the rod rates sent scaled by fastest / given (rod rates along the path
      are proportional to it);
    - a rod rate already (``Infeasible`` of one joint: a rod past its limit) stays as it is.

    Any other error is returned as it is."""
    base, _, joint = (error.field or "").partition(".")
    end, _, rate = base.partition("_")
    rod_field = f"{end}_rod_{rate}"
    if rate not in ("velocity", "acceleration") or getattr(request, rod_field, None) is None:
        return error
    renamed = rod_field + (f".{joint}" if joint else "")
    sent = getattr(request, rod_field).as_list()
    value, limit = error.value, error.limit
    q = end_poses(problem.machine, problem.path)[0 if end == "start" else 1]
    qd = getattr(problem.boundary, f"{end}_velocity")
    j = JOINTS.index(joint) if joint else None

    def rod(joint_rate):
        numbers = np.asarray(joint_rate if joint_rate is not None else [], dtype=object)
        if numbers.size not in (1, 3) or not all(isinstance(x, (int, float))
                                                 for x in numbers.ravel()):
            return joint_rate              # not a rate (None, the methods that can hold it...)
        given = np.broadcast_to(np.asarray(joint_rate, dtype=float), (3,))   # (each rod has
        motion = (cylinder_motion(problem.machine, q[None], given[None], np.zeros((1, 3)))[1]
                  if rate == "velocity" else      # its own joint: one joint's is its column)
                  cylinder_motion(problem.machine, q[None], qd[None], given[None])[2])[0]
        return float(motion[j]) if j is not None else motion.tolist()

    if j is not None:
        if isinstance(error, InvalidProblem):
            value, limit = sent[j], rod(limit)
    elif isinstance(value, (list, tuple)) and len(value) == 3:
        value, limit = sent, rod(limit)
    elif isinstance(value, (int, float)) and value:
        scale = limit / value if isinstance(limit, (int, float)) else None
        value, limit = sent, None if scale is None else [r * scale for r in sent]
    return type(error)(f"{renamed} (converted to the joint rate {error.field} at the path's "
                       f"{'first' if end == 'start' else 'last'} pose): {error.message}",
                       field=renamed, value=value, limit=limit, details=error.details)


@lru_cache(maxsize=64)
def rod_limits(machine: Machine, max_speed: tuple, max_acceleration: tuple,
               max_extend_speed: tuple, max_retract_speed: tuple, max_pump_flow: float | None,
               max_jerk: tuple) -> RodLimits:
    """``RodLimits.of`` these overrides (tuples of three, None entries the machine's), one
    object per distinct set: the dynamic limits made from it (``constraints.dynamic_limits``,
    about 0.2 ms) are kept with it, so the requests that share limits (most: the machine's own)
    share them too. Its arrays are read-only."""
    limits = RodLimits.of(machine, max_speed, max_acceleration, max_extend_speed,
                          max_retract_speed, max_pump_flow, max_jerk)
    for value in vars(limits).values():
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
    return limits


def plan_problem(request: PlanRequest, machine: Machine, settings: ApplicationSettings,
                 load: Load | None = None) -> PlanProblem:
    """A ``PlanProblem`` from a validated ``PlanRequest``; ``load``: the default load (a
    simulation's) when the request states none."""
    path = path_of(request.path, machine)
    return PlanProblem(
        load=load_of(request, machine, load),
        dynamic_limits=request.limits.dynamics,
        machine=machine,
        path=path,
        limits=rod_limits(machine, *(tuple(given.as_list()) for given in (
            request.limits.max_speed, request.limits.max_acceleration,
            request.limits.max_extend_speed, request.limits.max_retract_speed)),
            pump_flow_limit(request, machine), tuple(request.limits.max_jerk.as_list())),
        boundary=boundary_state(request, machine, path),
        duration=request.duration,
        sample_time=request.sample_time,
        max_samples=settings.max_samples,
        time_weight=request.time_weight,
        budget_s=settings.plan_budget_s,
    )


def plan_payload(machine: Machine, result: PlanResult, request: PlanRequest) -> dict:
    """The ``PlanResponse`` payload (numpy arrays, serialised by ``NumpyJSONResponse``)."""
    joints, cylinders = result.joints, result.cylinders
    peaks, limits = result.peaks, result.limits
    joint_columns = [columns(a) for a in (joints.q, joints.qd, joints.qdd, joints.qddd)]
    cylinder_columns = [columns(a) for a in (cylinders.length, cylinders.displacement,
                                              cylinders.velocity, cylinders.acceleration,
                                              result.forces)]
    force = result.force_peaks
    per_cylinder = {      # the summary's entry of each cylinder: wire name -> (3,) values
        "peak_speed": peaks.speed, "max_speed": limits.max_speed,
        "peak_extend_speed": peaks.extend_speed, "max_extend_speed": limits.max_extend_speed,
        "peak_retract_speed": peaks.retract_speed, "max_retract_speed": limits.max_retract_speed,
        "peak_acceleration": peaks.acceleration, "max_acceleration": limits.max_acceleration,
        "peak_force": force.peak_force, "max_extend_force": force.max_extend_force,
        "max_retract_force": force.max_retract_force, "peak_force_ratio": force.peak_force_ratio,
        "peak_valve_ratio": force.peak_valve_ratio, "peak_outlet_ratio": force.peak_outlet_ratio,
        "peak_jerk": peaks.jerk, "max_jerk": limits.max_jerk}
    tip = columns(result.tip)
    return {
        "machine": machine.id,
        "t": joints.t,
        "joints": {name: dict(zip(("angle", "velocity", "acceleration", "jerk"),
                                  (c[j] for c in joint_columns)))
                   for j, name in enumerate(JOINTS)},
        "cylinders": {name: dict(zip(("length", "displacement", "velocity", "acceleration",
                                      "force"),
                                     (c[j] for c in cylinder_columns)))
                      for j, name in enumerate(JOINTS)},
        "tip": {"x": tip[0], "y": tip[1], "bucket_angle": tip[2]},
        "summary": {
            "method": result.method,
            "duration": result.duration,
            "shortest_duration": result.shortest_duration,
            "sample_count": int(joints.t.size),
            "sample_time": request.sample_time,
            "cylinders": {name: {key: _finite_or_none(values, j)
                                 for key, values in per_cylinder.items()}
                          for j, name in enumerate(JOINTS)},
            "peak_pump_flow": peaks.pump_flow,
            "max_pump_flow": limits.max_pump_flow,
            "diagnostics": {k: v for k, v in result.diagnostics.reported().items()
                            if k not in ("segment_durations", "max_path_error")},
            "segment_durations": list(result.diagnostics.segment_durations),
            "max_path_error": result.diagnostics.max_path_error,
            "scenario": request.scenario,
        },
    }


def _finite_or_none(values, j: int):
    """A summary value of cylinder ``j`` as a float, or None where it has none (a method that
    does not bound the jerk) or it is unbounded (a valve that cannot move its rod)."""
    if values is None or not np.isfinite(values[j]):
        return None
    return float(values[j])
