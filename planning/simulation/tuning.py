"""Linearised per-cylinder loops, their stability margins, and how the default gains were tuned.

The plant seen by one cylinder's controller is linearised about a steady state at rod speed
``v0`` (holding still, or moving slowly either way), the other joints locked. States rod
displacement x (m), rod velocity v (m/s), chamber pressures p_A, p_B (Pa); input the controller's
velocity command v_c (m/s):

    m dv/dt          = A_A p_A - A_B p_B - c v
    V_A/beta dp_A/dt = Q_A,u du/dv v_c + Q_A,pA p_A + Q_A,pB p_B - A_A v
    V_B/beta dp_B/dt = Q_B,u du/dv v_c + Q_B,pA p_A + Q_B,pB p_B + A_B v

with ``m = M_jj / (dL_j/dtheta_j)^2`` from the plant's Pinocchio mass matrix, the flow derivatives
by central differences of ``hydraulics.chamber_flows`` at the steady state (``hold_pressures``),
``du/dv`` the slope of the controller's inverse flow gain (``steady_valve_opening``) at the
planned force (nominal, empty bucket load plus the nominal friction at ``v0``), as the closed
loop applies the PID's correction (the feedforward,
``feedforward.py``, is a signal computed before the run and does not enter these loops), and ``c = b + (F_c / v_s) sech^2(v0 / v_s)`` the slope of the
friction law as simulated. The loop is sampled with a zero-order hold at Ts and closed through
equation (22) (``controller.py``).

Where damping comes from matters: with the valve open the orifice's flow-pressure slope damps
the oil column heavily; at the null only the small leakage does, and holding still it is the
smooth Coulomb friction's slope (a model property: a real seal sticks instead). Both are covered:
every cylinder is checked at five points of its joint's range (the others mid-range), with an
empty bucket and with a full bucket of soil, holding still and moving at +-``SLOW_SPEED``.

Margins (``loop_margins``): closed-loop stability from the poles of the discrete loop, the
modulus margin ``min |1 + L(e^{jwTs})|`` (its inverse is the peak sensitivity Ms), gain margin at
the first -180 degree crossing and phase margin at the first unit-gain crossing.

Tuning method (``tune``), after Astrom and Hagglund's MIGO (maximise the integral gain under a
robustness bound): for each cylinder, on a grid of kp and ki (kd and N kept from the paper's
Table 1), the largest integral gain ki whose loop is stable with Ms <= ``MAX_SENSITIVITY`` at
every linearisation point; among equal ki the larger kp. ``python -m planning.simulation.tuning``
prints the oil-column range, the worst-case margins of Table 1 and of the tuned gains, and with
``--search`` reruns the search.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.signal import cont2discrete

from planning.kinematics.cylinders import cylinder_derivatives
from planning.machine.catalog import MachineCatalog
from planning.machine.model import JOINTS, Machine
from planning.simulation.bodies import lumped_bodies
from planning.simulation.controller import DEFAULT_SAMPLE_TIME, GAIN_SETS, PAPER_TABLE1, PidGains
from planning.simulation.hydraulics import (CylinderHydraulics, HydraulicParameters,
                                            chamber_flows, cylinder_hydraulics, hold_pressures,
                                            steady_valve_opening)
from planning.simulation.multibody import build_model

MAX_SENSITIVITY = 2.0
"""Largest peak sensitivity Ms accepted (modulus margin 0.5: gain margin >= 2, phase margin >=
29 degrees), the usual robustness bound of MIGO designs."""

RANGE_POINTS = (0.1, 0.3, 0.5, 0.7, 0.9)
"""Where in each joint's range the loop is linearised (fractions of the range)."""

SLOW_SPEED = 0.05
"""m/s: the slow motion (both ways) at which the loops are also linearised; the valve is then
about a tenth open."""

FREQUENCY_POINTS = 1500
"""Frequency grid, log-spaced from 0.01 rad/s to the Nyquist frequency pi / Ts."""


