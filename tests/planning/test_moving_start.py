"""Plans from a moving state: path rates of a boundary state, and replans that are continuous."""

from dataclasses import replace

import numpy as np
import pytest

from planning.errors import Infeasible, InvalidProblem
from planning.paths.joint_paths import TipFollowingPath
from planning.paths.tip_paths import LinePath, ParabolaPath
from planning.planners import plan
from planning.planners.boundary import START_HOLD, joint_rates_from_rods, path_rates
from planning.planners.problem import BoundaryState, CartesianPath, PlanProblem, RodLimits
from tests import oracles
from tests.plan_checks import assert_valid_plan

LEVEL = LinePath((3.5, -1.1), (1.0, -1.1), (-2.4435, -2.4435))
DIG = ParabolaPath((3.2, -1.1), (1.2, -1.1), 0.5, (-1.9199, -3.1416))


def _problem(machine, tip_path, **fields):
    return PlanProblem(machine, CartesianPath((tip_path,), "cartesian"), RodLimits.of(machine),
                       **fields)


def _finite_difference_state(path, s_of_t, t, h=1e-2):
    """(q', q'', q''') at t of q(s(t)) by fourth-order central differences of the path's
    positions alone (inverse kinematics, no jets)."""
    m3, m2, m1, q0, p1, p2, p3 = path.positions(s_of_t(t + h * np.arange(-3, 4)))
    first = (-p2 + 8 * p1 - 8 * m1 + m2) / (12 * h)
    second = (-p2 + 16 * p1 - 30 * q0 + 16 * m1 - m2) / (12 * h**2)
    third = (-p3 + 8 * p2 - 13 * p1 + 13 * m1 - 8 * m2 + m3) / (8 * h**3)
    return first, second, third


def test_path_rates_recover_a_time_law_from_finite_differences(machine):
    path = TipFollowingPath(machine, DIG)
    rates = (0.7, -0.4, 2.0)                               # s', s'', s''' at t = 0, s(0) = 0.3

    def s_of_t(t):
        return 0.3 + rates[0] * t + rates[1] * t**2 / 2 + rates[2] * t**3 / 6

    velocity, acceleration, jerk = _finite_difference_state(path, s_of_t, 0.0)
    found = path_rates(path, 0.3, velocity, acceleration, jerk)
    assert np.allclose(found, rates, rtol=2e-4, atol=2e-4)


def test_rates_off_the_path_are_refused_naming_the_field(machine):
    path = TipFollowingPath(machine, DIG)
    _q, q_s, q_ss, _ = (a[0] for a in path.derivatives(np.array([0.0])))
    sideways = np.cross(q_s, q_ss)                          # orthogonal to the tangent
    with pytest.raises(InvalidProblem) as error:
        path_rates(path, 0.0, q_s + 0.01 * sideways, np.zeros(3))
    assert error.value.field == "start_velocity"
    with pytest.raises(InvalidProblem) as error:
        path_rates(path, 0.0, -q_s, np.zeros(3))
    assert error.value.field == "start_velocity" and "backwards" in error.value.message
    with pytest.raises(InvalidProblem) as error:
        path_rates(path, 1.0, q_s * 0.0, sideways, end="end")
    assert error.value.field == "end_acceleration"


def test_rod_rates_become_joint_rates_that_give_them(machine):
    q = np.array([0.2, -1.3, -0.9])
    velocity, acceleration = joint_rates_from_rods(machine, q, np.zeros(3), np.zeros(3),
                                                   [0.1, -0.2, 0.3], [0.5, 0.4, -0.6])
    h = 1e-4      # the rods of q + v t + a t^2 / 2 by independent geometry, differenced
    lengths = oracles.cylinder_lengths(machine, q + np.outer(h * np.arange(-1, 2), velocity)
                                       + np.outer((h * np.arange(-1, 2)) ** 2 / 2, acceleration))
    assert np.allclose((lengths[2] - lengths[0]) / (2 * h), [0.1, -0.2, 0.3], atol=1e-7)
    assert np.allclose((lengths[2] - 2 * lengths[1] + lengths[0]) / h**2, [0.5, 0.4, -0.6],
                       atol=1e-5)


