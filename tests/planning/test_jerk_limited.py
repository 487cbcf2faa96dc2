"""The jerk-limited method against independent references: the 7-phase S-curve of one rod, finite
differences of its samples, and continuity of replans."""

import math
from dataclasses import replace

import numpy as np
import pytest

from planning.errors import Infeasible, InvalidProblem
from planning.paths.joint_paths import TipFollowingPath
from planning.paths.tip_paths import LinePath, ParabolaPath
from planning.planners import plan
from planning.planners.problem import (BoundaryState, CartesianPath, JointPath, PlanProblem,
                                       RodLimits)
from tests import oracles
from tests.plan_checks import assert_valid_plan

LEVEL = LinePath((3.5, -1.1), (1.0, -1.1), (-2.4435, -2.4435))
DIG = ParabolaPath((3.2, -1.1), (1.2, -1.1), 0.5, (-1.9199, -3.1416))


def s_curve_time(distance, v, a, j):
    """Least time (s) of a rest-to-rest move over ``distance`` (m) with |velocity| <= v,
    |acceleration| <= a, |jerk| <= j: the 7-phase S-curve, from its phase lengths."""

    def ramp(peak):      # (time, distance) from rest to the speed ``peak`` and its acceleration
        if peak * j >= a * a:
            time = peak / a + a / j
        else:
            time = 2.0 * math.sqrt(peak / j)
        return time, peak * time / 2.0        # symmetric ramp: average speed peak / 2

    time, covered = ramp(v)
    if 2.0 * covered <= distance:
        return 2.0 * time + (distance - 2.0 * covered) / v
    low, high = 0.0, v
    for _ in range(200):
        middle = (low + high) / 2
        low, high = (middle, high) if 2.0 * ramp(middle)[1] < distance else (low, middle)
    return 2.0 * ramp(high)[0]


def _rod_jerk_by_differences(machine, result):
    """Third differences of the cylinder lengths of the returned joints (vector geometry): each
    is a weighted mean of the jerk over three samples, so bounded by its largest value."""
    lengths = oracles.cylinder_lengths(machine, result.joints.q)[:-1]    # evenly spaced
    dt = result.joints.t[1]
    third = np.diff(lengths, 3, axis=0)
    return np.abs(third).max(axis=0) / dt**3


def _rod_jerk_by_chain_rule(machine, q, qd, qdd, qddd, h=1e-3):
    """Rod jerk L_ttt q'^3 + 3 L_tt q' q'' + L_t q^(3) with the linkage's derivatives in each joint
    from central differences of vector-geometry lengths (each length depends on its own joint)."""
    m2, m1, l0, p1, p2 = oracles.cylinder_lengths(machine, q + h * np.arange(-2, 3)[:, None])
    first = (p1 - m1) / (2 * h)
    second = (p1 - 2 * l0 + m1) / h**2
    third = (p2 - 2 * p1 + 2 * m1 - m2) / (2 * h**3)
    return third * qd**3 + 3 * second * qd * qdd + first * qddd


def _rod_jerk_of_motion(machine, motion, t, h=2e-3):
    """|rod jerk| (N, 3) of the returned motion at times ``t`` (``_rod_rates_of_motion``)."""
    return np.abs(_rod_rates_of_motion(machine, motion, t, h)[2])


def _rod_rates_of_motion(machine, motion, t, h=2e-3):
    """Rod velocity L_t q', acceleration L_tt q'^2 + L_t q'' and jerk L_ttt q'^3 + 3 L_tt q' q''
    + L_t q''' (N, 3) each of the returned motion at times ``t``, with the linkage's derivatives
    in each joint from central differences of vector-geometry lengths in extended precision,
    Richardson-extrapolated from steps h and 2 h (about 1e-12 relative; each length depends on
    its own joint)."""
    q, qd, qdd, qddd = motion.at(t)
    q = np.asarray(q, dtype=np.longdouble)

    def differences(step):
        m2, m1, l0, p1, p2 = (oracles.cylinder_lengths(machine, q + k * step)
                              for k in (-2, -1, 0, 1, 2))
        return ((p1 - m1) / (2 * step), (p1 - 2 * l0 + m1) / step**2,
                (p2 - 2 * p1 + 2 * m1 - m2) / (2 * step**3))

    fine, coarse = differences(np.longdouble(h)), differences(np.longdouble(2 * h))
    first, second, third = ((4 * a - b) / 3 for a, b in zip(fine, coarse))
    return tuple(rate.astype(float) for rate in (
        first * qd, second * qd**2 + first * qdd,
        third * qd**3 + 3 * second * qd * qdd + first * qddd))


