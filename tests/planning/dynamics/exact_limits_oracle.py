"""The shortest plans of three shapes along a tip path under the EXACT limits, built without the
planner (after the attack's ``attack_scratch3``: ``quintic_dyn.py``, ``lspb_dyn.py``,
``topp_exact.py``): no rows, no tangents, no friction bound.

- the path: joint angles by the tests' own inverse kinematics (``tests.oracles.tip_inverse``) at
  points of s, q_s and q_ss by five-point differences; rod rates from the tests' vector geometry
  (``tests.oracles.cylinder_lengths``, central differences in each joint);
- the rod force: Pinocchio's RNEA on the URDF with the payload (``urdf_model``), split into its
  terms along the path (F = A s'' + B s'^2 + G, the three by RNEA at (q, 0, q_s), (q, q_s, q_ss)
  and (q, 0, 0)), divided by dL/dtheta, plus the simulator's seal friction at the rod speed,
  exactly (``F_c tanh(v / v_s) + b v``, the machine file's); no soil;
- the limits by their definitions: rod speed by direction, rod acceleration, pump flow (the
  machine's), force within ``FORCE_MARGIN`` x relief x area, the open valve's speed (the
  simulator's ``open_valve_speed_squared``) times ``VALVE_MARGIN``, and the outlet chamber's
  w(L) of ``outlet_oracle`` (the plant's chamber balance solved in closed form, vectorised here).
  (The valve's inlet-speed row is not modelled: it does not bind on these paths.)

Shortest durations: the rest-to-rest quintic in s by bisection on T; the trapezoid in s by brute
force over its shape (blend end x, brake start y) with the fastest cruise by bisection; the
phase-plane optimum by reachability (a backward pass of the largest controllable s'^2 by
bisection, then the greedy forward pass) with each point's range of s'' at a given s'^2 exact
(every limit is linear or monotone in s'' there).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planning.constraints import FORCE_MARGIN, PRESSURE_MARGIN, VALVE_MARGIN
from planning.planners.problem import RodLimits
from planning.simulation.hydraulics import (HydraulicParameters, machine_cylinders,
                                            open_valve_speed_squared)
from tests.oracles import cylinder_lengths, tip_inverse
from tests.planning.dynamics.urdf_model import urdf_model

STEP = 1e-5
"""Step in s of the five-point differences of the inverse kinematics."""


def _levers(machine, q):
    """(dL/dtheta, d^2L/dtheta^2) (M, 3) each by central differences of the vector geometry."""
    h = 1e-5
    first, second = np.zeros_like(q), np.zeros_like(q)
    centre = cylinder_lengths(machine, q)
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = h
        up, down = cylinder_lengths(machine, q + dq)[:, j], cylinder_lengths(machine, q - dq)[:, j]
        first[:, j] = (up - down) / (2 * h)
        second[:, j] = (up - 2 * centre[:, j] + down) / h**2
    return first, second


def outlet_speeds(cyl, params, load, retracting):
    """``outlet_oracle.outlet_speed`` of an array of loads (N against the motion), one cylinder
    and direction: the 2 x 2 chamber balance by Cramer's rule."""
    load = np.asarray(load, dtype=float)
    ps, pt = params.relief_pressure_pa, params.tank_pressure_pa
    cl, ci = params.valve_leakage_m3pspa, params.cylinder_leakage_m3pspa
    p_out = PRESSURE_MARGIN * params.port_relief_pressure_pa
    a_out, a_in = ((cyl.piston_area, cyl.annulus_area) if retracting
                   else (cyl.annulus_area, cyl.piston_area))
    p_in = (p_out * a_out - load) / a_in
    root_out = np.sqrt(p_out - pt)
    root_in = np.sqrt(np.maximum(ps - p_in, 0.0))
    leak_out = cl * (ps + pt - 2 * p_out) - ci * (p_out - p_in)
    leak_in = -cl * (ps + pt - 2 * p_in) - ci * (p_out - p_in)
    det = -root_out * a_in + a_out * root_in
    with np.errstate(divide="ignore", invalid="ignore"):
        opening = (-leak_out * a_in + a_out * leak_in) / det
        speed = (root_out * leak_in - root_in * leak_out) / det
    split = pt + a_out**2 * (a_in * ps - a_out * pt + load) / (a_out**3 + a_in**3)
    fallback = np.where(split < p_out, np.inf, 0.0)
    out = np.where((opening > 0) & (speed > 0), speed, fallback)
    return np.where(p_in >= ps, np.inf, np.where(p_in <= pt, 0.0, out))