def _replan(machine, method, previous, k, new_path):
    """A plan onto ``new_path`` from the state of ``previous`` at sample k."""
    state = BoundaryState(previous.joints.qd[k], previous.joints.qdd[k], np.zeros(3), np.zeros(3))
    problem = _problem(machine, new_path, boundary=state)
    return problem, plan(problem, method)


@pytest.mark.parametrize("method", ["quintic", "lspb", "toppra"])
@pytest.mark.parametrize("fraction", [0.1, 0.5, 0.8])
def test_a_replan_onto_a_new_line_is_continuous(machine, method, fraction):
    """Continuous in q, q', q'' (LSPB and TOPP-RA hold the start path acceleration for
    ``START_HOLD``, then step as their laws do), and every limit held on a dense grid."""
    first = plan(_problem(machine, LEVEL), method)
    k = int(fraction * first.joints.t.size)
    x, y, psi = first.tip[k]
    problem, second = _replan(machine, method, first, k, LinePath((x, y), (0.8, -1.1),
                                                                   (psi, psi)))
    for before, after in ((first.joints.q, second.joints.q), (first.joints.qd, second.joints.qd),
                          (first.joints.qdd, second.joints.qdd),
                          (first.cylinders.velocity, second.cylinders.velocity),
                          (first.cylinders.acceleration, second.cylinders.acceleration)):
        assert np.abs(after[0] - before[k]).max() < 1e-9
    assert np.abs(second.joints.qd[-1]).max() < 1e-12       # and it ends at rest
    assert second.diagnostics.max_path_error < 1e-9
    assert_valid_plan(problem, second, method)


@pytest.mark.parametrize("fraction", [0.1, 0.5, 0.9])
def test_a_toppra_replan_onto_the_rest_of_its_line_takes_what_was_left(machine, fraction):
    """From its own state at t, onto the rest of the same line, TOPP-RA takes the first plan's
    remaining time to 0.1 % (the rest of a time-optimal motion is time-optimal; the first plan
    is within 0.5 % of an independent phase-plane optimum, test_time_optimal_oracle.py), holding
    the start's path acceleration for the first 0.1 ms."""
    first = plan(_problem(machine, LEVEL), "toppra")
    k = int(fraction * first.joints.t.size)
    x, y, psi = first.tip[k]
    problem, second = _replan(machine, "toppra", first, k, replace(LEVEL, start=(x, y)))
    remaining = first.duration - first.joints.t[k]
    assert abs(second.duration - remaining) <= 1e-3 * remaining, (second.duration, remaining)
    assert second.diagnostics.toppra[0].grid_points > 2
    # the first 0.1 ms moves as the first plan did from that state (the same s''), sampled at
    # the same instants
    dense = plan(replace(problem, sample_time=1e-5, max_samples=10**7), "toppra")
    before = plan(replace(_problem(machine, LEVEL), sample_time=1e-5, max_samples=10**7),
                  "toppra")
    early = np.nonzero(dense.joints.t <= 0.99e-4)[0]
    start = int(round(first.joints.t[k] / 1e-5))
    assert np.abs(dense.joints.qdd[early] - before.joints.qdd[start + early]).max() < 1e-6 * max(
        1.0, np.abs(first.joints.qdd[k]).max())


def test_a_replan_onto_the_rest_of_a_parabola_is_continuous(machine):
    """The rest of a digging cut from a moving state: the same parabola from the tip's point on,
    a new path object (its chord, sag and bucket angles recomputed)."""
    first = plan(_problem(machine, DIG), "quintic")
    k = first.joints.t.size // 3
    x, y, psi = first.tip[k]
    (x0, _y0), (x1, _y1) = DIG.start, DIG.end
    u = (x - x0) / (x1 - x0)
    rest = ParabolaPath((x, y), DIG.end, DIG.depth * (1 - u) ** 2, (psi, DIG.bucket_angle[1]))
    problem, second = _replan(machine, "quintic", first, k, rest)
    for before, after in ((first.joints.q, second.joints.q), (first.joints.qd, second.joints.qd),
                          (first.joints.qdd, second.joints.qdd)):
        assert np.abs(after[0] - before[k]).max() < 1e-9
    assert_valid_plan(problem, second, "quintic")