@pytest.mark.parametrize("path", [
    CartesianPath((DIG,), "cartesian"), CartesianPath((LEVEL,), "cartesian"),
    JointPath(np.array([[0.0, -1.5708, -1.0472], [0.2, -1.2, -0.6], [0.3491, -1.0472, -0.3491]]))],
    ids=["digging", "levelling", "joint spline"])
def test_the_summary_rod_jerk_is_the_exact_peak_of_the_motion(machine, path):
    """The summary's rod jerk against brute force: the rod jerk of the returned motion from
    vector geometry (``_rod_jerk_of_motion``) at 100,001 times and one float on each side of
    every knot (where it jumps), then 2,001 more between the neighbours of each maximum. The
    summary is that peak to 2e-11 relative, neither below nor above it (a grid of 32 points per
    interval refined 201-fold, as before, was 1e-10 below it on digging)."""
    result = plan(PlanProblem(machine, path, RodLimits.of(machine)), "jerk_limited")
    peak = _exact_jerk_peak(machine, result)
    assert np.all(np.abs(result.peaks.jerk / peak - 1.0) < 2e-11), result.peaks.jerk / peak - 1
    assert np.all(result.peaks.jerk <= machine.max_jerks * (1 + 1e-9))


def test_a_rod_jerk_peak_on_the_left_of_a_switch_is_in_the_summary(machine):
    """The attack's F30: the bucket's jerk peaks on the left side of a switch, where it jumps;
    the summary had the right side's value (1.1 % low): a time one float inside the switch in
    the law's normalised time rounded across the knot in seconds."""
    from application.convert import plan_problem
    from application.schemas.plan import PlanRequest
    from application.settings import ApplicationSettings

    request = PlanRequest.model_validate({
        "path": {"kind": "cylinders", "waypoints": [
            [1.42885771637824, 1.4453267356278308, 1.0889020158978884],
            [1.6287763595468747, 1.9837132266551336, 1.3842740623583905],
            [1.5448389489491388, 1.6983357066987061, 1.3009520331067799],
            [1.0797638383885761, 1.451832191979078, 1.4356268422035516],
            [1.0618802858963123, 1.8121840641076798, 1.6010110133368782]]},
        "method": "jerk_limited", "sample_time": 0.02,
        "limits": {"max_retract_speed": {"stick": 0.2598855731612861,
                                         "bucket": 0.2849195667183686}}})
    result = plan(plan_problem(request, machine, ApplicationSettings(plan_budget_s=300.0)),
                  "jerk_limited")
    peak = _exact_jerk_peak(machine, result)     # (the differences' error: ~2e-11 here)
    assert np.all(np.abs(result.peaks.jerk / peak - 1.0) < 1e-10), result.peaks.jerk / peak - 1


def _exact_jerk_peak(machine, result) -> np.ndarray:
    """(3,) the largest |rod jerk| of the returned motion by brute force (see above)."""
    duration = result.duration
    knots = np.asarray(result.diagnostics.switch_times)
    sides = np.concatenate([knots - 1e-12 * duration, knots + 1e-12 * duration])
    t = np.unique(np.concatenate([np.linspace(0.0, duration, 100_001), sides]))
    jerk = _rod_jerk_of_motion(machine, result.motion, t)
    peak = jerk.max(axis=0)
    for j in range(3):
        i = int(np.argmax(jerk[:, j]))
        low, high = t[max(i - 1, 0)], t[min(i + 1, t.size - 1)]
        near = np.concatenate([np.linspace(low, high, 2001),
                               sides[(sides > low) & (sides < high)]])
        peak[j] = max(peak[j], _rod_jerk_of_motion(machine, result.motion, near)[:, j].max())
    return peak


