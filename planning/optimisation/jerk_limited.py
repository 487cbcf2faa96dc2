"""The shortest time law along a path within rod speed, acceleration and jerk limits: a CasADi NLP
solved by Ipopt (a third-order time-optimal parameterisation, in time).

The decision is the time law s(t) of one path segment: N equal intervals of h = T / N, constant
s''' = u_k on each, the state (s, s', s'') at the knots linked by the exact triple-integrator step
(as in the minimum-jerk path problem, ``path_problem.py``), and the duration T, minimised. Along
the path each rod length L(s) gives, by the chain rule,

    rod velocity      c1 s'
    rod acceleration  c2 s'^2 + c1 s''
    rod jerk          c3 s'^3 + 3 c2 s' s'' + c1 s'''          (c_k = d^k L / ds^k)

bounded at every knot (the jerk on both sides) and at the middle of every interval. The rod
coefficients enter as Chebyshev series in s whose coefficients are solver parameters, so one
built solver serves every path of every kind (joint lines and splines, Cartesian lines,
parabolas and splines, cylinder waypoints): only the interval count is structure. The series are
interpolated from the exact linkage jets (``rod_path_derivatives``); the returned motion is
re-checked on the exact path (``planning.planners.jerk_limited``), not on the series.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from planning.kinematics import linkage
from planning.kinematics.jet import Jet
from planning.optimisation.frozen_rows import (PASSES, REPAIR_PER_INTERVAL, REPAIRS,
                                               ROWS_PER_POINT, FrozenRows,
                                               symbolic_rows)
from planning.optimisation.nlp import (CALLBACK_STEP, IPOPT_OPTIONS, PASS_OPTIONS,
                                       WARM_START_OPTIONS)
from planning.optimisation.solver import (SOLVERS, BuiltSolver, Bounds, Multipliers,
                                          deadline_callback)
from planning.optimisation.timelaw import PiecewiseCubic
from planning.planners.problem import MAX_DURATION, MIN_DURATION

STATE = 3
SERIES = 27
"""Chebyshev series among the parameters: c1, c2, c3 and their first and second derivatives in
s, for each of the three cylinders."""
DEGREES = (12, 16, 24)
"""Degrees of the Chebyshev series of the rod coefficients, one solver each: a path's series
take the lowest whose c1, c2 and c3 are within ``SERIES_TOLERANCE`` of the linkage jets (the
highest otherwise). A series' cost in every evaluation of the NLP is about proportional to its
degree. The series are the NLP's model only: the plan is re-checked on the exact path and, from
rest, scaled onto its binding limit, so their error costs the plan's shape a little optimality,
never a limit. ``paper-digging``, the joint move and the Cartesian spline of
``benchmarks.jerk_limited`` are within 5e-7 at 12 (the joint line exactly); ``paper-levelling``
is within 3.5e-4 at 16 (3.5e-3 at 12, 3e-6 at 24), and its plan at 16 lasts what it does at 24
to within 5e-7 (at 12: 3e-5 longer)."""
SERIES_TOLERANCE = 1e-3
"""Largest error of a series of a rod coefficient, relative to its largest value on the path,
at which a lower degree is taken (checked at ``SERIES_CHECKS`` points): well inside the rows'
0.5 % margin."""
SERIES_CHECKS = 101
INTERVALS = 32
"""Constant-jerk intervals of a segment's time law."""
HELD_JERK_TIME = 1e-4
"""s: how long a moving start keeps its jerk (the first interval), so that a replan from a
previous plan's state is continuous in jerk. Short, since the previous plan may have been about
to change it: over 0.1 ms a rod acceleration at its limit's margin, rising at the jerk limit,
stays within the limit."""
COLD_OPTIONS = {"mu_init": 1e-4}
"""Ipopt's options of a solve from the guess (over ``nlp.IPOPT_OPTIONS``): the quintic guess lies
inside every row, and a small initial barrier parameter saves iterations: 97 against 119 over the
presets, the joint move and the Cartesian spline of ``benchmarks.jerk_limited`` from cold (1e-2:
119, 1e-3: 106), the same plans."""
WARM_OPTIONS = {**WARM_START_OPTIONS, "tol": 1e-5}
"""Ipopt's options of a solve from a nearby solution (over ``nlp.IPOPT_OPTIONS``; the frozen
rows' later passes, a moving start's re-solves): ``nlp.WARM_START_OPTIONS`` with an optimality
tolerance of 1e-5, not min_jerk's 1e-6. The objective is the duration itself, and a plan from
rest is stretched exactly onto its binding limit afterwards: the presets' last pass 2 iterations
shorter (17 -> 15 in all on digging, 23 -> 21 on levelling), the plans 3e-5 of their duration
apart (1e-4: the same iterations)."""


