"""How exactly the signed linkage chain agrees with independent vector geometry.

    python -m benchmarks.linkage_accuracy [--samples 100000]

Prints, per cylinder: the largest |length by (1)-(17) - length by intersecting circles| over
random joint angles across the full range (both sides of theta_b), the largest error of the inverse
(lengths -> angles), and the largest gap between forward-mode and CasADi derivatives.
"""

from __future__ import annotations

import argparse
import math

import casadi as ca
import numpy as np

from planning.kinematics.cylinders import (casadi_cylinder_lengths, cylinder_derivatives,
                                           cylinder_lengths, joint_angles)
from planning.machine.catalog import MachineCatalog
from planning.machine.model import JOINTS
from tests import oracles


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--machine", default="boreks2201")
    args = parser.parse_args()
    machine = MachineCatalog().get(args.machine)
    rng = np.random.default_rng(0)
    q = rng.uniform(machine.joint_limits[:, 0], machine.joint_limits[:, 1], (args.samples, 3))
    theta_b = machine.linkage_constants.theta_b
    below = int((q[:, 2] < theta_b).sum())
    chain = cylinder_lengths(machine, q)
    geometry_error = np.abs(chain - oracles.cylinder_lengths(machine, q)).max(axis=0)
    inverse_error = np.abs(joint_angles(machine, chain) - q).max(axis=0)
    theta = ca.SX.sym("theta", 3)
    lengths = casadi_cylinder_lengths(machine, theta)
    first = ca.diag(ca.jacobian(lengths, theta))
    f = ca.Function("f", [theta], [first, ca.diag(ca.jacobian(first, theta))])
    casadi_first, casadi_second = (np.asarray(v).T for v in f(q[:20_000].T))
    _, jet_first, jet_second = cylinder_derivatives(machine, q[:20_000])
    print(f"machine {machine.id}: {args.samples} random configurations, "
          f"{below} with theta4 < theta_b = {math.degrees(theta_b):.2f} deg")
    print(f"{'cylinder':8s} {'|chain - geometry| (m)':>23s} {'inverse error (rad)':>20s} "
          f"{'dL/dθ jet-casadi':>17s} {'d2L/dθ2 jet-casadi':>19s}")
    for j, name in enumerate(JOINTS):
        print(f"{name:8s} {geometry_error[j]:23.2e} {inverse_error[j]:20.2e} "
              f"{np.abs(jet_first - casadi_first)[:, j].max():17.2e} "
              f"{np.abs(jet_second - casadi_second)[:, j].max():19.2e}")


if __name__ == "__main__":
    main()