def test_a_moving_start_gives_its_shortest_duration_and_refuses_shorter(machine):
    first = plan(_problem(machine, LEVEL), "quintic")
    k = first.joints.t.size // 2
    x, y, psi = first.tip[k]
    new_path = LinePath((x, y), (0.8, -1.1), (psi, psi))
    problem, fastest = _replan(machine, "quintic", first, k, new_path)
    assert fastest.duration == pytest.approx(fastest.shortest_duration)
    slower = plan(replace(problem, duration=fastest.duration * 1.1), "quintic")
    assert slower.duration == pytest.approx(fastest.duration * 1.1)
    assert_valid_plan(replace(problem, duration=slower.duration), slower, "quintic")
    with pytest.raises(Infeasible) as error:
        plan(replace(problem, duration=fastest.duration * 0.98), "quintic")
    assert error.value.field == "duration"
    assert error.value.limit == pytest.approx(fastest.shortest_duration)
    # Independently: the quintic s(t) solved from its six end conditions, the rods by vector
    # geometry of the inverse kinematics, differenced: within the limits at the shortest
    # duration, over one of them 2 % faster.
    path = TipFollowingPath(machine, new_path)
    sd0, sdd0, _ = path_rates(path, 0.0, first.joints.qd[k], first.joints.qdd[k])

    def worst_ratio(duration):
        rows = [[duration**p for p in range(6)], [0, 1, 2 * duration, 3 * duration**2,
                                                   4 * duration**3, 5 * duration**4],
                [0, 0, 2, 6 * duration, 12 * duration**2, 20 * duration**3],
                [1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 2, 0, 0, 0]]
        c = np.linalg.solve(np.array(rows, dtype=float), [1, 0, 0, 0, sd0, sdd0])
        t = np.linspace(0.0, duration, 20001)
        lengths = oracles.cylinder_lengths(machine, path.positions(np.polyval(c[::-1], t)))
        speed = np.abs(np.gradient(lengths, t, axis=0))[1:-1].max(axis=0)
        acceleration = np.abs(np.gradient(np.gradient(lengths, t, axis=0), t, axis=0))[2:-2]
        return max((speed / problem.limits.max_speed).max(),
                   (acceleration.max(axis=0) / problem.limits.max_acceleration).max())

    assert worst_ratio(fastest.duration) <= 1 + 1e-4
    assert worst_ratio(0.98 * fastest.duration) > 1 + 1e-3


def test_lspb_from_rest_with_a_start_acceleration_starts_with_it(machine):
    """A start acceleration at rest (TOPP-RA's first instant: at rest, accelerating along the
    line) is honoured: LSPB's first blend is at that rate, the plan starts in that state, and
    every limit holds on the plan's dense check. Backwards along the path it is refused."""
    first = plan(_problem(machine, LEVEL), "toppra")
    given = first.joints.qdd[0]
    assert np.abs(first.joints.qd[0]).max() == 0.0 and np.abs(given).max() > 1e-3
    state = BoundaryState(np.zeros(3), given, np.zeros(3), np.zeros(3))
    problem = _problem(machine, LEVEL, boundary=state)
    second = plan(problem, "lspb")
    assert np.abs(second.joints.qd[0]).max() < 1e-12
    assert np.abs(second.joints.qdd[0] - given).max() < 1e-9 * np.abs(given).max()
    assert_valid_plan(problem, second, "lspb")
    backwards = _problem(machine, LEVEL, boundary=BoundaryState(np.zeros(3), -given,
                                                                np.zeros(3), np.zeros(3)))
    with pytest.raises(InvalidProblem, match="backwards") as refused:
        plan(backwards, "lspb")
    assert refused.value.field == "start_acceleration"