@pytest.mark.parametrize("joint, travel", [(1, 0.6), (1, 0.15), (0, 0.5), (2, 1.0)])
def test_one_moving_joint_takes_the_s_curve_time_of_its_rod(machine, joint, travel):
    start = np.array([0.0, -1.5, -1.0])
    end = start.copy()
    end[joint] += travel
    problem = PlanProblem(machine, JointPath(np.stack([start, end])), RodLimits.of(machine),
                          sample_time=0.002)
    result = plan(problem, "jerk_limited")
    distance = abs(oracles.cylinder_lengths(machine, end[None])[0, joint]
                   - oracles.cylinder_lengths(machine, start[None])[0, joint])
    cylinder = machine.cylinders[joint]
    best = s_curve_time(distance, cylinder.max_speed, cylinder.max_acceleration,
                        cylinder.max_jerk)
    # no plan within the limits beats the S-curve; ours, 40 constant-jerk intervals at 99.5 %
    # of the limits, is close to it
    assert best * (1 - 1e-9) <= result.duration <= best * 1.04, (result.duration, best)
    assert_valid_plan(problem, result, "jerk_limited")


@pytest.mark.parametrize("tip_path", [DIG, LEVEL], ids=["digging", "levelling"])
def test_rod_jerk_of_the_returned_samples_is_within_the_limit(machine, tip_path):
    problem = PlanProblem(machine, CartesianPath((tip_path,), "cartesian"),
                          RodLimits.of(machine), sample_time=1e-3)
    result = plan(problem, "jerk_limited")
    jerk = _rod_jerk_by_differences(machine, result)
    assert np.all(jerk <= machine.max_jerks * (1 + 1e-9) + 1e-3), jerk
    assert np.all(result.peaks.jerk <= machine.max_jerks * (1 + 1e-9))
    # the summary's peaks are those of the motion: the differences see nearly as much
    assert np.all(jerk >= result.peaks.jerk * 0.97)
    assert result.diagnostics.max_path_error < 1e-9
    assert_valid_plan(problem, result, "jerk_limited")


def test_a_tighter_jerk_limit_is_honoured_and_slows_the_plan(machine):
    path = CartesianPath((LEVEL,), "levelling")
    default = plan(PlanProblem(machine, path, RodLimits.of(machine)), "jerk_limited")
    limits = RodLimits.of(machine, max_jerk=[2.0, 3.0, 5.0])
    problem = PlanProblem(machine, path, limits, sample_time=1e-3)
    tight = plan(problem, "jerk_limited")
    assert tight.duration > default.duration
    jerk = _rod_jerk_by_differences(machine, tight)
    assert np.all(jerk <= np.array([2.0, 3.0, 5.0]) * (1 + 1e-9) + 1e-3), jerk


def test_a_longer_duration_from_rest_is_the_shortest_plan_slowed_down(machine):
    problem = PlanProblem(machine, CartesianPath((DIG,), "digging"), RodLimits.of(machine))
    fastest = plan(problem, "jerk_limited")
    slower = plan(replace(problem, duration=1.5 * fastest.duration), "jerk_limited")
    assert slower.duration == pytest.approx(1.5 * fastest.duration)
    assert np.allclose(slower.peaks.jerk, fastest.peaks.jerk / 1.5**3)
    assert slower.shortest_duration == pytest.approx(fastest.duration)


@pytest.mark.parametrize("fraction", [0.3, 0.6])
def test_a_replan_is_continuous_in_jerk_too(machine, fraction):
    first = plan(PlanProblem(machine, CartesianPath((LEVEL,), "levelling"),
                             RodLimits.of(machine)), "jerk_limited")
    k = int(fraction * first.joints.t.size)
    x, y, psi = first.tip[k]
    state = BoundaryState(first.joints.qd[k], first.joints.qdd[k], np.zeros(3), np.zeros(3),
                          first.joints.qddd[k])
    problem = PlanProblem(machine, CartesianPath((LinePath((x, y), (0.8, -1.1), (psi, psi)),),
                                                 "levelling"), RodLimits.of(machine),
                          boundary=state)
    second = plan(problem, "jerk_limited")
    for before, after in ((first.joints.q, second.joints.q), (first.joints.qd, second.joints.qd),
                          (first.joints.qdd, second.joints.qdd),
                          (first.joints.qddd, second.joints.qddd),
                          (first.cylinders.acceleration, second.cylinders.acceleration)):
        assert np.abs(after[0] - before[k]).max() < 1e-9
    # the rod jerk just after the switch: the previous plan's, by the chain rule on independent
    # geometry, against a difference of the new plan's rod accelerations over its first 0.1 ms
    dense = plan(replace(problem, sample_time=1e-4), "jerk_limited")
    after = (dense.cylinders.acceleration[1] - dense.cylinders.acceleration[0]) / 1e-4
    before = _rod_jerk_by_chain_rule(machine, first.joints.q[k], first.joints.qd[k],
                                     first.joints.qdd[k], first.joints.qddd[k])
    assert np.allclose(after, before, atol=2e-3 * machine.max_jerks.max()), (after, before)
    assert np.all(second.peaks.jerk <= machine.max_jerks * (1 + 1e-9))
    assert_valid_plan(problem, second, "jerk_limited")


