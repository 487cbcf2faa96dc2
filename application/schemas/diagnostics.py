"""``summary.diagnostics`` of a /plan answer: what each method reports besides the motion, typed
(the wire shape of ``planning.planners.diagnostics.PlanDiagnostics``, less the segment durations
and the path error the summary states on their own). A field a method does not report is left
out of the answer."""

from __future__ import annotations

from typing import Optional, Union

from pydantic import Field

from application.schemas.common import Schema


class ToppraDiagnostics(Schema):
    """TOPP-RA (`toppra`) on one segment."""

    toppra_duration: float = Field(description="Duration of the time law toppra found, before "
                                               "any retiming, s.")
    grid_points: int = Field(description="Points of the path grid (in s) of the last solve.")
    refinements: int = Field(description="Local grid refinements made after the exact peak "
                                         "search found a limit exceeded between grid points.")
    tightenings: int = Field(description="Rounds in which a plan from a moving state, which "
                                         "cannot be stretched, had its rows held tighter where "
                                         "a dynamic limit was crossed between grid points.")
    worst_ratio: float = Field(description="Largest peak over its limit of toppra's law (1: "
                                           "at a limit), dimensionless.")
    solve_time: float = Field(description="Time taken by the segment's solves, s.")
    retimed_by: float = Field(description="The segment's shortest duration over toppra's "
                                          "(1: not retimed), dimensionless.")


class TrapezoidDiagnostics(Schema):
    """LSPB's trapezoid on one segment at its shortest duration (s the path parameter, 0..1)."""

    cruise_rate: float = Field(description="ds/dt while cruising, 1/s.")
    blend_acceleration: float = Field(description="d2s/dt2 in the blends (from a moving start: "
                                                  "its first phase's), 1/s^2.")
    blend_end: float = Field(description="Path parameter s where the first blend ends, "
                                         "dimensionless.")
    blend_fraction: float = Field(description="Share of the duration each blend takes (from a "
                                              "moving start: the first phase's), dimensionless.")
    start_rate: Optional[float] = Field(None, description="ds/dt at a moving start, 1/s "
                                                          "(omitted: from rest).")
    brake_start: Optional[float] = Field(None, description="Path parameter s where a moving "
                                                           "start's trapezoid brakes.")
    brake_acceleration: Optional[float] = Field(None, description="-d2s/dt2 while a moving "
                                                                  "start's trapezoid brakes, "
                                                                  "1/s^2.")


class OptimiserDiagnostics(Schema):
    """One minimum-jerk solve (`min_jerk`) on a segment."""

    status: str = Field(description="Ipopt's return status.")
    iterations: int = Field(description="Ipopt iterations.")
    solve_time: float = Field(description="Time taken by the solve, s.")
    build_time: float = Field(description="Time taken to build the solver, s (0: reused).")
    jerk_cost: float = Field(description="Integral of the squared joint jerk, rad^2/s^5.")
    time_cost: float = Field(description="time_weight x duration, rad^2/s^5 (0 for a given "
                                         "duration).")
    time_weight: float = Field(description="Weight on the duration, rad^2/s^6.")
    intervals: int = Field(description="Optimiser intervals: constant jerk (joint paths) or "
                                       "constant snap (Cartesian paths).")
    time_stretch: float = Field(description="Uniform stretch in time applied after the solve "
                                            "(1: none), dimensionless.")


class JerkSolverDiagnostics(Schema):
    """The jerk-limited optimiser (`jerk_limited`) on one segment, its resolves summed."""

    iterations: int = Field(description="Ipopt iterations, all resolves.")
    solve_time: float = Field(description="Time taken by the solves, s.")
    build_time: float = Field(description="Time taken to build the solvers, s.")
    start_jerk_held: bool = Field(description="Whether a moving start's jerk was held "
                                              "(continuous); false: it was let jump.")
    status: str = Field(description="Ipopt's return status of the last solve.")
    stretch: float = Field(description="Uniform stretch in time applied after the solve (1: "
                                       "none), dimensionless.")
    duration: float = Field(description="The segment's duration, s.")
    margin: Optional[float] = Field(None, description="Share of each limit the optimiser's rows "
                                                      "kept, dimensionless (omitted: stretched "
                                                      "instead).")


class MethodDiagnostics(Schema):
    """What the method reports: each field only from the methods named."""

    switch_times: Optional[list[float]] = Field(
        None, description="Times where a time law's jerk may jump, s from the plan's start "
                          "(every method but `quintic` through joint waypoints).")
    toppra: Optional[list[ToppraDiagnostics]] = Field(
        None, description="`toppra`: per segment.")
    trapezoids: Optional[list[TrapezoidDiagnostics]] = Field(
        None, description="`lspb`: per segment.")
    solver: Optional[list[Union[OptimiserDiagnostics, JerkSolverDiagnostics]]] = Field(
        None, description="`min_jerk` and `jerk_limited`: the optimiser, per segment.")
    jerk_cost: Optional[float] = Field(None, description="`min_jerk`: integral of the squared "
                                                         "joint jerk, all segments, rad^2/s^5.")
    time_cost: Optional[float] = Field(None, description="`min_jerk`: time_weight x duration, "
                                                         "all segments, rad^2/s^5.")
    load_stretch: Optional[float] = Field(
        None, description="`min_jerk`: uniform stretch in time the dynamic limits of the load "
                          "asked for (omitted: none), dimensionless.")
