"""Piecewise-constant jerk: exact integration, evaluation, stretching."""

import numpy as np
import pytest

from planning.optimisation.timelaw import PiecewiseCubic


def test_integration_is_exact_against_the_polynomials():
    rng = np.random.default_rng(3)
    steps = rng.uniform(0.05, 0.3, size=7)
    jerk = rng.normal(size=(7, 2))
    curve = PiecewiseCubic.integrate(steps, [0.1, -0.2], [0.3, 0.0], [0.0, 1.0], jerk)
    # step by step with numpy's polynomials: p(t) on each interval from the previous end state
    p, v, a = np.array([0.1, -0.2]), np.array([0.3, 0.0]), np.array([0.0, 1.0])
    for i, h in enumerate(steps):
        tau = np.linspace(0.0, h, 5)
        start = curve.knots[i]
        value, _first, _second, third = curve.evaluate(start + tau[:-1])
        expected = p + np.outer(tau[:-1], v) + np.outer(tau[:-1] ** 2 / 2, a) \
            + np.outer(tau[:-1] ** 3 / 6, jerk[i])
        assert np.abs(value - expected).max() < 1e-12
        assert np.abs(third - jerk[i]).max() == 0
        p = p + h * v + h * h / 2 * a + h**3 / 6 * jerk[i]
        v = v + h * a + h * h / 2 * jerk[i]
        a = a + h * jerk[i]
    assert np.abs(curve.evaluate([curve.duration])[0][0] - p).max() < 1e-12
    assert curve.squared_jerk_integral() == pytest.approx(steps @ jerk**2)


def test_stretching_scales_each_derivative():
    curve = PiecewiseCubic.integrate([0.2, 0.5, 0.3], [1.0], [0.5], [-0.2],
                                     [[3.0], [-1.0], [0.5]])
    slow = curve.stretched(2.0)
    t = np.linspace(0.0, curve.duration, 11)
    for k, (fast, stretched) in enumerate(zip(curve.evaluate(t), slow.evaluate(2.0 * t))):
        assert np.abs(stretched - fast / 2.0**k).max() < 1e-12
    assert slow.duration == pytest.approx(2.0 * curve.duration)
    assert slow.squared_jerk_integral() == pytest.approx(curve.squared_jerk_integral() / 2.0**5)


def test_dense_times_hold_every_knot_and_bad_steps_are_refused():
    curve = PiecewiseCubic.integrate([0.2, 0.5], [0.0], [0.0], [0.0], [[1.0], [-1.0]])
    t = curve.dense_times(4)
    assert t.size == 9 and np.all(np.diff(t) > 0) and set(curve.knots) <= set(t)
    with pytest.raises(ValueError):
        PiecewiseCubic.integrate([0.2, 0.0], [0.0], [0.0], [0.0], [[1.0], [-1.0]])