@dataclass(frozen=True)
class LinearLoop:
    """One cylinder's linearised plant, discretised: ``a``, ``b``, ``c`` of
    ``x_{k+1} = a x_k + b v_c,k``, ``rod = c x_k`` at sample time ``ts`` (s); its frequency
    response ``response`` on ``omega`` (rad/s); the continuous oil-column frequency (Hz) and
    damping ratio at that point."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    ts: float
    omega: np.ndarray
    response: np.ndarray
    frequency_hz: float
    damping: float


def linear_loop(machine: Machine, plant: pin.Model, nominal: pin.Model,
                params: HydraulicParameters, cylinder: CylinderHydraulics, j: int, q,
                speed: float = 0.0, ts: float = DEFAULT_SAMPLE_TIME) -> LinearLoop:
    """Linearise cylinder ``j`` at joint angles ``q`` (rad), rod ``speed`` (m/s) on the
    ``plant`` model; the controller's feedforward load comes from ``nominal``."""
    q = np.asarray(q, dtype=float)
    length, lever, _second = cylinder_derivatives(machine, q)
    lever_j = lever[0, j]
    mass = pin.crba(plant, plant.createData(), q)[j, j] / lever_j**2
    vs = params.friction_smoothing_speed_mps
    friction = cylinder.coulomb * np.tanh(speed / vs) + cylinder.viscous * speed
    damping = cylinder.viscous + cylinder.coulomb / vs / np.cosh(speed / vs) ** 2
    load = pin.computeGeneralizedGravity(plant, plant.createData(), q)[j] / lever_j
    nominal_load = pin.computeGeneralizedGravity(nominal, nominal.createData(), q)[j] / lever_j
    u0, pa0, pb0 = hold_pressures(params, cylinder, speed, load + friction, JOINTS[j])
    x0 = length[0, j] - machine.min_lengths[j]
    aa, ab = cylinder.piston_area, cylinder.annulus_area
    va = cylinder.dead_volume_piston + aa * x0
    vb = cylinder.dead_volume_rod + ab * (cylinder.stroke - x0)
    beta = params.bulk_modulus_pa

    def flows(u, pa, pb):
        return np.array(chamber_flows(params, cylinder, u, pa, pb))

    du, dp, dv = 1e-4, 1e3, 1e-4
    q_u = (flows(u0 + du, pa0, pb0) - flows(u0 - du, pa0, pb0)) / (2 * du)
    q_pa = (flows(u0, pa0 + dp, pb0) - flows(u0, pa0 - dp, pb0)) / (2 * dp)
    q_pb = (flows(u0, pa0, pb0 + dp) - flows(u0, pa0, pb0 - dp)) / (2 * dp)
    # the closed loop's slope: at the planned force, nominal load plus nominal friction
    du_dv = (steady_valve_opening(cylinder, params, speed + dv, nominal_load + friction)
             - steady_valve_opening(cylinder, params, speed - dv, nominal_load + friction)) \
        / (2 * dv)
    a = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [0.0, -damping / mass, aa / mass, -ab / mass],
        [0.0, -beta * aa / va, beta * q_pa[0] / va, beta * q_pb[0] / va],
        [0.0, beta * ab / vb, beta * q_pa[1] / vb, beta * q_pb[1] / vb]])
    b = np.array([[0.0], [0.0], [beta * q_u[0] * du_dv / va], [beta * q_u[1] * du_dv / vb]])
    c = np.array([[1.0, 0.0, 0.0, 0.0]])
    ad, bd, cd, _dd, _ = cont2discrete((a, b, c, np.zeros((1, 1))), ts, method="zoh")
    omega = np.geomspace(1e-2, np.pi / ts, FREQUENCY_POINTS)
    z = np.exp(1j * omega * ts)
    response = (cd @ np.linalg.solve(z[:, None, None] * np.eye(4) - ad, bd))[:, 0, 0]
    poles = np.linalg.eigvals(a)
    oscillatory = poles[np.abs(poles.imag) > 1e-6]
    if oscillatory.size:
        pole = oscillatory[np.argmax(np.abs(oscillatory.imag))]
        frequency, zeta = abs(pole) / (2 * np.pi), -pole.real / abs(pole)
    else:
        frequency, zeta = 0.0, 1.0
    return LinearLoop(ad, bd, cd, ts, omega, response, float(frequency), float(zeta))