def rod_path_derivatives(machine, path, s) -> tuple[np.ndarray, ...]:
    """(L, dL/ds, d2L/ds2, d3L/ds3) of the three cylinders along ``path`` at (M,) values of s:
    the linkage evaluated on third-order jets of the path's q(s). Each (M, 3), m per unit s^k."""
    q, q_s, q_ss, q_sss = path.derivatives(np.asarray(s, dtype=float))
    k = machine.linkage_constants
    jets = [f(k, Jet(q[:, j], q_s[:, j], q_ss[:, j], q_sss[:, j]))
            for j, f in enumerate(linkage.LENGTH_FUNCTIONS)]
    return tuple(np.stack([np.broadcast_to(getattr(jet, part), np.shape(s)) for jet in jets],
                          axis=-1) for part in ("v", "d1", "d2", "d3"))


@dataclass(frozen=True, eq=False)
class RodSeries:
    """Chebyshev coefficients of c1, c2, c3 (rows: cylinder, then coefficient) on s in [0, 1]."""

    c1: np.ndarray
    c2: np.ndarray
    c3: np.ndarray

    @classmethod
    def of(cls, machine, path, degrees=DEGREES) -> "RodSeries":
        """The series of the lowest of ``degrees`` within ``SERIES_TOLERANCE`` (the highest
        otherwise)."""
        s = np.linspace(0.0, 1.0, SERIES_CHECKS)
        exact = rod_path_derivatives(machine, path, s)[1:]
        for degree in degrees:
            x = np.cos(np.pi * (np.arange(degree + 1) + 0.5) / (degree + 1))   # Chebyshev nodes
            _length, c1, c2, c3 = rod_path_derivatives(machine, path, (x + 1.0) / 2.0)
            series = cls(*(np.polynomial.chebyshev.chebfit(x, c, degree).T
                           for c in (c1, c2, c3)))
            if all(np.max(np.abs(fit - c)) <= SERIES_TOLERANCE * max(np.max(np.abs(c)), 1e-12)
                   for fit, c in zip(series.at(s), exact)):
                break
        return series

    @property
    def degree(self) -> int:
        return self.c1.shape[1] - 1

    @cached_property
    def parameters(self) -> np.ndarray:
        """The solver parameters: the series of c1, c2, c3, then of their first and second
        derivatives in s (each padded to the same width), cylinder by cylinder (computed once:
        every pass of a solve takes them)."""
        width = self.c1.shape[1]

        def derivative(c, order):
            if order == 0:
                return c
            d = np.polynomial.chebyshev.chebder(c.T, m=order, scl=2.0).T   # d/ds = 2 d/dx
            return np.pad(d, ((0, 0), (0, width - d.shape[1])))

        return np.concatenate([derivative(c, order).ravel() for order in range(3)
                               for c in (self.c1, self.c2, self.c3)])

    def at(self, s) -> tuple[np.ndarray, ...]:
        """(c1, c2, c3) at (M,) values of s, (M, 3) each."""
        x = 2.0 * np.asarray(s, dtype=float) - 1.0
        return tuple(np.polynomial.chebyshev.chebval(x, c.T).T for c in (self.c1, self.c2, self.c3))


