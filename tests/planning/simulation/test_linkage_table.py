"""The simulation's dense linkage table against the exact chain (jets through (1)-(17))."""

import numpy as np

from planning.kinematics.cylinders import cylinder_derivatives
from planning.simulation.linkage_table import MARGIN, build_linkage_table, linkage_table
from planning.simulation.plant import levers
from tests.planning.simulation.helpers import make_plant


def test_table_matches_the_exact_chain_between_knots(machine):
    table = linkage_table(machine)
    rng = np.random.default_rng(21)
    q = rng.uniform(machine.joint_limits[:, 0] - MARGIN, machine.joint_limits[:, 1] + MARGIN,
                    size=(50_000, 3))
    exact = cylinder_derivatives(machine, q)
    for approx, truth in zip(table.evaluate(q), exact):
        assert np.abs(approx - truth).max() < 1e-9


def test_table_is_exact_at_its_knots_and_covers_the_range(machine):
    table = build_linkage_table(machine, intervals=50)
    knots = np.stack([t.start + t.step * np.arange(50) for t in table.joints], axis=1)
    for approx, truth in zip(table.evaluate(knots), cylinder_derivatives(machine, knots)):
        assert np.abs(approx - truth).max() < 1e-12
    for j, t in enumerate(table.joints):
        assert t.start == machine.joint_limits[j, 0] - MARGIN
        assert abs(t.stop - (machine.joint_limits[j, 1] + MARGIN)) < 1e-12


def test_the_float_lookup_used_per_step_agrees_with_the_vectorised_one(machine):
    table = linkage_table(machine)
    q = np.radians([12.3, -77.7, -101.5])
    lengths, slopes = levers(make_plant(machine)[0], *q)
    value, first, _ = table.evaluate(q)
    assert np.allclose(lengths, value, atol=1e-15) and np.allclose(slopes, first, atol=1e-15)
