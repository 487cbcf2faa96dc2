"""The solve loop shared by the joint-space and the path formulations.

1. Take a built solver for the formulation's structure from the cache (build it once).
2. Solve from the quintic-like initial guess: minimum jerk in the given duration, or
   ``time_weight * T + integral of jerk^2`` with the duration free.
3. Re-check the exact motion on a dense grid. The rod rows hold (1 - margin) of each limit at the
   knots; if a limit is still crossed between knots, a free-time rest-to-rest plan is slowed down
   uniformly (rod speeds scale with 1/factor, accelerations with 1/factor^2: exact), otherwise
   the rows around each crossing are tightened by what the motion crossed there (``tightened``;
   the joint ranges by their excursion) and the problem solved again, warm.
4. A given duration: Ipopt is slow to prove a problem infeasible, so feasibility comes first.
   When the duration is below what a quintic through the waypoints needs (a cheap estimate), the
   fastest plan is solved for first (free time with a time weight that makes jerk negligible,
   re-checked like any other); shorter than it is ``Infeasible``, naming its duration (rounded up
   to 0.1 ms) as the shortest feasible one, and otherwise the minimum-jerk solve starts from it
   (slowed down to the duration when the motion is rest to rest). Above the estimate the solve
   starts from the quintic, and falls back to the same diagnosis if it fails. Rest to rest, every
   duration from the fastest plan's up is feasible by construction, since slowing a plan down
   uniformly only lowers its rod peaks; the rows are tightened at most to what that slowed-down
   plan keeps, so every re-solve has a feasible start. If the solve from it still fails, or its
   plan still crosses a limit between rows after the tightenings, that slowed-down fastest plan
   is returned, with a status that says so. Otherwise ``SolverFailed``.

The formulation (``joint_problem.JointFormulation``, ``path_problem.PathFormulation``) supplies the
symbolic problem, bounds, guesses and the motion of a solution; nothing here knows which it is.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from planning.errors import BudgetExceeded, Infeasible, SolverFailed
from planning.optimisation.checks import (DENSE_POINTS_PER_INTERVAL, DenseCheck, dense_check,
                                          row_ratios, squared_jerk_integral)
from planning.optimisation.frozen_rows import PASSES, REPAIRS
from planning.optimisation.motion import JointMotion, PathMotion
from planning.optimisation.nlp import NlpSpec
from planning.optimisation.result import MinJerkResult
from planning.optimisation.solver import SOLVERS, Bounds, BuiltSolver, Multipliers, SolveOutcome
from planning.planners.problem import RodLimits

CONSTRAINT_MARGIN = 5e-3
"""Relative margin of the rod rows of a formulation that states none (``constraint_margin``):
they hold 99.5 % of each limit."""
ACCEPTED_RATIO = 1.0 - 1e-5
"""Largest dense peak / limit accepted (room for a peak between dense points, as the quintic
planner leaves)."""
RANGE_TOLERANCE = 1e-12
"""rad: joint-range excursion of the motion (its exact extrema) that counts as inside: rounding
(a waypoint on a range's end); anything more narrows the ranges and solves again."""
WAYPOINT_TOLERANCE = 1e-6
"""Largest miss (rad, rad/s, rad/s^2) of a waypoint or end state by the integrated motion."""
STRETCH_SLACK = 1e-9
"""Relative extra on an exact stretch factor: scaled by it exactly, the peak lands on
``ACCEPTED_RATIO`` and rounding puts it above about half the time (0.99999000000000002 on
paper-levelling), which threw away a good plan for a re-solve at a needlessly tight margin."""
STRETCH_KEPT = 2e-3
"""The fastest plan (whose duration a refusal names as the shortest) that crosses a limit between
its rows is slowed down uniformly when that costs at most this (relative); a larger slow-down is
kept only if tightening the rows where it crosses and solving again (``tightened``) gives no
faster plan. F34's fastest plan under a pump-flow limit crossed the stick's acceleration limit
by 1.8 % inside its first interval: slowed down 0.9 %, 1.2708 s; tightened there, 1.2613 s.
(Every free-time plan so: paper-levelling 2.049 -> 2.042 s, but 21 -> 28 iterations.)"""
MAX_TIGHTENINGS = 2
TIGHTENING = 1.5
"""A row's margin grows by this times what the motion crossed its limit by near it (-)..."""
TIGHTENING_EXTRA = 1e-4
"""... and by this (-): a re-solved crossing lands inside its limit."""
SHORTEST_TIME_WEIGHT = 1e6
"""rad^2/s^6: time weight of the fastest-plan solve. From 1e6 to 1e7 the fastest plans of the test
problems agree to 1e-4 s: the rod limits, not the jerk, stop the plan there."""
SHORTEST_RETRY_WEIGHT = 1e4
"""rad^2/s^6: with jerk that cheap, a pump-flow limited plan lets the flow bulge between its rows
(4 % on a test problem), and slowing it down to the limits costs as much; a plan whose jerk still
counts does not, so when the fastest plan needed more than a margin's worth of slowing down, a
solve at this weight is tried too and the faster verified plan kept."""
FALLBACK_STATUS = "Fastest_Plan_Slowed_Down"
"""Status of a plan that is the fastest plan stretched to the requested duration (see above)."""
INFEASIBLE_STATUSES = frozenset({"Infeasible_Problem_Detected", "Restoration_Failed",
                                 "Not_Enough_Degrees_Of_Freedom"})


class Formulation(Protocol):
    """What the loop needs from a problem formulation."""

    key: tuple
    intervals: int
    rest_to_rest: bool

    limits: RodLimits
    constraint_margin: float     # relative margin of the rod rows (optional: CONSTRAINT_MARGIN)

    def spec(self) -> NlpSpec: ...
    def bounds(self, duration: float | None, margin: float, range_shrink: float) -> Bounds: ...
    def parameters(self, time_weight: float, scale: float) -> np.ndarray: ...
    def guess(self, duration: float | None, time_weight: float = 0.0
              ) -> tuple[np.ndarray, float]: ...
    def duration_lower_bound(self) -> float: ...
    def quintic_duration(self) -> float: ...
    def motion(self, x: np.ndarray) -> JointMotion | PathMotion: ...
    def decision(self, motion) -> np.ndarray: ...
    def waypoint_times(self, motion) -> np.ndarray: ...
    def waypoint_error(self, motion) -> float: ...


@dataclass(frozen=True)
class _Verified:
    """A solution that passed the dense re-check."""

    motion: JointMotion | PathMotion
    check: DenseCheck
    margin: float
    stretch: float
    status: str


class _Run:
    """One call: a checked-out solver, the deadline, and the effort spent so far."""

    def __init__(self, formulation: Formulation, solver: BuiltSolver, machine,
                 budget_s: float, deadline: float) -> None:
        self.f = formulation
        self.solver = solver
        self.machine = machine
        self.limits = formulation.limits
        self.budget_s = budget_s
        self.deadline = deadline
        self.iterations = 0
        self.solve_time = 0.0
        self.passes = 0
        self.shortest: float | None = None
        self.unverified = ""        # what the last failed dense re-check found
        self.margin = getattr(formulation, "constraint_margin", CONSTRAINT_MARGIN)

    def _solve(self, x0, duration, weight, scale, margin, shrink,
               multipliers: Multipliers | None = None) -> SolveOutcome:
        """One solve from ``x0`` (with ``multipliers``: warm); with a planned load's dynamic
        limits (the formulation's ``frozen`` rows), solved again from the solution, warm, with
        the rows taken at its own points, until they hold there (``frozen_rows``)."""
        frozen = getattr(self.f, "frozen", None)
        repairable = hasattr(self.f, "dense_row_points")
        if frozen is not None and repairable:
            frozen.reset()
        passes = repairs = 0
        # the first pass from a point of another problem (cold) only gives the points the
        # rows are taken at next: solved roughly (``nlp.PASS_OPTIONS``), and always followed
        # by a pass at the full tolerance
        rough = frozen is not None and multipliers is None
        while True:
            if frozen is not None:
                frozen.freeze(*self.f.row_points(x0))
            # past the deadline: BudgetExceeded, given the plan's time and budget by plan()
            outcome = self.solver.solve(x0, self.f.bounds(duration, margin, shrink),
                                        self.f.parameters(weight, scale), self.deadline,
                                        multipliers, rough=rough)
            self.iterations += outcome.iterations
            self.solve_time += outcome.wall_time
            self.passes += 1
            passes += 1
            if frozen is None or not outcome.success:
                break
            points = self.f.row_points(outcome.x)
            if not frozen.holds(*points):
                if passes - repairs > PASSES:
                    break
            elif (repairable and repairs < REPAIRS
                  and frozen.repair(points[0], *self.f.dense_row_points(outcome.x))):
                repairs += 1
            elif not rough:
                break
            rough = False
            x0, multipliers = outcome.x, outcome.multipliers
        return outcome

    def check(self, motion) -> DenseCheck:
        """The dense re-check of a motion, at the formulation's ``check_points`` per interval."""
        return dense_check(self.machine, motion, self.limits,
                           getattr(self.f, "check_points", DENSE_POINTS_PER_INTERVAL))

    def scale(self, x0: np.ndarray, weight: float, duration: float) -> float:
        """Objective scale: the cost of the initial guess, so Ipopt sees an objective near 1."""
        return max(squared_jerk_integral(self.f.motion(x0)) + weight * duration, 1e-9)

    def verified(self, x0, duration: float | None, weight: float, scale: float,
                 margin: float | None = None, tightenings: int = MAX_TIGHTENINGS,
                 multipliers: Multipliers | None = None, max_margin: float = 1.0,
                 stretch_kept: float = math.inf) -> tuple[_Verified | None, SolveOutcome]:
        """Solve (warm with ``multipliers``), re-check densely, stretch or tighten (warm from
        the last solution, the margin at most ``max_margin``); (None, outcome) if Ipopt fails or
        the re-check still fails after ``tightenings`` re-solves. ``margin`` defaults to the
        formulation's ``constraint_margin``. A free-time stretch by more than ``stretch_kept``
        (relative) is kept only if a tightened re-solve is no faster."""
        margin = self.margin if margin is None else margin
        shrink = 0.0
        slowed: _Verified | None = None     # a free-time plan slowed down by more than a margin
        for attempt in range(tightenings + 1):
            outcome = self._solve(x0, duration, weight, scale, margin, shrink, multipliers)
            if not outcome.success:
                return slowed, outcome
            motion = self.f.motion(outcome.x)
            error = self.f.waypoint_error(motion)
            if error > WAYPOINT_TOLERANCE:
                raise SolverFailed(f"the optimiser's plan misses a waypoint or end state by "
                                   f"{error:.3g} (status {outcome.status})")
            check = self.check(motion)
            rods_ok = check.ratio <= ACCEPTED_RATIO
            range_ok = check.range_excess <= RANGE_TOLERANCE
            if rods_ok and range_ok:
                plan = _Verified(motion, check, margin, 1.0, outcome.status)
                if slowed is not None and slowed.motion.duration < motion.duration:
                    plan = slowed
                return plan, outcome
            if duration is None and self.f.rest_to_rest and range_ok:
                factor = (1.0 + STRETCH_SLACK) * max(
                    check.rate_ratio / ACCEPTED_RATIO,
                    math.sqrt(check.acceleration_ratio / ACCEPTED_RATIO))
                stretched = motion.stretched(factor)
                stretched_check = check.stretched(factor, self.limits)
                if stretched_check.ratio <= ACCEPTED_RATIO:
                    plan = _Verified(stretched, stretched_check, margin, factor, outcome.status)
                    if factor <= 1.0 + stretch_kept or attempt == tightenings:
                        return plan, outcome
                    # slowing it all down for one crossing costs the whole plan: tighten the
                    # rows where it crosses and solve again, keeping the faster of the two
                    slowed = plan
            if attempt == tightenings:
                break
            if not rods_ok:
                tightened = self.tightened(motion, margin, check, max_margin,
                                           everywhere=attempt > 0)
                if tightened is None:
                    break
                margin = tightened
            if not range_ok:
                shrink += 2.0 * check.range_excess + 1e-9
            x0, multipliers = outcome.x, outcome.multipliers
        self.unverified = check.range_reason or check.reason
        return slowed, outcome

    def tightened(self, motion, margin, check: DenseCheck, max_margin: float,
                  everywhere: bool = False):
        """The rod rows' margins (one per row of every rod point) tightened where ``motion``
        crosses a limit between them: each point's row by what the row crosses between its two
        neighbouring points, and with ``everywhere`` every row at least by the worst crossing
        (a crossing the local tightening did not clear: a moving start under a pump-flow limit,
        crossed again 1.5 % beside the rows tightened); at most ``max_margin``; None when
        nothing can be tightened.

        A uniform tightening of every row by the worst crossing (as before) cost the plan far
        from the crossing too: at 1.08 s on the README's joint move (its shortest 1.026 s) the
        stick's acceleration crossing its limit by 0.27 % between rows took every row to 98.3 %,
        and the jerk 1.6 % over a converged reference (0.1 % with the local tightening)."""
        times = self.f.rod_point_times(motion)
        t, ratios = row_ratios(self.machine, motion, self.limits,
                               getattr(self.f, "check_points", DENSE_POINTS_PER_INTERVAL))
        before = np.broadcast_to(np.asarray(margin, dtype=float), (times.size, ratios.shape[1]))
        after = before.copy()
        edges = np.concatenate([[0.0], np.sort(times), [motion.duration]])
        for i, r in enumerate(np.argsort(np.argsort(times))):
            window = (t >= edges[r]) & (t <= edges[r + 2])
            excess = ratios[window].max(axis=0) - (1.0 - before[i])
            after[i] += np.where(excess > 0.0, TIGHTENING * excess + TIGHTENING_EXTRA, 0.0)
        if everywhere or not np.any(after > before):     # (not at a grid point: every row)
            base = before.min()
            after = np.maximum(after, base + TIGHTENING * (check.ratio - (1.0 - base))
                               + TIGHTENING_EXTRA)
        after = np.minimum(after, max_margin)
        return after if np.any(after > before) else None

    def _failure(self, outcome: SolveOutcome, what: str) -> Exception:
        if outcome.success:
            return SolverFailed(f"after {MAX_TIGHTENINGS} tightenings of the rod margin the dense "
                                f"re-check still finds {self.unverified} ({what})")
        if outcome.status in INFEASIBLE_STATUSES:
            return Infeasible(f"no {what} keeps the rods within their limits and the joints within "
                              f"their ranges (Ipopt: {outcome.status})", field="path")
        return SolverFailed(f"the optimiser stopped without a plan ({what}): Ipopt status "
                            f"{outcome.status} after {outcome.iterations} iterations")

    def free(self, weight: float, what: str = "plan of any duration",
             stretch_kept: float = math.inf) -> _Verified:
        x0, guess_duration = self.f.guess(None, weight)
        plan, outcome = self.verified(x0, None, weight, self.scale(x0, weight, guess_duration),
                                      stretch_kept=stretch_kept)
        if plan is None:
            raise self._failure(outcome, what)
        return plan

    def fastest(self, wanted: float = 0.0) -> tuple[float, _Verified]:
        """(shortest duration to report, s, rounded up to 0.1 ms; the fastest verified plan).
        A plan of the retry weight is tried too when the first needed slowing down, or is longer
        than the ``wanted`` duration (s): the frozen dynamic rows' passes may settle elsewhere at
        one weight than at another (a 450 kg cut: 1.3764 s at the fastest weight, 1.3726 s at
        the default one, whose duration was then refused)."""
        plan = self.free(SHORTEST_TIME_WEIGHT, "plan of any duration", STRETCH_KEPT)
        if plan.stretch > 1.0 + self.margin or plan.motion.duration > wanted:
            other = self.free(SHORTEST_RETRY_WEIGHT, "plan of any duration", STRETCH_KEPT)
            if other.motion.duration < plan.motion.duration:
                plan = other
        self.shortest = math.ceil(plan.motion.duration * 1e4 - 1e-6) / 1e4
        return self.shortest, plan

    def _too_short(self, duration: float, shortest: float, plan: _Verified) -> Infeasible:
        return Infeasible(
            f"duration {duration:.4f} s is too short for this motion within the rod limits; the "
            f"shortest feasible duration is {shortest:.4f} s (at the fastest plan found, "
            f"{plan.motion.duration:.4f} s, the {plan.check.reason})",
            field="duration", value=duration, limit=shortest)

    def fixed(self, duration: float) -> _Verified:
        if duration < self.f.duration_lower_bound():
            shortest, fastest = self.fastest()
            raise self._too_short(duration, shortest, fastest)
        x0, _ = self.f.guess(duration)
        scale = self.scale(x0, 0.0, duration)
        if duration >= self.f.quintic_duration():
            plan, _outcome = self.verified(x0, duration, 0.0, scale)
            if plan is not None:
                return plan
        shortest, fastest = self.fastest(duration)
        if duration < fastest.motion.duration:
            raise self._too_short(duration, shortest, fastest)
        return self._from_fastest(duration, fastest, scale)

    def _from_fastest(self, duration: float, fastest: _Verified, scale: float) -> _Verified:
        """Minimum jerk in ``duration`` (>= the fastest plan's) warm-started from that plan."""
        start = fastest.motion
        if not self.f.rest_to_rest:
            plan, outcome = self.verified(self.f.decision(start), duration, 0.0, scale,
                                          margin=fastest.margin, tightenings=0)
            if plan is not None:
                return plan
            raise SolverFailed(f"the optimiser found no plan of {duration:.4f} s (Ipopt status "
                               f"{outcome.status} from the fastest plan, "
                               f"{fastest.motion.duration:.4f} s)", field="duration",
                               value=duration)
        start = start.stretched(duration / start.duration)
        slowed = self.check(start)
        # the slowed-down fastest plan keeps every row at any margin up to 1 - its peak ratio:
        # a tightening within that has a feasible start, however close to the shortest duration
        plan, _outcome = self.verified(self.f.decision(start), duration, 0.0, scale,
                                       max_margin=1.0 - slowed.ratio)
        if plan is not None:
            return plan
        factor = duration / fastest.motion.duration
        return _Verified(start, slowed, fastest.margin, fastest.stretch * factor,
                         FALLBACK_STATUS)


def solve(formulation: Formulation, machine, duration: float | None, time_weight: float,
          budget_s: float) -> MinJerkResult:
    """Minimum jerk for ``formulation``: in ``duration`` (s), or trading time at ``time_weight``,
    within ``budget_s`` (s) counted from now: a solver build for a new structure included."""
    started = time.perf_counter()
    deadline = started + budget_s
    passes = getattr(formulation, "frozen", None) is not None
    pool = SOLVERS.pool(formulation.key,
                        lambda: BuiltSolver("min_jerk", formulation.spec(), passes))
    with pool.checkout() as (solver, build_time):
        run = _Run(formulation, solver, machine, budget_s, deadline)
        try:
            plan = run.free(time_weight) if duration is None else run.fixed(duration)
        except BudgetExceeded as error:     # the form planners.plan gives every method's
            spent = time.perf_counter() - started
            raise BudgetExceeded(f"minimum jerk ran past its {budget_s:g} s time budget "
                                 f"({spent:.3g} s): {error.message}", field="budget_s",
                                 value=spent, limit=budget_s) from None
    weight = time_weight if duration is None else 0.0
    return MinJerkResult(
        motion=plan.motion, jerk_cost=squared_jerk_integral(plan.motion),
        time_cost=weight * plan.motion.duration, time_weight=weight, peaks=plan.check.peaks,
        peak_ratio=plan.check.ratio, limits=formulation.limits, status=plan.status,
        iterations=run.iterations, solve_time=run.solve_time, build_time=build_time,
        intervals=formulation.intervals,
        waypoint_times=formulation.waypoint_times(plan.motion),
        waypoint_error=formulation.waypoint_error(plan.motion), time_stretch=plan.stretch,
        margin=plan.margin, shortest_duration=run.shortest)