def _chebyshev_basis(s, degree: int) -> list:
    """T_0 .. T_degree at x = 2 s - 1 (CasADi expressions)."""
    x = 2 * s - 1
    basis = [1, x]
    for _ in range(degree - 1):
        basis.append(2 * x * basis[-1] - basis[-2])
    return basis


@dataclass(frozen=True)
class Layout:
    """Where things are in the decision vector and the constraint rows of one structure."""

    intervals: int
    degree: int
    load_rows: int = 0
    """Rows per point of a planned load's dynamic limits (``frozen_rows``; 0: none)."""

    @property
    def load_points(self) -> int:
        """Points with dynamic-limit rows: the interior knots, then the interval middles."""
        return 2 * self.intervals - 1 if self.load_rows else 0

    @property
    def load_parameters(self) -> int:
        if not self.load_rows:
            return 0
        return FrozenRows.parameter_count(self.load_points, self.load_rows)

    @property
    def controls(self) -> int:
        """Index of u_0."""
        return STATE * (self.intervals + 1)

    @property
    def size(self) -> int:
        return self.controls + self.intervals + 1

    @property
    def parameter_count(self) -> int:
        return SERIES * (self.degree + 1) + self.load_parameters + 2


def _middle(state, u, half):
    """(s, s', s'') ``half`` (s) into an interval from its left knot's ``state`` under jerk
    ``u`` (CasADi expressions or numbers)."""
    s, sd, sdd = state
    return (s + half * sd + half**2 / 2 * sdd + half**3 / 6 * u,
            sd + half * sdd + half**2 / 2 * u, sdd + half * u)


def _load_points(layout: Layout, state, control, first, rest) -> list:
    """(s, s', s'') of the points with dynamic-limit rows, in ``Layout.load_points`` order."""
    n = layout.intervals
    return ([state(k) for k in range(1, n)]
            + [_middle(state(k), control(k), (first if k == 0 else rest) / 2) for k in range(n)])


