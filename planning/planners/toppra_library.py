"""The rows of our TOPP-RA planner solved by the ``toppra`` library itself: the reference the
compiled controllable sets are tested against (``tests/planning/test_controllable_sets.py``)
and "raw toppra" in ``benchmarks/planner_comparison.py``."""

from __future__ import annotations

import numpy as np

from planning.planners.time_optimal import scaled_rows


def toppra_path(path):
    """Our path as a toppra geometric path (``__call__(s, order)``, ``dof``, ``path_interval``)."""
    from toppra.interpolator import AbstractGeometricPath

    class ToppraPath(AbstractGeometricPath):
        def __call__(self, path_positions, order=0):
            s = np.atleast_1d(np.asarray(path_positions, dtype=float))
            values = path.derivatives(s)[order]
            return values if np.ndim(path_positions) else values[0]

        @property
        def dof(self):
            return 3

        @property
        def path_interval(self):
            return np.array([0.0, 1.0])

    return ToppraPath()


def rod_constraint(rows):
    """Rows ``a u + b x <= c`` (N, m) and x bounds (N,) at a grid as a toppra
    ``LinearConstraint`` (scaled to bounds of magnitude 1: toppra's tolerances are absolute)."""
    from toppra.constraint import LinearConstraint

    a, b, c, x_max = scaled_rows(rows)

    class RodConstraint(LinearConstraint):
        def __init__(self):
            super().__init__()
            self.identical = True      # F and g: the same at every grid point

        def compute_constraint_params(self, _path, gridpoints, *args, **kwargs):
            m = a.shape[1]
            x_bound = np.column_stack([np.zeros(a.shape[0]), x_max])
            return a, b, -c, np.eye(m), np.zeros(m), None, x_bound

    return RodConstraint()


def toppra_solver(path, grid, rows):
    """toppra's TOPPRA with the seidel solver on ``rows`` at ``grid`` along ``path``."""
    import toppra

    return toppra.algorithm.TOPPRA([rod_constraint(rows)], toppra_path(path),
                                   gridpoints=grid, solver_wrapper="seidel")
