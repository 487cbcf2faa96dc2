"""TOPP-RA's compiled backward pass against the toppra library's own controllable sets on the
same rows: the presets' rows with and without a planned load, a moving end, random polygons and
an infeasible end."""

import numpy as np
import pytest

from planning.dynamics.load import Load
from planning.paths.tip_paths import ParabolaPath
from planning.planners.controllable_sets import controllable_sets
from planning.planners.problem import CartesianPath, PlanProblem, RodLimits
from planning.planners.time_optimal import (_Coefficients, checked_paths, held_problem,
                                            initial_grid, scaled_rows, toppra_rows)
from planning.planners.toppra_library import toppra_solver
from tests.planning.test_paths import DIGGING, LEVELLING


def _ours(grid, rows, end_low, end_high):
    a, b, c, x_max = scaled_rows(rows)
    return controllable_sets(2.0 * np.diff(grid), a, b, c,
                             np.ascontiguousarray(x_max, dtype=float), end_low, end_high)


def _toppra(path, grid, rows, sd_low, sd_high):
    return toppra_solver(path, grid, rows).compute_controllable_sets(sd_low, sd_high)


@pytest.mark.parametrize("tip_path", [DIGGING, LEVELLING,
                                      ParabolaPath((3.8, -0.5), (1.8, -0.5), 0.3,
                                                   (-2.0, -2.6))])
@pytest.mark.parametrize("load", [None, Load(), Load(450.0)])
def test_the_planners_rows_give_toppras_controllable_sets(machine, tip_path, load):
    problem = PlanProblem(machine, CartesianPath((tip_path,)), RodLimits.of(machine),
                          load=load)
    path = checked_paths(problem)[0][0]
    grid = initial_grid(path)
    rows = toppra_rows(held_problem(problem), path, _Coefficients(machine, path, grid))
    for sd_end in (0.0, 0.3):
        theirs = _toppra(path, grid, rows, sd_end, sd_end)
        ours = _ours(grid, rows, sd_end**2, sd_end**2)
        assert not np.isnan(theirs).any()
        np.testing.assert_allclose(ours, theirs, rtol=1e-8, atol=1e-9)


class _StraightPath:          # toppra only evaluates a path for its dof and interval here
    def derivatives(self, s):
        s = np.atleast_1d(s)
        return np.column_stack([s, s, s]), np.ones((s.size, 3)), np.zeros((s.size, 3))


def test_random_polygons_and_an_unreachable_end_agree_with_toppra():
    rng = np.random.default_rng(3)
    for trial in range(20):
        n, r = int(rng.integers(5, 60)), int(rng.integers(1, 12))
        grid = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, n - 2)]))
        # rows holding around u = 0, x in [0, 4]: a u + b x <= c with c > 0, some on x alone
        a = rng.normal(size=(n, r)) * (rng.uniform(size=(n, r)) > 0.2)
        b = rng.normal(size=(n, r))
        c = rng.uniform(0.5, 2.0, size=(n, r)) + np.maximum(b, 0.0) * 0.5
        x_max = rng.uniform(1.0, 4.0, size=n)
        rows = (a, b, c, x_max)
        end = float(rng.uniform(0.0, 0.5))
        theirs = _toppra(_StraightPath(), grid, rows, end, end)
        ours = _ours(grid, rows, end**2, end**2)
        np.testing.assert_array_equal(np.isnan(ours), np.isnan(theirs))
        np.testing.assert_allclose(ours, theirs, rtol=1e-7, atol=1e-9, err_msg=str(trial))
    # x <= 1 and |u| <= 1, an end at x = 4 that no step of 0.1 reaches: nothing controllable
    n = 11
    grid = np.linspace(0.0, 1.0, n)
    rows = (np.tile([0.0, 1.0, -1.0], (n, 1)), np.tile([1.0, 0.0, 0.0], (n, 1)),
            np.ones((n, 3)), np.full(n, 1e12))
    assert np.isnan(_toppra(_StraightPath(), grid, rows, 2.0, 2.0)[:-1]).any()
    assert np.isnan(_ours(grid, rows, 4.0, 4.0)[:-1]).all()
    # the same rows with an end at x = 1.05, reachable from x = 1 (u = 0.25): both agree
    np.testing.assert_allclose(_ours(grid, rows, 1.05, 1.05),
                               _toppra(_StraightPath(), grid, rows, 1.05**0.5, 1.05**0.5),
                               atol=1e-9)
