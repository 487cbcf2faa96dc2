"""The valve feedforward: spool commands that make the controller's nominal cylinder model
deliver the planned cylinder forces, oil compressibility and pressure levels included.

The plan fixes, at every controller sample ``t_k``, the rod displacement ``x_k`` (m) and the net
hydraulic force ``F_k`` (N) each cylinder must deliver: the nominal rigid-body inverse dynamics
with the planned payload, less the planned soil's force at the teeth (through ``dL/dtheta``),
plus the nominal seal friction at the planned rod speed, ``F_c tanh(v / v_s) + b v``. A valve command moves the rod only through the
chamber pressures, and those follow the flows with a lag (the oil column is a spring, ``beta /
V`` per chamber), so the command that tracks is not the steady flow gain at the planned speed:

    V_A / beta dp_A/dt = Q_A(u, p_A) - A_A v          V_B / beta dp_B/dt = Q_B(u, p_B) + A_B v

Per hold interval [t_k, t_{k+1}] the feedforward ``u_k`` is the spool command under which the
controller's model of these two chambers, started from its own pressures at ``t_k`` with the rod
moving as planned from ``x_k`` to ``x_{k+1}``, delivers ``A_A p_A - A_B p_B = F_{k+1}`` at the
interval's end. The model then takes that step, so its pressures are the planned pressures and
the next interval starts from them (a deadbeat inverse: a force the model misses by clipping is
asked for again in the next interval). That accounts for

- compressibility: the flow ``A v + (V / beta) dp/dt`` for the planned change of pressure (a
  changing load compresses or expands the oil column before the rod moves);
- the load-dependent valve gain at the planned pressures (``sqrt(p_S - p_A)`` etc. of the model's
  own pressure state, which lags the steady value after a start from rest or a reversal: the
  pressure level of the two chambers (the split between them at a given force) takes time to
  settle when the valve opens, which a steady inverse cannot see);
- friction, by the force target.

The chamber step is the plant's: linearly implicit Euler, ``p += h f / (1 - h df/dp)``, with the
volumes at the step's end and the rod's mean speed over it, here one step of ``Ts`` per interval
(five steps of 1 ms change the tracking by under 0.01 mm). With the flows linear in ``w = K_v |u|``
for a given spool direction, the force condition is a quadratic in ``w``, solved in closed form;
the direction is the one for which the force at ``u = 0`` falls on the wrong side of the target.

What the model knows: the machine file's circuit (supply, tank, bulk modulus, dead volumes, valve
coefficient and orifice law with its laminar rounding, seal friction), the nominal masses and
the planned load. It leaves out the leaks (the valve edges' and the piston seal's,
wear-dependent and not known to a controller), a load other than the planned one and any mass
error (``model_error``); the PID corrects what they cause. Its pressures start at the nominal steady state of the plan's first
sample (``hydraulics.hold_pressures``).
"""

from __future__ import annotations


import numpy as np

from planning.simulation.hydraulics import CylinderHydraulics, HydraulicParameters
from planning.simulation.kernel import feedforward_steps


def valve_feedforward(params: HydraulicParameters, cylinder: CylinderHydraulics,
                      displacement, force, ts: float, start: tuple[float, float],
                      leakage: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """One cylinder's feedforward: (u (K,), planned pressures (K + 1, 2) Pa).

    ``displacement`` (m) and ``force`` (N) at the K + 1 interval ends (the controller's samples
    and one more), ``ts`` the interval (s), ``start`` the model's (p_A, p_B) at the first sample.
    ``u`` is clipped to [-1, 1]; the pressures are the model's under the clipped command.
    ``leakage`` puts the circuit's leaks (valve edges and piston seal, as ``hydraulics
    .chamber_flow`` has them) into the model: a model identical to the plant, for the tests.
    """
    c = cylinder
    leaks = ((params.valve_leakage_m3pspa, params.cylinder_leakage_m3pspa) if leakage
             else (0.0, 0.0))
    return feedforward_steps(np.asarray(displacement, dtype=float), np.asarray(force, dtype=float),
                        ts, float(start[0]), float(start[1]),
                        (c.piston_area, c.annulus_area, c.stroke, c.dead_volume_piston,
                         c.dead_volume_rod, c.valve_gain),
                        (params.relief_pressure_pa, params.tank_pressure_pa,
                         params.valve_laminar_pressure_pa, params.bulk_modulus_pa, *leaks))
