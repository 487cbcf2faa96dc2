"""What a planner reports besides the motion: ``PlanDiagnostics`` on every ``PlanResult``.

Every method fills the segment durations; the others are the method's own (None: the method does
not report it). All frozen; ``reported()`` gives the reported fields (None left out, in the
reports too) as plain data: the answer's ``summary.diagnostics`` is that, less the fields the
summary states on their own.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields


@dataclass(frozen=True)
class ToppraReport:
    """TOPP-RA on one segment."""

    toppra_duration: float      # s: the time law toppra found, before any retiming
    grid_points: int            # path grid points of the last solve
    refinements: int            # local grid refinements after an exact peak search overshot
    tightenings: int            # rounds a moving law's rows were held tighter where a dynamic
                                # limit was crossed between grid points
    worst_ratio: float          # -: largest peak over limit of toppra's law
    solve_time: float           # s
    retimed_by: float           # -: the segment's shortest duration over toppra's (1: never)


@dataclass(frozen=True)
class TrapezoidRates:
    """LSPB's trapezoid on one segment, at its shortest duration (s the path parameter, 0..1)."""

    cruise_rate: float          # 1/s: ds/dt while cruising
    blend_acceleration: float   # 1/s^2: d2s/dt2 in the blends (a moving start: its first phase)
    blend_end: float            # -: s where the first blend ends
    blend_fraction: float       # -: share of the duration each blend takes (the first phase's)
    start_rate: float | None = None          # 1/s: ds/dt at a moving start (None: from rest)
    brake_start: float | None = None         # -: s where a moving start's trapezoid brakes
    brake_acceleration: float | None = None  # 1/s^2: -d2s/dt2 while it brakes


@dataclass(frozen=True)
class OptimiserReport:
    """One minimum-jerk solve (``min_jerk``), per segment."""

    status: str                 # Ipopt's return status
    iterations: int
    solve_time: float           # s
    build_time: float           # s: building the solver (0 when reused)
    jerk_cost: float            # rad^2/s^5: integral of the squared joint jerk
    time_cost: float            # rad^2/s^5: time_weight x duration (0 for a given duration)
    time_weight: float          # rad^2/s^6
    intervals: int              # constant-jerk (joint) or constant-snap (path) intervals
    time_stretch: float         # -: uniform stretch applied after the solve (1: none)


@dataclass(frozen=True)
class JerkSolverReport:
    """The jerk-limited optimiser on one segment (``jerk_limited``), its resolves summed."""

    iterations: int
    solve_time: float           # s
    build_time: float           # s
    start_jerk_held: bool       # True: a given start_jerk held (continuous); False: none given, free
    status: str                 # Ipopt's return status of the last solve
    stretch: float              # -: uniform stretch applied after the solve (1: none)
    duration: float             # s
    margin: float | None = None  # -: share of each limit the rows kept (None: stretched instead)


@dataclass(frozen=True)
class PlanDiagnostics:
    """A plan's report. Times in s from the plan's start; lengths in m."""

    segment_durations: tuple[float, ...] = ()
    switch_times: tuple[float, ...] | None = None   # where a time law's jerk may jump
    max_path_error: float | None = None              # m: Cartesian paths, over the samples
    toppra: tuple[ToppraReport, ...] | None = None
    trapezoids: tuple[TrapezoidRates, ...] | None = None
    solver: tuple[OptimiserReport | JerkSolverReport, ...] | None = None
    jerk_cost: float | None = None                   # rad^2/s^5, all segments
    time_cost: float | None = None                   # rad^2/s^5, all segments
    load_stretch: float | None = None                # -: stretch the planned load asked for

    def reported(self) -> dict:
        """The fields reported (not None), as plain dicts, lists and numbers."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None:
                continue
            if isinstance(value, tuple):
                value = [_given(asdict(v)) if hasattr(v, "__dataclass_fields__") else v
                         for v in value]
            out[f.name] = value
        return out


def _given(report: dict) -> dict:
    return {key: value for key, value in report.items() if value is not None}