@pytest.mark.parametrize("tip_path", [LEVEL, DIG], ids=["levelling", "digging"])
@pytest.mark.parametrize("fraction", [1.0, 0.3])
def test_toppra_from_rest_with_a_start_acceleration_holds_it(machine, tip_path, fraction):
    """A start acceleration at rest along the path is held for ``START_HOLD``, as a moving
    start's is: the returned motion's acceleration at t = 0, from finite differences of its
    positions alone (q(h) - q(0) = q'' h^2 / 2 while it is held, q' = 0), is the one given;
    every limit holds on the dense check; holding less than the limits allow costs at most the
    hold itself. Refused (422 naming the field): backwards, off the path, past what the limits
    can hold, and a duration (stretching would change it)."""
    fastest = plan(_problem(machine, tip_path), "toppra")
    given = fraction * fastest.joints.qdd[0]        # at rest, accelerating along the path
    problem = _problem(machine, tip_path,
                       boundary=BoundaryState(np.zeros(3), given, np.zeros(3), np.zeros(3)))
    held = plan(problem, "toppra")
    h = 2e-5
    q0, q1, q2 = held.motion.at(np.array([0.0, h, 2 * h])).q
    assert np.abs(2 * (q1 - q0) / h**2 - given).max() < 1e-5 * np.abs(given).max()
    assert np.abs((q2 - 2 * q1 + q0) / h**2 - given).max() < 1e-5 * np.abs(given).max()
    assert np.abs(held.joints.qd[0]).max() == 0.0
    assert_valid_plan(problem, held, "toppra")
    assert fastest.duration - 1e-6 <= held.duration <= fastest.duration + START_HOLD
    for wrong, field in ((-given, "start_acceleration"),
                         (given + 0.05 * np.cross(given, [0.0, 0.0, 1.0]), "start_acceleration")):
        with pytest.raises(InvalidProblem) as refused:
            plan(replace(problem, boundary=BoundaryState(np.zeros(3), wrong, np.zeros(3),
                                                         np.zeros(3))), "toppra")
        assert refused.value.field == field
    with pytest.raises((Infeasible, InvalidProblem)) as refused:
        plan(replace(problem, boundary=BoundaryState(np.zeros(3), 1.01 * given / fraction,
                                                     np.zeros(3), np.zeros(3))), "toppra")
    assert refused.value.field.startswith("start_acceleration")
    with pytest.raises(InvalidProblem) as refused:
        plan(replace(problem, duration=held.duration * 1.2), "toppra")
    assert refused.value.field == "duration"


@pytest.mark.parametrize("fraction", [0.1, 0.2, 0.5, 0.8])
def test_a_toppra_replan_with_dynamic_limits_plans_within_them(machine, fraction):
    """From its own state on paper-levelling with the dynamic limits of an empty bucket, onto
    the rest of the line, cruising on the stick's valve limit (0.1 ... 0.5): a plan (every such
    replan answered solver_failed, "please report it", once the path-following re-check became
    exact: the valve row was left 5e-6 of the duration between TOPP-RA's grid points, which a
    moving plan cannot be stretched to cover; then a residual of 2e-5 was allowed), its rows
    held tighter (not at its start, where that would refuse the start rate), and by RNEA on
    the URDF (``test_load_rows.oracle_ratios``) within the planned margins on a grid 40 times
    denser than its samples and both sides of every grid point of its law."""
    from planning.dynamics.load import Load
    from tests.planning.optimisation.test_load_rows import oracle_ratios

    first = plan(_problem(machine, LEVEL, load=Load()), "toppra")
    k = int(fraction * first.joints.t.size)
    x, y, psi = first.tip[k]
    state = BoundaryState(first.joints.qd[k], first.joints.qdd[k], np.zeros(3), np.zeros(3),
                          start_acceleration_given=True)
    problem = _problem(machine, replace(LEVEL, start=(x, y)), boundary=state, load=Load(),
                       sample_time=1e-3)
    second = plan(problem, "toppra")
    assert np.abs(second.joints.qd[0] - first.joints.qd[k]).max() < 1e-9
    assert second.diagnostics.toppra[0].retimed_by == 1.0
    knots = np.asarray(second.diagnostics.switch_times)
    t = np.unique(np.concatenate([np.linspace(0.0, second.duration, 40 * second.joints.t.size),
                                  np.nextafter(knots, 0.0), np.nextafter(knots, np.inf)]))
    force, valve = oracle_ratios(machine, Load(), *second.motion.at(t)[:3])
    assert force.max() <= 1 + 1e-9 and valve.max() <= 1 + 1e-9, (force.max(), valve.max())