@dataclass
class PathTerms:
    """A tip path at n points of s: rod rates c1 (rod velocity / s'), c2 (rod acceleration =
    c2 s'^2 + c1 s''), and the rod force's terms A, B, G (F = A s'' + B s'^2 + G + friction),
    (n, 3) each, with the machine's limits and hydraulics."""

    s: np.ndarray
    c1: np.ndarray
    c2: np.ndarray
    A: np.ndarray
    B: np.ndarray
    G: np.ndarray
    machine: object

    @classmethod
    def of(cls, machine, tip_path, payload: float, n: int) -> "PathTerms":
        s = np.linspace(0.0, 1.0, n)
        qk = [tip_inverse(machine, *tip_path.pose(s + k * STEP)) for k in (-2, -1, 0, 1, 2)]
        q = qk[2]
        qs = (qk[0] - 8 * qk[1] + 8 * qk[3] - qk[4]) / (12 * STEP)
        qss = (-qk[0] + 16 * qk[1] - 30 * qk[2] + 16 * qk[3] - qk[4]) / (12 * STEP**2)
        first, second = _levers(machine, q)
        model = urdf_model(machine, payload)
        data = model.createData()
        zero = np.zeros(3)

        def rnea(a, b, c):
            return np.array([pin.rnea(model, data, x, y, z).copy() for x, y, z in zip(a, b, c)])

        g = rnea(q, [zero] * n, [zero] * n)
        A = rnea(q, [zero] * n, qs) - g
        B = rnea(q, qs, qss) - g
        return cls(s, first * qs, second * qs**2 + first * qss, A / first, B / first,
                   g / first, machine)

    def __post_init__(self):
        m = self.machine
        self.limits = RodLimits.of(m)
        self.params = HydraulicParameters.from_machine(m)
        self.cylinders = machine_cylinders(m)
        self.piston = np.array([c.piston_area for c in self.cylinders])
        self.annulus = np.array([c.annulus_area for c in self.cylinders])
        relief = self.params.relief_pressure_pa
        self.extend_force, self.retract_force = (FORCE_MARGIN * relief * self.piston,
                                                 FORCE_MARGIN * relief * self.annulus)
        self.coulomb = np.array([c.coulomb for c in self.cylinders])
        self.viscous = np.array([c.viscous for c in self.cylinders])
        self.smoothing = m.extras["friction_smoothing_speed_mps"]

    def friction(self, v):
        return self.coulomb * np.tanh(v / self.smoothing) + self.viscous * v

    def worst(self, u, x, index=slice(None)) -> float:
        """The largest value over limit of every limit at the points ``index`` with path
        acceleration ``u`` and squared path rate ``x`` there."""
        c1, c2 = self.c1[index], self.c2[index]
        x = np.maximum(np.asarray(x, dtype=float), 0.0)[:, None]
        u = np.asarray(u, dtype=float)[:, None]
        v = c1 * np.sqrt(x)
        a = c2 * x + c1 * u
        lim = self.limits
        ratios = [np.where(v >= 0, v / lim.max_extend_speed, -v / lim.max_retract_speed),
                  np.abs(a) / lim.max_acceleration]
        if lim.max_pump_flow is not None:
            flow = np.where(v > 0, v * self.piston, -v * self.annulus).sum(axis=1)
            ratios.append((flow / lim.max_pump_flow)[:, None])
        force = self.A[index] * u + self.B[index] * x + self.G[index] + self.friction(v)
        ratios.append(np.where(force >= 0, force / self.extend_force,
                               -force / self.retract_force))
        for j, cyl in enumerate(self.cylinders):
            vj, fj = v[:, j], force[:, j]
            moving = vj != 0
            opened = np.where(vj >= 0, open_valve_speed_squared(cyl, self.params, fj, True),
                              open_valve_speed_squared(cyl, self.params, fj, False))
            with np.errstate(divide="ignore", invalid="ignore"):
                valve = np.where(opened > 0, np.abs(vj) / (VALVE_MARGIN * np.sqrt(
                    np.maximum(opened, 0.0))), np.inf)
                retracting = vj < 0
                w = np.where(retracting, outlet_speeds(cyl, self.params, fj, True),
                             outlet_speeds(cyl, self.params, -fj, False))
                outlet = np.where(w > 0, np.abs(vj) / w, np.inf)
            ratios.append(np.where(moving, valve, 0.0)[:, None])
            ratios.append(np.where(moving, outlet, 0.0)[:, None])
        return float(np.max(np.concatenate([np.atleast_2d(r).reshape(len(x), -1)
                                            for r in ratios], axis=1)))