def _pump_flow_by_chain_rule(machine, q, qd, h=1e-5):
    """Total pump flow (m^3/s) at joint states (N, 3): rod speeds dL/dtheta q' with dL/dtheta
    from central differences of vector-geometry lengths (each length depends on its own joint),
    times the piston area extending and the annulus area retracting."""
    plus = oracles.cylinder_lengths(machine, q + h)
    minus = oracles.cylinder_lengths(machine, q - h)
    speed = (plus - minus) / (2 * h) * qd
    pistons = np.array([c.piston_area for c in machine.cylinders])
    annuli = np.array([c.annulus_area for c in machine.cylinders])
    return np.sum(np.where(speed > 0, pistons, annuli) * np.abs(speed), axis=1)


@pytest.mark.parametrize("tip_path", [DIG, LEVEL], ids=["digging", "levelling"])
def test_a_pump_flow_limit_is_held_and_the_summary_is_never_below_the_motion(machine, tip_path):
    """A binding pump-flow limit used to be refused ("a plan over the limits ... please report
    it": the stretch to it was set by flow peaks on a grid, a little below the motion's), and the
    summary's peaks were a grid's: the pump flow 2.8e-6 below a returned sample's on levelling."""
    limit = 3e-3
    problem = PlanProblem(machine, CartesianPath((tip_path,), "cartesian"),
                          RodLimits.of(machine, max_pump_flow=limit), sample_time=1e-3)
    result = plan(problem, "jerk_limited")
    assert_valid_plan(problem, result, "jerk_limited")
    t = np.linspace(0.0, result.duration, 40001)
    q, qd = result.motion.at(t)[:2]
    flow = _pump_flow_by_chain_rule(machine, q, qd)
    assert flow.max() <= limit * (1 + 1e-9), flow.max()
    assert flow.max() > limit * (1 - 1e-3)                  # the limit binds
    assert flow.max() <= result.peaks.pump_flow * (1 + 1e-9), (flow.max(), result.peaks.pump_flow)
    speed = np.abs(np.diff(oracles.cylinder_lengths(machine, q), axis=0)) / np.diff(t)[:, None]
    assert np.all(speed.max(axis=0) <= result.peaks.speed * (1 + 1e-9))


@pytest.mark.parametrize("tip_path", [DIG, LEVEL], ids=["digging", "levelling"])
def test_the_summary_peaks_are_never_below_the_returned_motion(machine, tip_path):
    problem = PlanProblem(machine, CartesianPath((tip_path,), "cartesian"),
                          RodLimits.of(machine), sample_time=1e-3)
    result = plan(problem, "jerk_limited")
    t = np.linspace(0.0, result.duration, 40001)
    q, qd = result.motion.at(t)[:2]
    flow = _pump_flow_by_chain_rule(machine, q, qd)
    assert flow.max() <= result.peaks.pump_flow * (1 + 1e-9), (flow.max(), result.peaks.pump_flow)


def _levelling_replan(machine, k, jerk: bool, **fields):
    """A levelling plan (1 ms samples) and the problem of a replan from its sample k onto a new
    line, given q', q'' (and q''' when ``jerk``)."""
    first = plan(PlanProblem(machine, CartesianPath((LEVEL,), "levelling"), RodLimits.of(machine),
                             sample_time=1e-3, **fields), "jerk_limited")
    x, y, psi = first.tip[k]
    state = BoundaryState(first.joints.qd[k], first.joints.qdd[k], np.zeros(3), np.zeros(3),
                          first.joints.qddd[k] if jerk else None)
    return first, PlanProblem(machine, CartesianPath((LinePath((x, y), (0.8, -1.1), (psi, psi)),),
                                                     "levelling"), RodLimits.of(machine),
                              boundary=state, **fields)