@pytest.mark.parametrize("start_x", [3.45, 3.4])
def test_a_toppra_start_at_its_fastest_rate_with_dynamic_limits_still_plans(machine, start_x):
    """A replan whose start sits on a limit: along paper-levelling's line from x = ``start_x``
    with the dynamic limits of an empty bucket, at the fastest start rate TOPP-RA's controllable
    set allows (``fastest_start_rate``): a plan, holding the rate, within the planned margins by
    RNEA on a dense grid (its rows are held tighter from a moving start, but not where that
    would lower the fastest start rate: holding every row tighter had refused these), and a
    start 1e-6 faster refused, naming start_velocity."""
    from planning.dynamics.load import Load
    from planning.planners.time_optimal import fastest_start_rate
    from tests.planning.optimisation.test_load_rows import oracle_ratios

    tip_path = replace(LEVEL, start=(start_x, -1.1))
    path = TipFollowingPath(machine, tip_path)
    problem = _problem(machine, tip_path, load=Load())
    rate = fastest_start_rate(problem, path)
    velocity = path.derivatives(np.array([0.0]))[1][0] * rate
    result = plan(replace(problem, boundary=BoundaryState(velocity, np.zeros(3), np.zeros(3),
                                                          np.zeros(3))), "toppra")
    assert np.abs(result.joints.qd[0] - velocity).max() < 1e-9
    t = np.linspace(0.0, result.duration, 40001)
    force, valve = oracle_ratios(machine, Load(), *result.motion.at(t)[:3])
    assert force.max() <= 1 + 1e-9 and valve.max() <= 1 + 1e-9, (force.max(), valve.max())
    with pytest.raises(Infeasible) as refused:
        plan(replace(problem, boundary=BoundaryState(velocity * (1 + 1e-6), np.zeros(3),
                                                     np.zeros(3), np.zeros(3))), "toppra")
    assert refused.value.field == "start_velocity"


@pytest.mark.parametrize("method", ["quintic", "lspb"])
@pytest.mark.parametrize("fraction", [0.15, 0.3])
def test_a_replan_with_dynamic_limits_onto_a_new_line_keeps_them(machine, method, fraction):
    """``benchmarks.replan``'s replans (an empty bucket's dynamic limits, from the state of a
    levelling plan onto a new line to x = 0.8 m), where those limits set the quintic's
    duration (its search takes their rows on the path's grid, once): continuous, and by RNEA on
    the URDF (``test_load_rows.oracle_ratios``) within the planned force and valve margins
    at 1 ms samples, to 1e-9, and tight (the stick's valve at 0.999 of its margin)."""
    from planning.dynamics.load import Load
    from tests.planning.optimisation.test_load_rows import oracle_ratios

    first = plan(_problem(machine, LEVEL, load=Load()), method)
    k = int(fraction * first.joints.t.size)
    x, y, psi = first.tip[k]
    state = BoundaryState(first.joints.qd[k], first.joints.qdd[k], np.zeros(3), np.zeros(3),
                          start_acceleration_given=True)
    problem = _problem(machine, LinePath((x, y), (0.8, y), (psi, psi)), boundary=state,
                       load=Load(), sample_time=1e-3)
    second = plan(problem, method)
    for before, after in ((first.joints.qd, second.joints.qd),
                          (first.joints.qdd, second.joints.qdd)):
        assert np.abs(after[0] - before[k]).max() < 1e-9
    j = second.joints
    force, valve = oracle_ratios(machine, Load(), j.q, j.qd, j.qdd)
    assert force.max() <= 1 + 1e-9 and valve.max() <= 1 + 1e-9, (force.max(), valve.max())
    assert valve.max() > 0.99       # the stick's valve sets the duration: the rows are tight


def test_a_moving_quintic_law_is_passed_where_its_positions_say():
    """``MovingQuinticLaw.passing``: the times found give back the positions asked for (its own
    polynomial, evaluated by numpy's polyval), and its rates are the law's at those times."""
    from planning.interpolation.time_laws import MovingQuinticLaw

    law = MovingQuinticLaw(1.7, (0.6, -0.4))
    s = np.linspace(0.0, 1.0, 1001)
    tau, rate, curvature = law.passing(s)
    position, first, second, _ = law.unit(tau)
    moving = first > 1e-3
    assert np.abs(position - s)[moving].max() < 1e-13
    assert np.abs(position - s).max() < 1e-9          # where it creeps to rest, too
    assert np.all(np.diff(tau) >= 0) and tau[0] == 0.0
    np.testing.assert_array_equal(rate, first)
    np.testing.assert_array_equal(curvature, second)