@dataclass(frozen=True)
class Margins:
    """Stability of one closed loop: ``stable``, the spectral radius of its poles, the modulus
    margin ``min |1 + L|`` and peak sensitivity ``ms``, gain margin (ratio; inf if the phase never
    crosses -180 degrees below Nyquist) and phase margin (degrees; nan without a unit crossing)."""

    stable: bool
    spectral_radius: float
    modulus_margin: float
    ms: float
    gain_margin: float
    phase_margin_deg: float


def _pid_state_space(kp, ki, kd, n, ts):
    """Equation (22) as a discrete state space with input e_k and output c_k: states I_k and
    D'_k = D_k - kd e_k (which makes the filter causal): I_{k+1} = I_k + ki ts e_k,
    D'_{k+1} = (1 - n ts) D'_k - n ts kd e_k, c_k = I_k + D'_k + (kp + kd) e_k."""
    a = np.array([[1.0, 0.0], [0.0, 1.0 - n * ts]])
    b = np.array([[ki * ts], [-n * ts * kd]])
    c = np.array([[1.0, 1.0]])
    d = np.array([[kp + kd]])
    return a, b, c, d


def pid_frequency_response(kp, ki, kd, n, ts, z) -> np.ndarray:
    """C(z) of equation (22) at complex ``z``."""
    return kp + ki * ts / (z - 1) + kd / (1 + n * ts / (z - 1))


def loop_margins(loop: LinearLoop, kp: float, ki: float, kd: float, n: float) -> Margins:
    """Margins of ``loop`` closed by (22) with these gains (error = reference - rod)."""
    ac, bc, cc, dc = _pid_state_space(kp, ki, kd, n, loop.ts)
    ap, bp, cp = loop.a, loop.b, loop.c
    # closed loop with reference 0: e = -y, u = cc xc + dc e
    top = np.hstack([ap - bp @ dc @ cp, bp @ cc])
    bottom = np.hstack([-bc @ cp, ac])
    radius = float(np.abs(np.linalg.eigvals(np.vstack([top, bottom]))).max())
    z = np.exp(1j * loop.omega * loop.ts)
    open_loop = pid_frequency_response(kp, ki, kd, n, loop.ts, z) * loop.response
    modulus = float(np.abs(1 + open_loop).min())
    phase = np.unwrap(np.angle(open_loop))
    magnitude = np.abs(open_loop)
    gain_margin = np.inf
    cross = np.nonzero(np.diff(np.sign(phase + np.pi)))[0]
    if cross.size:
        gain_margin = float(1.0 / magnitude[cross[0]])
    phase_margin = np.nan
    unit = np.nonzero(np.diff(np.sign(magnitude - 1.0)))[0]
    if unit.size:
        phase_margin = float(np.degrees(phase[unit[0]] + np.pi))
    return Margins(radius < 1.0, radius, modulus, 1.0 / modulus if modulus > 0 else np.inf,
                   gain_margin, phase_margin)


def linearisation_points(machine: Machine, j: int) -> list[np.ndarray]:
    """Joint angles where cylinder ``j``'s loop is checked: joint j across its range, others
    mid-range."""
    middle = machine.joint_limits.mean(axis=1)
    out = []
    for fraction in RANGE_POINTS:
        q = middle.copy()
        low, high = machine.joint_limits[j]
        q[j] = low + fraction * (high - low)
        out.append(q)
    return out


def loops(machine: Machine, ts: float = DEFAULT_SAMPLE_TIME) -> list[list[LinearLoop]]:
    """Per cylinder, its linear loops at every linearisation point: joint positions x (empty,
    full bucket) x (holding, +-``SLOW_SPEED``)."""
    params = HydraulicParameters.from_machine(machine)
    nominal = build_model(machine)
    cylinders = cylinder_hydraulics(machine, params, nominal)
    full = build_model(machine, lumped_bodies(machine, machine.extras.get(
        "full_bucket_soil_kg", 0.0)))
    return [[linear_loop(machine, model, nominal, params, cylinders[j], j, q, speed, ts)
             for q in linearisation_points(machine, j) for model in (nominal, full)
             for speed in (0.0, SLOW_SPEED, -SLOW_SPEED)]
            for j in range(3)]


