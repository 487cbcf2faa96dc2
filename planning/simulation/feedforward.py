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
moving as planned from ``x_k`` to ``x_{k+1}``, delivers ``A_A p_A - A_B p_B = F_{k+1} - E_k /
Ts`` at the interval's end, ``E_k`` (N s) the impulse of the model's force so far less the
plan's (``kernel.IMPULSE_GAIN`` says why: the force under a held spool does not follow the plan's
between the samples, and the rods integrate what that leaves). The model then takes that step,
so its pressures are the planned pressures and the next interval starts from them (a deadbeat
inverse: a force the model misses by clipping is asked for again in the next interval). That accounts for

- compressibility: the flow ``A v + (V / beta) dp/dt`` for the planned change of pressure (a
  changing load compresses or expands the oil column before the rod moves);
- the load-dependent valve gain at the planned pressures (``sqrt(p_S - p_A)`` etc. of the model's
  own pressure state, which lags the steady value after a start from rest or a reversal: the
  pressure level of the two chambers (the split between them at a given force) takes time to
  settle when the valve opens, which a steady inverse cannot see);
- friction, by the force target.

The chamber step is the plant's own (``kernel.chamber_step``: linearly implicit Euler, ``p += h
f / (1 - h df/dp)``, the volumes at the step's end and the rod's mean speed over it), taken as
often as the plant takes it: ``substeps`` steps of ``Ts / substeps`` per interval, the rod at
the plan's displacements at those steps. (One step of ``Ts`` per interval, as before, left the
model's pressures a first-order discretisation error away from the plant's: 0.37 / 0.32 mm of
the tooth on feedforward alone, ``paper-digging``, the same for every plan.) The force at the
interval's end rises monotonically with the signed command (more flow into A and less into B
either way); the command is its root in [-1, 1] (secant steps from the last interval's, then
the Illinois rule, to 1e-6 N). The plan's impulse over each interval is the trapezoid on the planned forces at
the model's steps, as the plant's velocity Verlet applies a force.

What the model knows: the machine file's circuit (supply, tank, bulk modulus, dead volumes, valve
coefficient and orifice law with its laminar rounding, the valve edges' and the piston seal's
nominal leaks, port reliefs and make-up valves: ``hydraulics.chamber_flow``), seal friction, the
nominal masses and the planned load. It leaves out leaks other than the machine file's (wear),
a load other than the planned one and any mass error (``model_error``); the PID corrects what
they cause. Without the nominal leaks, as before, the model's shut valve held its chambers
where the plant's leaks drain them: the start pose held still drifted 10-14 mm at the tooth on
feedforward alone, and under the PID 1.7 / 4.2 mm (``benchmarks.jerk_limited``'s standing-still
rows). Its pressures start at the nominal steady state of the plan's first sample
(``hydraulics.hold_pressures``), which the plant starts from too.
"""

from __future__ import annotations


import numpy as np

from planning.simulation.hydraulics import (CylinderHydraulics, HydraulicParameters,
                                            circuit_constants)
from planning.simulation.kernel import IMPULSE_GAIN, feedforward_steps


def valve_feedforward(params: HydraulicParameters, cylinder: CylinderHydraulics,
                      displacement, force, ts: float, start: tuple[float, float],
                      substeps: int = 1, impulse=None, impulse_gain: float = IMPULSE_GAIN
                      ) -> tuple[np.ndarray, np.ndarray]:
    """One cylinder's feedforward: (u (K,), the model's pressures (K ``substeps`` + 1, 2) Pa at
    its steps).

    ``displacement`` (m) at the K ``substeps`` + 1 ends of the model's chamber steps (every
    ``ts / substeps`` from the first sample), ``force`` (N) at the K + 1 interval ends (the
    controller's samples and one more), ``impulse`` (N s, K) the plan's over each interval
    (default: the trapezoid of ``force``), ``ts`` the interval (s), ``start`` the model's
    (p_A, p_B) at the first sample. ``u`` is clipped to [-1, 1]; the pressures are the model's
    under the clipped command. ``impulse_gain``: the correction of the force targets by the
    impulse left over (0: the end forces alone).
    """
    c = cylinder
    x = np.asarray(displacement, dtype=float)
    f = np.asarray(force, dtype=float)
    if x.size != (f.size - 1) * substeps + 1:
        raise ValueError(f"{x.size} displacements for {f.size - 1} intervals of {substeps} "
                         "steps")
    impulse = (0.5 * ts * (f[1:] + f[:-1]) if impulse is None
               else np.asarray(impulse, dtype=float))
    return feedforward_steps(x, f, impulse, int(substeps), ts / substeps, float(start[0]),
                             float(start[1]), (c.piston_area, c.annulus_area, c.stroke,
                                               c.dead_volume_piston, c.dead_volume_rod,
                                               c.valve_gain), circuit_constants(params),
                             float(impulse_gain))
