"""The Newton-Euler recursion of the planar three-body chain (``inverse.ChainDynamics``),
compiled (numba): a plan evaluates it on a few dozen to a few thousand samples at a time, where
numpy's per-call cost of its ~60 small array operations (about 0.3 ms a pass) dwarfed the
arithmetic.

In its own file for numba's cache (keyed on the source file, like
``planning/planners/forward_pass.py``); compiled when imported (an explicit signature).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit("float64[:, :](float64[:, :], float64[:, :], float64[:, :], float64[:, :], boolean, "
      "float64[:], float64[:, :], float64[:], float64[:, :], float64[:], float64)", cache=True)
def chain_torques(q, qd, qdd, tip_force, with_tip, mass, com, inertia, placements, tip,
                  gravity):
    """(N, 3) joint torques (N m): ``M(q) qdd + C(q, qd) qd + g(q) - J(q)^T tip_force`` for
    (N, 3) joint angles, rates and accelerations (rad, rad/s, rad/s^2); ``tip_force`` (N, 2) (N,
    world) on the tooth tip when ``with_tip``. Bodies: ``mass`` (3,) kg, ``com`` (3, 2) m and
    ``inertia`` (3,) kg m^2 about it, in each body's frame; joint ``placements`` (3, 2) m in the
    parent's frame; ``tip`` (2,) m in the bucket's frame; gravity (m/s^2) along -y."""
    n = q.shape[0]
    tau = np.zeros((n, 3))
    origin = np.zeros((3, 2))
    centre = np.zeros((3, 2))
    force = np.zeros((3, 2))
    for k in range(n):
        angle = omega = alpha = 0.0
        ax, ay = 0.0, gravity                 # the base accelerates up: gravity, as in RNEA
        tx = ty = 0.0
        alphas = np.empty(3)
        for i in range(3):
            angle += q[k, i]
            omega += qd[k, i]
            alpha += qdd[k, i]
            alphas[i] = alpha
            c, s = np.cos(angle), np.sin(angle)
            rx = c * com[i, 0] - s * com[i, 1]
            ry = s * com[i, 0] + c * com[i, 1]
            w2 = omega * omega
            force[i, 0] = mass[i] * (ax - alpha * ry - w2 * rx)
            force[i, 1] = mass[i] * (ay + alpha * rx - w2 * ry)
            centre[i, 0] = origin[i, 0] + rx
            centre[i, 1] = origin[i, 1] + ry
            if i < 2:
                dx = c * placements[i + 1, 0] - s * placements[i + 1, 1]
                dy = s * placements[i + 1, 0] + c * placements[i + 1, 1]
                origin[i + 1, 0] = origin[i, 0] + dx
                origin[i + 1, 1] = origin[i, 1] + dy
                ax += -alpha * dy - w2 * dx
                ay += alpha * dx - w2 * dy
            else:
                tx = origin[2, 0] + c * tip[0] - s * tip[1]
                ty = origin[2, 1] + s * tip[0] + c * tip[1]
        for j in range(3):
            total = 0.0
            for i in range(j, 3):
                total += (inertia[i] * alphas[i]
                          + (centre[i, 0] - origin[j, 0]) * force[i, 1]
                          - (centre[i, 1] - origin[j, 1]) * force[i, 0])
            if with_tip:
                total -= ((tx - origin[j, 0]) * tip_force[k, 1]
                          - (ty - origin[j, 1]) * tip_force[k, 0])
            tau[k, j] = total
    return tau