def test_a_moving_start_without_a_start_jerk_leaves_it_free(machine):
    """No start_jerk given (None): the jerk is free at the start, not held at a path jerk of 0.
    Continuous in q, q', q'' and within every limit (the rod jerk by differences of
    independent geometry)."""
    first, problem = _levelling_replan(machine, 500, jerk=False)
    second = plan(problem, "jerk_limited")
    for before, after in ((first.joints.q, second.joints.q), (first.joints.qd, second.joints.qd),
                          (first.joints.qdd, second.joints.qdd)):
        assert np.abs(after[0] - before[500]).max() < 1e-9
    assert second.diagnostics.solver[0].start_jerk_held is False
    assert_valid_plan(problem, second, "jerk_limited")
    jerk = _rod_jerk_by_differences(machine, second)
    assert np.all(jerk <= machine.max_jerks * (1 + 1e-9) + 1e-3), jerk


def test_a_given_start_jerk_is_held_or_refused_naming_it(machine):
    """With the default load's dynamic limits, a replan from sample 1000 given q''': the start
    jerk is the one given, or a 422 naming start_jerk and its value (it used to be dropped
    silently, the plan starting 0.035 rad/s^3 off it)."""
    from planning.dynamics.load import Load
    from planning.errors import Infeasible

    for k in (200, 1000, 1400):
        # a previous plan's own state is held (the held first interval's load rows within the
        # limits themselves, as its kinematic rows: the state was planned 0.5 % inside them
        # at the previous plan's knots, not between them)
        first, problem = _levelling_replan(machine, k, jerk=True, load=Load())
        second = plan(problem, "jerk_limited")
        assert np.abs(second.joints.qddd[0] - first.joints.qddd[k]).max() < 1e-9
        assert second.diagnostics.solver[0].start_jerk_held
    # a start jerk far past what the rods may do (or off the path) is refused, naming it
    first, problem = _levelling_replan(machine, 1000, jerk=True, load=Load())
    given = 50.0 * first.joints.qddd[1000]
    problem = replace(problem, boundary=replace(problem.boundary, start_jerk=given))
    with pytest.raises((Infeasible, InvalidProblem)) as refused:
        plan(problem, "jerk_limited")
    assert refused.value.field == "start_jerk"


@pytest.mark.parametrize("path", [
    CartesianPath((DIG,), "cartesian"), CartesianPath((LEVEL,), "cartesian"),
    JointPath(np.array([[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]]))],
    ids=["digging", "levelling", "joint"])
def test_the_shortest_plan_from_rest_reaches_the_limit_that_binds(machine, path):
    """No uniformly faster plan is within the limits: the rod speed, acceleration or jerk of
    the returned motion (vector geometry, 20,001 times and both sides of every knot) reaches
    its limit to 1e-6, rates ~ 1/T, accelerations ~ 1/T^2 and jerks ~ 1/T^3 (the plans used to
    stop at the rows' 99.5 %: a duration 0.1 % shorter was refused naming a limit it kept)."""
    limits = RodLimits.of(machine)
    result = plan(PlanProblem(machine, path, limits), "jerk_limited")
    duration = result.duration
    knots = np.asarray(result.diagnostics.switch_times)
    t = np.unique(np.concatenate([np.linspace(0.0, duration, 20_001),
                                  knots - 1e-12 * duration, knots + 1e-12 * duration]))
    velocity, acceleration, jerk = _rod_rates_of_motion(machine, result.motion, t)
    squeeze = max(np.max(np.maximum(velocity, 0.0) / limits.max_extend_speed),
                  np.max(np.maximum(-velocity, 0.0) / limits.max_retract_speed),
                  np.sqrt(np.max(np.abs(acceleration) / limits.max_acceleration)),
                  np.cbrt(np.max(np.abs(jerk) / limits.max_jerk)))
    assert 1.0 - 1e-6 <= squeeze <= 1.0 + 1e-9, squeeze