def quintic_shortest(terms: PathTerms, low: float, high: float) -> float:
    """The shortest rest-to-rest quintic s = 10 t^3 - 15 t^4 + 6 t^5 (t = time / T) within
    every limit at the points, by bisection on T in [low, high] (``high`` feasible)."""
    # the quintic's s at the points: times where it passes them
    tau = np.linspace(0.0, 1.0, 200_001)
    s_of_tau = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    t = np.interp(terms.s, s_of_tau, tau)
    s1 = 30 * t**2 - 60 * t**3 + 30 * t**4
    s2 = 60 * t - 180 * t**2 + 120 * t**3
    for _ in range(50):
        middle = 0.5 * (low + high)
        if terms.worst(s2 / middle**2, (s1 / middle) ** 2) <= 1.0:
            high = middle
        else:
            low = middle
    return high


def _trapezoid_rate(terms: PathTerms, x: float, y: float) -> float:
    """The fastest cruise rate v (1/s) of the trapezoid accelerating to s = x, cruising to y and
    braking to rest, within every limit at the points and at both sides of x and y."""
    s = terms.s
    ends = np.clip(np.searchsorted(s, [x, x, y, y]), 0, s.size - 1)

    def holds(v):
        a1, a2 = v * v / (2 * x), v * v / (2 * (1 - y))
        u = np.where(s < x, a1, np.where(s > y, -a2, 0.0))
        X = np.where(s < x, 2 * a1 * s, np.where(s > y, 2 * a2 * (1 - s), v * v))
        return (terms.worst(u, X) <= 1.0
                and terms.worst(np.array([a1, 0.0, 0.0, -a2]), np.full(4, v * v), ends) <= 1.0)

    low, high = 0.0, 5.0
    for _ in range(24):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if holds(middle) else (low, middle)
    return low


def trapezoid_shortest(terms: PathTerms, rounds: int = 4) -> float:
    """The shortest trapezoid in s, by brute force: a 17 x 17 grid of (x, y), then 7 x 7 grids
    around the best three, three times finer each round (the attack's ``lspb_dyn.py``)."""
    grid = [(x, y) for x in np.linspace(0.02, 0.98, 17) for y in np.linspace(0.02, 0.98, 17)
            if y >= x]
    best = np.inf
    step = 0.96 / 16
    for _ in range(rounds):
        found = []
        for x, y in grid:
            v = _trapezoid_rate(terms, x, y)
            if v > 0:
                found.append(((2 + x - y) / v, x, y))
        found.sort()
        best = min(best, found[0][0])
        grid = [(x + dx, y + dy) for _, x, y in found[:3]
                for dx in np.linspace(-step, step, 7) for dy in np.linspace(-step, step, 7)
                if 1e-3 < x + dx <= y + dy < 1 - 1e-3]
        step /= 3
    return best