def worst_margins(cylinder_loops: list[LinearLoop], kp, ki, kd, n) -> Margins:
    """The least stable, then least robust, of a cylinder's loops under these gains."""
    margins = [loop_margins(loop, kp, ki, kd, n) for loop in cylinder_loops]
    unstable = [m for m in margins if not m.stable]
    if unstable:
        return max(unstable, key=lambda m: m.spectral_radius)
    return min(margins, key=lambda m: m.modulus_margin)


def tune(machine: Machine, ts: float = DEFAULT_SAMPLE_TIME,
         kp_grid=None, ki_grid=None) -> PidGains:
    """The MIGO-style search of the module notes; returns gains named "tuned"."""
    kp_grid = np.round(np.geomspace(0.1, 20.0, 24), 3) if kp_grid is None else kp_grid
    ki_grid = np.round(np.geomspace(0.01, 200.0, 44), 3) if ki_grid is None else ki_grid
    per_cylinder = loops(machine, ts)
    chosen_kp, chosen_ki = [], []
    for j in range(3):
        best = (0.0, 0.0)
        for ki in ki_grid[::-1]:
            feasible = [kp for kp in kp_grid
                        if _acceptable(worst_margins(per_cylinder[j], kp, ki,
                                                     PAPER_TABLE1.kd[j], PAPER_TABLE1.n[j]))]
            if feasible:
                best = (max(feasible), ki)
                break
        chosen_kp.append(float(best[0]))
        chosen_ki.append(float(best[1]))
    return PidGains("tuned", tuple(chosen_kp), tuple(chosen_ki), PAPER_TABLE1.kd, PAPER_TABLE1.n)


def _acceptable(margins: Margins) -> bool:
    return margins.stable and margins.ms <= MAX_SENSITIVITY


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="margins of the PID gain sets; --search reruns "
                                                 "the tuning")
    parser.add_argument("--machine", default="boreks2201")
    parser.add_argument("--search", action="store_true")
    args = parser.parse_args(argv)
    machine = MachineCatalog().get(args.machine)
    per_cylinder = loops(machine)
    print("oil column of the linearised loops over the linearisation points:")
    for j, cylinder_loops in enumerate(per_cylinder):
        oscillating = [loop for loop in cylinder_loops if loop.frequency_hz > 0]
        f = [loop.frequency_hz for loop in oscillating]
        z = [loop.damping for loop in oscillating]
        print(f"  {JOINTS[j]:6s} {min(f):5.2f} .. {max(f):5.2f} Hz, damping ratio "
              f"{min(z):.3f} .. {max(z):.3f} ({len(cylinder_loops) - len(oscillating)} of "
              f"{len(cylinder_loops)} points overdamped)")
    sets = dict(GAIN_SETS)
    if args.search:
        sets["search"] = tune(machine)
    print(f"\nworst case over the points (stable with Ms <= {MAX_SENSITIVITY} required; an "
          "unstable set shows its largest closed-loop pole radius)")
    print(f"{'gains':14s} {'cyl':6s} {'kp':>7s} {'ki':>8s} {'kd':>6s} {'N':>5s} {'stable':>6s} "
          f"{'radius':>7s} {'Ms':>7s} {'GM':>7s} {'PM deg':>7s}")
    for name, gains in sets.items():
        for j in range(3):
            m = worst_margins(per_cylinder[j], gains.kp[j], gains.ki[j], gains.kd[j], gains.n[j])
            margins = (f"{m.ms:7.2f} {m.gain_margin:7.2f} {m.phase_margin_deg:7.1f}" if m.stable
                       else f"{'-':>7s} {'-':>7s} {'-':>7s}")
            print(f"{name:14s} {JOINTS[j]:6s} {gains.kp[j]:7.3f} {gains.ki[j]:8.3f} "
                  f"{gains.kd[j]:6.3f} {gains.n[j]:5.0f} {str(m.stable):>6s} "
                  f"{m.spectral_radius:7.4f} {margins}")


if __name__ == "__main__":
    main()