def test_a_duration_under_the_shortest_is_refused_naming_the_shortest_and_a_broken_limit(
        machine):
    """From rest: a duration 1e-6 under the shortest plan's names the rod jerk or the
    acceleration that the plan squeezed into it breaks (by the returned shortest plan's
    peaks, from vector geometry), and a far shorter one the shortest plan's duration as its
    ``limit``, not a lower bound (1 ms used to give the 7-phase bound, 1.20 s against
    1.36 s on digging)."""
    from planning.errors import Infeasible

    limits = RodLimits.of(machine)
    problem = PlanProblem(machine, CartesianPath((DIG,), "cartesian"), limits)
    shortest = plan(problem, "jerk_limited")
    t = np.linspace(0.0, shortest.duration, 20_001)
    velocity, acceleration, jerk = _rod_rates_of_motion(machine, shortest.motion, t)
    for duration in (shortest.duration * (1 - 1e-6), 1e-3):
        with pytest.raises(Infeasible) as info:
            plan(replace(problem, duration=duration), "jerk_limited")
        error = info.value
        assert error.field == "duration" and error.value == duration
        assert error.limit == pytest.approx(shortest.duration, rel=1e-9)
        squeeze = shortest.duration / duration
        for j, cylinder in enumerate(("boom", "stick", "bucket")):
            if f"{cylinder} rod jerk" in error.message:
                assert np.abs(jerk[:, j]).max() * squeeze**3 > limits.max_jerk[j]
                break
            if f"{cylinder} rod acceleration" in error.message:
                assert (np.abs(acceleration[:, j]).max() * squeeze**2
                        > limits.max_acceleration[j])
                break
        else:
            pytest.fail(f"names no rod jerk or acceleration: {error.message}")


def _fastest_start_rate_by_the_phase_plane(machine, tip_path, limits) -> float:
    """The largest s' at the start of ``tip_path`` from which the path can be followed to rest
    within the rod limits: the oracles' phase-plane integration (its backward pass refuses a
    faster start), bisected on the start rate, at 5,001 points of the oracles' geometry."""
    s = np.linspace(0.0, 1.0, 5001)
    c1, c2 = oracles.rod_coefficients_by_differences(
        lambda s: oracles.cylinder_lengths(machine, oracles.tip_inverse(machine,
                                                                        *tip_path.pose(s))), s)

    def followed(rate):
        try:
            oracles.time_optimal_duration(s, c1, c2, limits.max_acceleration,
                                          limits.max_extend_speed, limits.max_retract_speed,
                                          sd_start=rate)
        except ValueError:
            return False
        return True

    low, high = 0.0, 10.0
    for _ in range(30):
        low, high = ((low + high) / 2, high) if followed((low + high) / 2) else (low,
                                                                               (low + high) / 2)
    return low


def test_a_start_too_fast_for_any_motion_is_refused_naming_start_velocity(machine):
    """A moving start on a short levelling line faster than any motion can follow within the
    rod limits (the phase plane's bound, by the oracles; within the rod speed limits at the
    start itself: it is the braking that cannot be done): refused naming ``start_velocity``,
    the fastest start rate as limit, before the NLP (which ran to its budget and answered
    solver_failed); a start at half that rate plans."""
    short = LinePath((3.5, -1.1), (3.3, -1.1), (-2.4435, -2.4435))
    limits = RodLimits.of(machine)
    fastest = _fastest_start_rate_by_the_phase_plane(machine, short, limits)
    path = TipFollowingPath(machine, short)
    tangent = path.derivatives(np.array([0.0]), order=2)[1][0]

    def problem(rate):
        return PlanProblem(machine, CartesianPath((short,), "levelling"), limits,
                           boundary=BoundaryState(rate * tangent, np.zeros(3)),
                           budget_s=60.0)

    with pytest.raises(Infeasible) as refused:
        plan(problem(1.1 * fastest), "jerk_limited")
    assert refused.value.field == "start_velocity"
    assert refused.value.limit == pytest.approx(fastest, rel=0.02)
    assert plan(problem(0.5 * fastest), "jerk_limited").duration > 0


# FINDINGS F2: the toppra plan of the joint move [[0, -1.5708, -1.0472], [0.3491, -1.0472,
# -0.3491]] at 40 % of its samples, replanned to the same end (a joint line, so a start
# acceleration scaled by any factor still lies along it): its stick rod accelerates at 0.9996
# of its limit, the bucket's at 0.987
F2_LINE = np.array([[0.11115258831800093, -1.4040870374010161, -0.824926663120033],
                    [0.3491, -1.0472, -0.3491]])
F2_VELOCITY = np.array([0.5721454030076235, 0.8581361587361549, 1.144126914464686])
F2_ACCELERATION = np.array([1.4693509836978116, 2.20381602711021, 2.9382810705226072])