def phase_plane_shortest(terms: PathTerms) -> float:
    """The time-optimal s(t) at the points (s'' constant between them), by reachability: each
    point's s'' range at a given s'^2 exact; the outlet's largest load at a rod speed from a
    table of w(L) (200,001 loads, w falling)."""
    s, c1, c2, A, B, G = terms.s, terms.c1, terms.c2, terms.A, terms.B, terms.G
    lim = terms.limits
    loads = np.linspace(-5e5, 5e5, 200_001)
    tables = {}
    for j, cyl in enumerate(terms.cylinders):
        for retracting in (True, False):
            w = outlet_speeds(cyl, terms.params, loads, retracting)
            tables[j, retracting] = np.maximum.accumulate(-w)       # -w rising
    margin2 = VALVE_MARGIN**2

    def u_range(k, x):
        v = c1[k] * np.sqrt(x)
        if np.any(np.where(v >= 0, v > lim.max_extend_speed * (1 + 1e-12),
                           -v > lim.max_retract_speed * (1 + 1e-12))):
            return 1.0, -1.0
        if lim.max_pump_flow is not None and np.sum(np.where(
                v > 0, v * terms.piston, -v * terms.annulus)) > lim.max_pump_flow * (1 + 1e-12):
            return 1.0, -1.0
        low, high = -np.inf, np.inf
        f0 = B[k] * x + G[k] + terms.friction(v)          # F = A u + f0

        def keep(a, b):         # a u <= b
            nonlocal low, high
            if abs(a) < 1e-300:
                if b < 0:
                    low, high = 1.0, -1.0
            elif a > 0:
                high = min(high, b / a)
            else:
                low = max(low, b / a)

        for j, cyl in enumerate(terms.cylinders):
            keep(c1[k, j], lim.max_acceleration[j] - c2[k, j] * x)
            keep(-c1[k, j], lim.max_acceleration[j] + c2[k, j] * x)
            keep(A[k, j], terms.extend_force[j] - f0[j])
            keep(-A[k, j], terms.retract_force[j] + f0[j])
            if v[j] == 0:
                continue
            extending = v[j] > 0
            # v^2 <= margin2 (k0 + slope F), open_valve_speed_squared linear in F
            k0 = open_valve_speed_squared(cyl, terms.params, 0.0, extending)
            slope = open_valve_speed_squared(cyl, terms.params, 1.0, extending) - k0
            keep(-slope * A[k, j], slope * f0[j] + k0 - v[j] ** 2 / margin2)
            i = np.searchsorted(tables[j, not extending], -abs(v[j]), side="right") - 1
            largest = loads[i] if i >= 0 else -np.inf     # the load against the motion
            if extending:
                keep(-A[k, j], largest + f0[j])            # -F <= largest
            else:
                keep(A[k, j], largest - f0[j])             # F <= largest
        return low, high

    n = s.size
    ds = s[1] - s[0]
    controllable = np.zeros(n)
    for k in range(n - 2, -1, -1):
        def reaches(x):
            low, high = u_range(k, x)
            return (low <= high and x + 2 * ds * low <= controllable[k + 1]
                    and x + 2 * ds * high >= 0)
        a, b = 0.0, 50.0
        for _ in range(45):
            middle = 0.5 * (a + b)
            a, b = (middle, b) if reaches(middle) else (a, middle)
        controllable[k] = a
    x = np.zeros(n)
    for k in range(n - 1):
        x[k + 1] = max(min(controllable[k + 1], x[k] + 2 * ds * u_range(k, x[k])[1]), 0.0)
    return float(np.sum(2 * ds / (np.sqrt(x[:-1]) + np.sqrt(x[1:]))))
