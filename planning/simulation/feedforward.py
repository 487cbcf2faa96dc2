"""The valve feedforward: spool commands that make the controller's nominal cylinder model
deliver the planned cylinder forces, oil compressibility and pressure levels included.

The plan fixes, at every controller sample ``t_k``, the rod displacement ``x_k`` (m) and the net
hydraulic force ``F_k`` (N) each cylinder must deliver: the nominal rigid-body inverse dynamics
(gravity and inertia, empty bucket, through ``dL/dtheta``) plus the nominal seal friction at the
planned rod speed, ``F_c tanh(v / v_s) + b v``. A valve command moves the rod only through the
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
coefficient and orifice law with its laminar rounding, seal friction) and the nominal masses. It
leaves out the leaks (the valve edges' and the piston seal's, wear-dependent and not known to a
controller) and of course the payload, the soil and any mass error (``model_error``); the PID
corrects what they cause. Its pressures start at the nominal steady state of the plan's first
sample (``hydraulics.hold_pressures``).
"""

from __future__ import annotations

import math

import numpy as np

from planning.simulation.hydraulics import CylinderHydraulics, HydraulicParameters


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
    aa, ab, stroke = cylinder.piston_area, cylinder.annulus_area, cylinder.stroke
    va0, vb0, kv = cylinder.dead_volume_piston, cylinder.dead_volume_rod, cylinder.valve_gain
    ps, pt = params.relief_pressure_pa, params.tank_pressure_pa
    lam = params.valve_laminar_pressure_pa
    inv_lam, lam_scale = 1.0 / lam, 0.25 / math.sqrt(lam)
    tsb, inv_ts = ts * params.bulk_modulus_pa, 1.0 / ts
    if leakage:
        cl, ci = params.valve_leakage_m3pspa, params.cylinder_leakage_m3pspa
    else:
        cl = ci = 0.0
    pspt, leak_slope = ps + pt, 2.0 * cl + ci
    sqrt = math.sqrt
    x = [float(v) for v in displacement]
    f = [float(v) for v in force]
    count = len(x) - 1
    u_out = [0.0] * count
    p_out = [(0.0, 0.0)] * (count + 1)
    pa, pb = float(start[0]), float(start[1])
    p_out[0] = (pa, pb)

    def orifice(dp):
        # hydraulics.orifice (value and slope), for the rare drops below the laminar one
        a = dp if dp >= 0.0 else -dp
        if a >= lam:
            root = sqrt(a)
            return (root if dp >= 0.0 else -root), 0.5 / root
        r = dp * inv_lam
        return dp * (5.0 - r * r) * lam_scale, (5.0 - 3.0 * r * r) * lam_scale

    for k in range(count):
        x1 = x[k + 1]
        v = (x1 - x[k]) * inv_ts
        a1 = tsb / (va0 + aa * x1)
        a2 = tsb / (vb0 + ab * (stroke - x1))
        need = f[k + 1] - (aa * pa - ab * pb)
        # Each chamber's linearly implicit step is (alpha w + beta) / (e + delta w): w-independent
        # parts from the rod's motion (and the leaks), the open edge's flow and slope in w.
        ba = a1 * (cl * (pspt - 2.0 * pa) - ci * (pa - pb) - aa * v)
        bb = a2 * (cl * (pspt - 2.0 * pb) - ci * (pb - pa) + ab * v)
        ea, eb = 1.0 + a1 * leak_slope, 1.0 + a2 * leak_slope
        # force change with the valve shut (the rod's motion compresses the oil column)
        shut = aa * ba / ea - ab * bb / eb
        sign = 1.0 if need >= shut else -1.0
        # the open edges' orifice law (value, slope): hydraulics.orifice, inlined
        dp = ps - pa if sign > 0.0 else pa - pt      # A from supply, or A to tank
        if dp >= lam:
            ga = sqrt(dp)
            da = 0.5 / ga
        else:
            ga, da = orifice(dp)
        dp = pb - pt if sign > 0.0 else ps - pb      # B to tank, or B from supply
        if dp >= lam:
            gb = sqrt(dp)
            db = 0.5 / gb
        else:
            gb, db = orifice(dp)
        al, bl = sign * a1 * ga, -sign * a2 * gb     # alpha of A and B
        dl, el = a1 * da, a2 * db                    # delta of A and B
        # A_A (al w + ba) / (ea + dl w) - A_B (bl w + bb) / (eb + el w) = need, times both
        # denominators: c2 w^2 + c1 w + c0 = 0, one root w >= 0 on the chosen side
        c2 = aa * al * el - ab * bl * dl - need * dl * el
        c1 = aa * (al * eb + ba * el) - ab * (bl * ea + bb * dl) - need * (ea * el + eb * dl)
        c0 = ea * eb * (shut - need)
        if c0 > 0.0:
            c2, c1, c0 = -c2, -c1, -c0
        disc = c1 * c1 - 4.0 * c2 * c0
        root = c1 + sqrt(disc) if disc > 0.0 else c1
        w = -2.0 * c0 / root if root > 0.0 else kv
        u = sign * w / kv
        if u > 1.0:
            u, w = 1.0, kv
        elif u < -1.0:
            u, w = -1.0, kv
        u_out[k] = u
        pa, pb = pa + (al * w + ba) / (ea + dl * w), pb + (bl * w + bb) / (eb + el * w)
        p_out[k + 1] = (pa, pb)
    return np.array(u_out), np.array(p_out)