def _f2_problem(machine, acceleration):
    return PlanProblem(machine, JointPath(F2_LINE), RodLimits.of(machine),
                       boundary=BoundaryState(F2_VELOCITY, acceleration), budget_s=60.0)


def test_a_start_near_its_rod_acceleration_limit_plans_from_its_own_state(machine):
    """F2: at 95 % of that start acceleration (the stick rod at 0.95 of its limit) the answer
    was solver_failed (the rows' 0.5 % margin left no plan, and Ipopt ran into a far local
    point from the quintic guess); it is a plan that starts in that state to 1e-9 and keeps
    every rod's speed, acceleration and jerk within its limits on a dense grid, by the
    independent geometry's derivatives of the returned motion."""
    problem = _f2_problem(machine, 0.95 * F2_ACCELERATION)
    result = plan(problem, "jerk_limited")
    assert np.abs(result.joints.q[0] - F2_LINE[0]).max() < 1e-9
    assert np.abs(result.joints.qd[0] - F2_VELOCITY).max() < 1e-9
    assert np.abs(result.joints.qdd[0] - 0.95 * F2_ACCELERATION).max() < 1e-9
    limits = problem.limits
    knots = np.asarray(result.diagnostics.switch_times)
    t = np.unique(np.concatenate([np.linspace(0.0, result.duration, 20_001),
                                  knots - 1e-12, knots + 1e-12]))
    velocity, acceleration, jerk = _rod_rates_of_motion(machine, result.motion,
                                                        np.clip(t, 0.0, result.duration))
    keep = 1.0 + 1e-9
    assert np.all(velocity <= limits.max_extend_speed * keep)
    assert np.all(-velocity <= limits.max_retract_speed * keep)
    assert np.all(np.abs(acceleration) <= limits.max_acceleration * keep)
    assert np.all(np.abs(jerk) <= limits.max_jerk * keep)
    assert_valid_plan(problem, result, "jerk_limited")


def test_a_start_no_plan_is_found_from_is_refused_naming_start_acceleration(machine):
    """F2: at the full start acceleration no jerk-limited plan is found (it was solver_failed
    naming ``method``): a 422 naming ``start_acceleration``, its limit a smaller acceleration
    along the same line from which a plan is found and starts in that state."""
    with pytest.raises(Infeasible) as refused:
        plan(_f2_problem(machine, F2_ACCELERATION), "jerk_limited")
    assert refused.value.field == "start_acceleration"
    limit = np.asarray(refused.value.limit)
    share = limit / F2_ACCELERATION          # a joint line: the limit is the start's, scaled
    assert np.allclose(share, share[0], rtol=1e-9) and 0.5 < share[0] < 1.0
    result = plan(_f2_problem(machine, limit), "jerk_limited")
    assert np.abs(result.joints.qdd[0] - limit).max() < 1e-9


JOINT_MOVE = np.array([[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]])
"""The README's joint move (FINDINGS F17's source plan)."""
REPLAN_SOURCES = {"joint": JointPath(JOINT_MOVE), "levelling": CartesianPath((LEVEL,), "levelling"),
                  "digging": CartesianPath((DIG,), "digging")}
_sources = {}


def _source(machine, kind):
    """The jerk-limited plan from rest along ``REPLAN_SOURCES[kind]`` (1 ms samples), once."""
    if kind not in _sources:
        _sources[kind] = plan(PlanProblem(machine, REPLAN_SOURCES[kind], RodLimits.of(machine),
                                          sample_time=1e-3), "jerk_limited")
    return _sources[kind]


def _rest_of(kind, source, k):
    """The rest of the source's path from its sample k: the same line in joint space, the same
    tooth line, the same parabola (its chord, sag and bucket angles from the tooth's point on)."""
    if kind == "joint":
        return JointPath(np.array([source.joints.q[k], JOINT_MOVE[1]]))
    x, y, psi = source.tip[k]
    if kind == "levelling":
        return CartesianPath((LinePath((x, y), LEVEL.end, (psi, LEVEL.bucket_angle[1])),),
                             "levelling")
    (x0, _y0), (x1, _y1) = DIG.start, DIG.end
    u = (x - x0) / (x1 - x0)
    return CartesianPath((ParabolaPath((x, y), DIG.end, DIG.depth * (1 - u) ** 2,
                                       (psi, DIG.bucket_angle[1])),), "digging")