def _build(layout: Layout):
    """(x, p, f, g, row kinds, ``nlp_jac_g``, ``nlp_hess_l``): the symbolic NLP and its
    derivatives. p = (series, first step, 1 / duration scale): a first step > 0 (s) makes the
    first interval that long (the start jerk is held over it), the others share the rest of T; 0
    makes all N equal. Each row kind is 'dynamics', 'speed', 'acceleration', 'jerk' or 'load'
    with its cylinder (or load row), whether it is in the first interval, and the intervals
    whose motion it bounds (a knot's speed and acceleration both sides', a jerk its interval's);
    the ends' speed and acceleration are the boundary state's, so they have jerk rows only.

    The rows are differentiated through a quadratic stand-in for each point's rod coefficients,
    c(s0) + c'(s0) (s - s0) + c''(s0) (s - s0)^2 / 2, with s0, c, c', c'' symbols replaced by
    the point's s and the series (and their derivatives' series) there afterwards: at s0 = s it
    has the series' value, slope and curvature, so the Jacobian and the Hessian are exact, but
    the automatic differentiation never runs through the degree-``DEGREES[-1]`` Chebyshev recursion
    (which made the Hessian 320,000 instructions, against about 100,000 this way)."""
    n, d = layout.intervals, layout.degree
    x = ca.SX.sym("x", layout.size)
    p = ca.SX.sym("p", layout.parameter_count)
    width = d + 1
    # (3, width) each: c1, c2, c3, then their first and second derivatives in s
    series = [ca.reshape(p[i * 3 * width:(i + 1) * 3 * width], width, 3).T
              for i in range(SERIES // 3)]
    duration = x[-1]
    first = ca.if_else(p[-2] > 0, p[-2], duration / n)
    rest = (duration - first) / (n - 1)

    def state(k):
        return x[STATE * k], x[STATE * k + 1], x[STATE * k + 2]

    def control(k):
        return x[layout.controls + k]

    stand_ins, values = [], []

    def coefficients(s):
        """c1, c2, c3 (3, 1) each at ``s``: the quadratic stand-in (see above)."""
        s0 = ca.SX.sym("s0")
        c, c_s, c_ss = (ca.SX.sym(name, 3, 3) for name in ("c", "c_s", "c_ss"))
        basis = ca.vertcat(*_chebyshev_basis(s, d))
        stand_ins.extend([s0, ca.vec(c), ca.vec(c_s), ca.vec(c_ss)])
        values.extend([s] + [ca.vec(ca.horzcat(*(ca.mtimes(series[3 * order + k], basis)
                                                 for k in range(3)))) for order in range(3)])
        step = s - s0
        return [c[:, k] + c_s[:, k] * step + c_ss[:, k] * (step * step / 2) for k in range(3)]

    g, kinds = [], []

    def rows(point, jerks, kinematic=True, first_interval=False):
        """Rows at ``point``; ``jerks`` [(interval, its jerk u)]; ``first_interval``: the point
        is in the first interval (its ends included), whose jerk a moving start may hold."""
        s, sd, sdd = point
        c1, c2, c3 = coefficients(s)
        if kinematic:
            g.append(c1 * sd)
            g.append(c2 * sd**2 + c1 * sdd)
            touching = tuple(interval for interval, _u in jerks)
            kinds.extend([("speed", j, first_interval, touching) for j in range(3)]
                         + [("acceleration", j, first_interval, touching) for j in range(3)])
        for interval, u in jerks:
            g.append(c3 * sd**3 + 3 * c2 * sd * sdd + c1 * u)
            # only the held interval's own jerk may ride the limit: the next interval's, at
            # the held interval's end, keeps the margin like every other row (else it may
            # leave the knot at the limit and cross it before the next row)
            kinds.extend(("jerk", j, first_interval and interval == 0, (interval,))
                         for j in range(3))

    for k in range(n):
        s, sd, sdd = state(k)
        u = x[layout.controls + k]
        h = first if k == 0 else rest
        g.append(ca.vertcat(*state(k + 1)) - ca.vertcat(
            s + h * sd + h * h / 2 * sdd + h**3 / 6 * u, sd + h * sdd + h * h / 2 * u,
            sdd + h * u))
        kinds.extend([("dynamics", -1, False, ())] * 3)
    for k in range(n + 1):
        around = [(i, control(i)) for i in (k - 1, k) if 0 <= i < n]
        rows(state(k), around, kinematic=0 < k < n, first_interval=k <= 1)
    for k in range(n):
        rows(_middle(state(k), control(k), (first if k == 0 else rest) / 2), [(k, control(k))],
             first_interval=k == 0)
    if layout.load_rows:
        start = SERIES * width
        points = _load_points(layout, state, control, first, rest)
        g.append(symbolic_rows(p[start:start + layout.load_parameters],
                               points, layout.load_rows))
        kinds.extend([("load", r, False, ()) for _ in points for r in range(layout.load_rows)])
    g = ca.vertcat(*g)
    f = duration * p[-1]
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.shape[0])
    jacobian = ca.jacobian(g, x)
    hessian = ca.triu(ca.hessian(lam_f * f + ca.dot(lam_g, g), x)[0])
    g, jacobian, hessian = ca.substitute([g, jacobian, hessian], stand_ins, values)
    jac_g = ca.Function("nlp_jac_g", [x, p], [g, jacobian], ["x", "p"], ["g", "jac_g_x"])
    hess_lag = ca.Function("nlp_hess_l", [x, p, lam_f, lam_g], [hessian],
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
    return x, p, f, g, kinds, jac_g, hess_lag


class JerkSolver(BuiltSolver):
    """An Ipopt function for one ``Layout`` (exact Hessian, ``_build``'s), with the deadline
    callback and ``solve`` of every built solver."""

    def __init__(self, layout: Layout) -> None:
        start = time.perf_counter()
        x, p, f, g, kinds, jac_g, hess_lag = _build(layout)
        self.layout, self.kinds = layout, kinds
        self._callback = deadline_callback(x.shape[0], g.shape[0], p.shape[0])
        options = {"print_time": False, "calc_lam_p": False, "jac_g": jac_g,
                   "hess_lag": hess_lag, "iteration_callback": self._callback.function,
                   "iteration_callback_step": CALLBACK_STEP}
        nlp = {"x": x, "p": p, "f": f, "g": g}
        self._function = ca.nlpsol("jerk_limited", "ipopt", nlp,
                                   {**options, "ipopt": {**IPOPT_OPTIONS, **COLD_OPTIONS}})
        # the warm variant (``BuiltSolver.solve`` with multipliers) shares the derivatives
        self._warm_function = ca.nlpsol(
            "jerk_limited_warm", "ipopt", nlp,
            {**options, "ipopt": {**IPOPT_OPTIONS, **WARM_OPTIONS}})
        if layout.load_rows:    # its frozen rows' first pass (``solve``)
            self._pass_function = ca.nlpsol(
                "jerk_limited_pass", "ipopt", nlp,
                {**options, "ipopt": {**IPOPT_OPTIONS, **COLD_OPTIONS, **PASS_OPTIONS}})
        self.build_time = time.perf_counter() - start
        self.size = x.shape[0] + g.shape[0]      # what the solver cache bounds (solver.py)


@dataclass(frozen=True)
class Boundary:
    """Path rates at the segment's ends: (s', s'') at s = 0 and s = 1, and s''' at s = 0 (used
    for the first interval when the start moves, so that a replan is continuous in jerk)."""

    start: tuple[float, float] = (0.0, 0.0)
    end: tuple[float, float] = (0.0, 0.0)
    start_jerk: float = 0.0
    hold: bool = True
    """False: the start jerk is not held (the jerk may jump at the start, as at any knot)."""

    @property
    def at_rest(self) -> bool:
        return self.start == (0.0, 0.0) and self.end == (0.0, 0.0) and self.start_jerk == 0.0

    @property
    def holds_jerk(self) -> bool:
        """A moving start continues its jerk for ``first_step``: no jump in jerk at the start."""
        return self.hold and (self.start != (0.0, 0.0) or self.start_jerk != 0.0)

    @property
    def first_step(self) -> float:
        """s: the first interval's length when the start jerk is held (0: all intervals equal)."""
        return HELD_JERK_TIME if self.holds_jerk else 0.0


@dataclass(frozen=True)
class Solution:
    law: PiecewiseCubic        # s(t), D = 1
    status: str
    iterations: int
    solve_time: float          # s
    build_time: float          # s
    passes: int = 1
    """Solves run (more than one: the dynamic limits' rows were taken again at the solution)."""
    x: np.ndarray | None = None
    """The decision vector (an ``initial`` point for a nearby problem's ``solve``)."""
    multipliers: Multipliers | None = None
    """Its multipliers (the ``multipliers`` of a warm start from it)."""


KINDS = ("speed", "acceleration", "jerk")
"""The kinematic row kinds, in the order of a ``tightening``'s second axis."""


def _bounds(layout: Layout, limits, boundary: Boundary, duration, margin: float,
            kinds, load: FrozenRows | None = None, tightening=None,
            load_margin: float | None = None) -> Bounds:
    """Bounds of the decision and the rows: each kinematic row at 1 - ``margin`` of its limit
    (the held first interval's at the limit), times the least ``tightening`` (intervals, 3
    kinds, 3 cylinders; factors <= 1) of the intervals it bounds; the dynamic limits' rows at
    1 - ``load_margin`` (None: ``margin``)."""
    lbx = np.full(layout.size, -np.inf)
    ubx = np.full(layout.size, np.inf)
    states_lb = lbx[:layout.controls].reshape(-1, STATE)
    states_ub = ubx[:layout.controls].reshape(-1, STATE)
    states_lb[:, 0], states_ub[:, 0] = 0.0, 1.0
    states_lb[:, 1] = 0.0
    states_lb[0] = states_ub[0] = (0.0, *boundary.start)
    states_lb[-1] = states_ub[-1] = (1.0, *boundary.end)
    if boundary.holds_jerk:
        lbx[layout.controls] = ubx[layout.controls] = boundary.start_jerk
    if duration is None:
        lbx[-1], ubx[-1] = max(MIN_DURATION, 2.0 * boundary.first_step), MAX_DURATION
    else:
        lbx[-1] = ubx[-1] = duration
    upper = {"speed": limits.max_extend_speed, "acceleration": limits.max_acceleration,
             "jerk": limits.max_jerk}
    lower = {"speed": -limits.max_retract_speed, "acceleration": -limits.max_acceleration,
             "jerk": -limits.max_jerk}
    # The held start (a previous plan's state, within its limits but perhaps above this plan's
    # margin) is bounded by the limits themselves over its short first interval.
    kinds = [item for item in kinds if item[0] != "load"]   # the last rows: bounds from ``load``
    keep = [1.0 if first and boundary.holds_jerk else 1.0 - margin
            for _kind, _j, first, _intervals in kinds]
    if tightening is not None:
        keep = [f * min((tightening[i, KINDS.index(kind), j] for i in intervals), default=1.0)
                if kind != "dynamics" else f
                for (kind, j, _first, intervals), f in zip(kinds, keep)]
    lbg = np.array([0.0 if kind == "dynamics" else lower[kind][j] * f
                    for (kind, j, _first, _i), f in zip(kinds, keep)])
    ubg = np.array([0.0 if kind == "dynamics" else upper[kind][j] * f
                    for (kind, j, _first, _i), f in zip(kinds, keep)])
    if load is not None:
        upper_load = load.upper(1.0 - (margin if load_margin is None else load_margin))
        if boundary.holds_jerk:     # the held first interval: its knot and middle (load points
            # 0 and n - 1) within the limits themselves, as the kinematic rows above
            full = load.upper(1.0).reshape(load.points, load.count)
            held = upper_load.reshape(load.points, load.count)
            for point in (0, layout.intervals - 1):
                held[point] = full[point]
            upper_load = held.ravel()
        lbg = np.concatenate([lbg, np.full(upper_load.size, -np.inf)])
        ubg = np.concatenate([ubg, upper_load])
    return Bounds(lbx, ubx, lbg, ubg)


def guess_law(duration: float, boundary: Boundary, layout: Layout):
    """Initial decision: the quintic (21) with the boundary's path rates over ``duration``, at
    the knots, its s''' at the interval middles."""
    from planning.interpolation.time_laws import MovingQuinticLaw

    law = MovingQuinticLaw(duration, boundary.start, boundary.end)
    n = layout.intervals
    first = boundary.first_step or duration / n
    knots = np.concatenate([[0.0], first + (duration - first) * np.arange(n) / (n - 1)])
    s, s1, s2, _ = law.unit(knots / duration)
    u = law.unit((knots[:-1] + knots[1:]) / (2.0 * duration))[3] / duration**3
    if boundary.holds_jerk:
        u[0] = boundary.start_jerk
    states = np.stack([s, s1 / duration, s2 / duration**2], axis=1)
    return np.concatenate([states.ravel(), u, [duration]])


def _points_of(x: np.ndarray, layout: Layout, boundary: Boundary) -> tuple[np.ndarray, ...]:
    """(s, u, x) = (s, s'', s'^2) (P,) each at the dynamic-limit points of a decision vector."""
    n = layout.intervals
    first = boundary.first_step or x[-1] / n
    points = _load_points(layout, lambda k: tuple(x[STATE * k:STATE * k + 3]),
                          lambda k: x[layout.controls + k], first, (x[-1] - first) / (n - 1))
    s, sd, sdd = (np.array(column) for column in zip(*points))
    return s, sdd, sd * sd


def solve(series: RodSeries, limits, boundary: Boundary, guess_duration: float,
          duration: float | None, margin: float, deadline: float,
          intervals: int = INTERVALS, load=None,
          rows: int = ROWS_PER_POINT, initial: np.ndarray | None = None,
          tightening: np.ndarray | None = None,
          load_margin: float | None = None, multipliers=None) -> Solution:
    """The shortest (or, with ``duration``, a feasible) time law; ``SolveOutcome`` status in the
    solution. ``BudgetExceeded`` past ``deadline`` (perf_counter, s). ``load``: s (M,) -> the
    rows of a planned load's dynamic limits (``planning.constraints``), planned as frozen rows
    (``frozen_rows``: re-solved from the solution while they do not hold at its own points).
    ``initial``: the decision vector to start from (a nearby problem's ``Solution.x``), instead
    of the quintic guess, and ``multipliers`` its multipliers (a warm start: the same problem
    with other bounds). ``tightening``: factors of the kinematic rows' bounds, ``load_margin``
    the dynamic rows' margin (``_bounds``)."""
    layout = Layout(intervals, series.degree)
    if load is not None:
        frozen = FrozenRows.of(load, 2 * layout.intervals - 1, rows)
        layout = Layout(layout.intervals, layout.degree, frozen.count)
    pool = SOLVERS.pool(("jerk_limited", layout), lambda: JerkSolver(layout))
    iterations, wall, passes = 0, 0.0, 0
    with pool.checkout() as (solver, build_time):
        deadline += build_time      # a one-time build does not count against the plan's budget
        x0 = (guess_law(duration or guess_duration, boundary, layout) if initial is None
              else initial)
        repairs = 0
        # the first pass, from a point of another problem, only gives the points the rows are
        # taken at next: solved roughly, and always followed by a pass at the full tolerance
        # (from a nearby solution's point and multipliers, a re-solve: at the full tolerance)
        rough = load is not None and multipliers is None
        for passes in range(1, PASSES + REPAIRS + 2):
            extra = np.zeros(0)
            if load is not None:
                frozen.freeze(*_points_of(x0, layout, boundary))
                extra = frozen.parameters()
            p = np.concatenate([series.parameters, extra,
                                [boundary.first_step, 1.0 / guess_duration]])
            outcome = solver.solve(x0, _bounds(layout, limits, boundary, duration, margin,
                                               solver.kinds, frozen if load else None,
                                               tightening, load_margin),
                                   p, deadline, multipliers, rough=rough)
            iterations += outcome.iterations
            wall += outcome.wall_time
            if load is None or not outcome.success:
                break
            points = _points_of(outcome.x, layout, boundary)
            if not frozen.holds(*points):
                if passes - repairs > PASSES:
                    break
            elif repairs < REPAIRS and frozen.repair(points[0], *_dense(
                    _law(outcome.x, layout, boundary))):
                repairs += 1
            elif not rough:
                break
            rough = False
            x0, multipliers = outcome.x, outcome.multipliers     # the next pass: warm
    return Solution(_law(outcome.x, layout, boundary), outcome.status, iterations, wall,
                    build_time, passes, outcome.x, outcome.multipliers)


def _law(x: np.ndarray, layout: Layout, boundary: Boundary) -> PiecewiseCubic:
    """s(t) of a decision vector."""
    n = layout.intervals
    first = boundary.first_step or x[-1] / n
    steps = np.concatenate([[first], np.full(n - 1, (x[-1] - first) / (n - 1))])
    return PiecewiseCubic.integrate(steps, [0.0], [boundary.start[0]], [boundary.start[1]],
                                    x[layout.controls:layout.controls + n, None])


def _dense(law: PiecewiseCubic) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(s, s'', s'^2) (M,) each of ``law`` on a dense grid."""
    s, sd, sdd, _ = (c[:, 0] for c in law.evaluate(law.dense_times(REPAIR_PER_INTERVAL)))
    return s, sdd, sd * sd