def _off_the_source_path(machine, kind, q) -> float:
    """How far (rad or m) joint states (N, 3) are from the source's path, by independent
    geometry: off the joint line (the part of q - q0 across it), or the tooth (vector geometry
    of the pins) off the tooth line y = -1.1 or off the digging parabola over its own x."""
    if kind == "joint":
        along = (JOINT_MOVE[1] - JOINT_MOVE[0]) / np.linalg.norm(JOINT_MOVE[1] - JOINT_MOVE[0])
        offset = q - JOINT_MOVE[0]
        return float(np.abs(offset - np.outer(offset @ along, along)).max())
    x, y = oracles.world_pins(machine, q)["tip"].T
    if kind == "levelling":
        return float(np.abs(y - LEVEL.start[1]).max())
    (x0, y0), (x1, y1) = DIG.start, DIG.end
    u = (x - x0) / (x1 - x0)
    return float(np.abs(y - (y0 + (y1 - y0) * u - 4.0 * DIG.depth * u * (1.0 - u))).max())


@pytest.mark.parametrize("kind, fraction", [
    ("joint", 0.6), ("joint", 0.8), ("joint", 0.95), ("levelling", 0.3), ("levelling", 0.8),
    ("digging", 0.3), ("digging", 0.7), ("digging", 0.95)])
def test_a_replan_from_its_own_state_onto_the_rest_of_its_path_takes_what_was_left(
        machine, kind, fraction):
    """FINDINGS F17: from a jerk-limited plan's own state at t (q, q', q'' and q''' given) onto
    the rest of the same path, the rest of that plan is a feasible answer, so a replan is found
    (it was solver_failed from 60-80 % and 95 % of the joint move, digging at 30 % and 95 %
    with the start jerk) and lasts no longer than the time left (+77 % at 85 % of the joint
    move). Checked against independent references: the state at the switch to 1e-9 (the rod
    jerk by the chain rule on vector geometry), the tooth on the source's own line or parabola
    (vector geometry of the pins), every rod's speed, acceleration and jerk within its limit on
    a dense grid and both sides of every knot (the vector geometry's derivatives of the motion)
    and by third differences of the returned samples' cylinder lengths."""
    source = _source(machine, kind)
    k = int(round(fraction * (source.joints.t.size - 1)))
    state = BoundaryState(source.joints.qd[k], source.joints.qdd[k], np.zeros(3), np.zeros(3),
                          source.joints.qddd[k])
    problem = PlanProblem(machine, _rest_of(kind, source, k), RodLimits.of(machine),
                          sample_time=1e-3, boundary=state, budget_s=60.0)
    second = plan(problem, "jerk_limited")
    left = source.duration - source.joints.t[k]
    assert second.duration <= left * (1.0 + 1e-3), (second.duration, left)
    for before, after in ((source.joints.q, second.joints.q), (source.joints.qd, second.joints.qd),
                          (source.joints.qdd, second.joints.qdd),
                          (source.joints.qddd, second.joints.qddd)):
        assert np.abs(after[0] - before[k]).max() < 1e-9
    jerk_after = _rod_rates_of_motion(machine, second.motion, np.array([0.0]))[2][0]
    jerk_before = _rod_jerk_by_chain_rule(machine, source.joints.q[k], source.joints.qd[k],
                                          source.joints.qdd[k], source.joints.qddd[k])
    assert np.allclose(jerk_after, jerk_before, atol=1e-3 * machine.max_jerks.max())
    assert _off_the_source_path(machine, kind, second.joints.q) < 1e-7
    limits = problem.limits
    knots = np.asarray(second.diagnostics.switch_times)
    t = np.unique(np.clip(np.concatenate([np.linspace(0.0, second.duration, 20_001),
                                          knots - 1e-12, knots + 1e-12]), 0.0, second.duration))
    velocity, acceleration, jerk = _rod_rates_of_motion(machine, second.motion, t)
    keep = 1.0 + 1e-9
    assert np.all(velocity <= limits.max_extend_speed * keep)
    assert np.all(-velocity <= limits.max_retract_speed * keep)
    assert np.all(np.abs(acceleration) <= limits.max_acceleration * keep)
    assert np.all(np.abs(jerk) <= limits.max_jerk * keep)
    assert np.all(_rod_jerk_by_differences(machine, second) <= limits.max_jerk * keep)
    assert_valid_plan(problem, second, "jerk_limited")
