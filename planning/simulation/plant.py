"""The plant: rigid-body chain (Pinocchio), linkage, cylinders and soil, stepped in plain floats.

State, one flat tuple of floats (``State``): joint angles q0..q2 (rad), joint rates w0..w2
(rad/s), then the chamber pressures pA, pB of boom, stick and bucket (Pa). Forces: cylinder
``F_j = A_A p_A - A_B p_B - F_c tanh(v/v_s) - b v`` (hydraulic) or the held command minus
friction (ideal force actuator), as joint torques by virtual work ``tau_j = F_j dL_j/dtheta_j``,
plus the digging force on the tooth through the tip Jacobian ``J^T F``; ``qdd = ABA(q, qd, tau)``
(``pinocchio.aba``, gravity in the model). Each fixed step ``h`` (velocity Verlet with the
hydraulics between its half steps):

1. ``qd += h/2 qdd``, ``q += h qd``;
2. lengths and levers at the new angles from the linkage table;
3. each chamber pressure by a linearly implicit Euler step of ``dp/dt = beta / V (Q(p) -+ A v)``,
   ``p += h f / (1 - h df/dp)``, with ``v`` the rod's mean speed over the step (its length change
   over h, so the oil volume balance is exact), and a Newton correction on the fully implicit
   equation when the step crosses a relief or make-up valve's opening point. The valve's
   flow-pressure slope, the laminar orifice core and the make-up valves are stiff (time
   constants well below 1 ms in small chambers); the implicit step is stable for all of them;
4. forces at the new state with the rate predicted to the step's end (``qd + h/2 qdd_old``, for
   friction, soil and the Coriolis terms), ``qdd = ABA(...)``, ``qd += h/2 qdd``.

One ABA call per step (its result carries to the next). The mechanics are second order: a free
swing of the chain keeps its energy to about 1e-4 over 2 s at h = 1 ms; the pressures are first
order, which the tests bound by halving h. Everything per step is float arithmetic except the
``pin.aba`` call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from planning.machine.model import Machine
from planning.simulation.hydraulics import (CylinderHydraulics, HydraulicParameters,
                                            chamber_flow, circuit_constants)
from planning.simulation.linkage_table import LinkageTable
from planning.simulation.soil import SMOOTHING_SPEED, Soil

State = tuple[float, ...]
"""(q0, q1, q2, w0, w1, w2, pA0, pB0, pA1, pB1, pA2, pB2)."""


@dataclass(frozen=True)
class Plant:
    """What the integrator needs: the plant's Pinocchio ``model`` and its ``data`` workspace
    (scratch space, overwritten by every step: one plant per simulation, not shared between
    threads), the linkage ``table``, hydraulic ``params`` and ``cylinders``, the fully
    retracted lengths (m), the segment lengths (m), the ground height (m, world y), the digging
    resistance per metre of depth ``k b`` (N/m; 0 without soil) and its normal ratio, and
    whether cylinder friction acts. ``kernel`` holds the same constants unpacked for
    ``advance``."""

    model: pin.Model
    data: pin.Data
    table: LinkageTable
    params: HydraulicParameters
    cylinders: tuple[CylinderHydraulics, ...]
    min_lengths: tuple[float, float, float]
    segments: tuple[float, float, float]
    ground_y: float
    soil_resistance_per_depth: float = 0.0
    soil_normal_ratio: float = 0.0
    friction: bool = True
    kernel: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # The stepping loop's constants, unpacked once: circuit scalars, per-joint table tuples
        # (start, 1/step, step, coefficients, last index), per-cylinder tuples (A_A, A_B, stroke,
        # V0_A, V0_B, F_c, b, K_v).
        tables = tuple((t.start, 1.0 / t.step, t.step, t.coefficients, len(t.coefficients) - 1)
                       for t in self.table.joints)
        cylinders = tuple((c.piston_area, c.annulus_area, c.stroke, c.dead_volume_piston,
                           c.dead_volume_rod, c.coulomb if self.friction else 0.0,
                           c.viscous if self.friction else 0.0, c.valve_gain)
                          for c in self.cylinders)
        object.__setattr__(self, "kernel",
                           (circuit_constants(self.params), tables, cylinders,
                            1.0 / self.params.friction_smoothing_speed_mps))


def build_plant(machine: Machine, model: pin.Model, table: LinkageTable,
                params: HydraulicParameters, cylinders: tuple[CylinderHydraulics, ...],
                soil: Soil | None = None, bucket_width: float = 0.0,
                friction: bool = True) -> Plant:
    """A ``Plant`` for ``machine`` with rigid body ``model`` (payload and mass errors included)."""
    return Plant(model, model.createData(), table, params, cylinders,
                 tuple(float(v) for v in machine.min_lengths), machine.segment_lengths,
                 -machine.o1_height,
                 soil.specific_cutting_resistance_pa * bucket_width if soil else 0.0,
                 soil.normal_ratio if soil else 0.0, friction)


def levers(plant: Plant, q0: float, q1: float, q2: float):
    """((L0, L1, L2), (dL0, dL1, dL2)) from the table: lengths (m) and levers (m/rad)."""
    out = [_lever(t, q) for t, q in zip(plant.kernel[1], (q0, q1, q2))]
    return tuple(o[0] for o in out), tuple(o[1] for o in out)


def _newton_chamber(p_old: float, guess: float, other: float, to_supply: bool, opening: float,
                    area_flow: float, gain_h: float, c) -> float:
    """Fully implicit Euler step ``x - p_old - h beta/V (Q(x) - area_flow) = 0`` by Newton from
    ``guess``; used when a linearised step crosses a relief or make-up valve's opening point."""
    x = guess
    for _ in range(8):
        q, dq = chamber_flow(x, other, to_supply, opening, c)
        residual = x - p_old - gain_h * (q - area_flow)
        x -= residual / (1.0 - gain_h * dq)
        if abs(residual) < 1e-3:
            break
    return x


def _soil_torques(plant: Plant, q0, q1, q2, w0, w1, w2):
    """Joint torques (N m) of the digging force on the tooth, ``J^T F`` with the planar Jacobian
    (column i: the tip's offset from joint i turned by +90 degrees)."""
    l1, l2, l3 = plant.segments
    a3 = q0 + q1
    a4 = a3 + q2
    o2x, o2y = l1 * math.cos(q0), l1 * math.sin(q0)
    o3x, o3y = o2x + l2 * math.cos(a3), o2y + l2 * math.sin(a3)
    tx, ty = o3x + l3 * math.cos(a4), o3y + l3 * math.sin(a4)
    depth = plant.ground_y - ty
    if depth <= 0.0:
        return 0.0, 0.0, 0.0
    # tip velocity: sum over joints of w_i * (-(ty - y_i), tx - x_i)
    vx = -(w0 * ty + w1 * (ty - o2y) + w2 * (ty - o3y))
    vy = w0 * tx + w1 * (tx - o2x) + w2 * (tx - o3x)
    scale = plant.soil_resistance_per_depth * depth / math.sqrt(
        vx * vx + vy * vy + SMOOTHING_SPEED * SMOOTHING_SPEED)
    nx, ny = -vy, vx
    if ny < 0.0:
        nx, ny = -nx, -ny
    ratio = plant.soil_normal_ratio
    fx, fy = scale * (-vx + ratio * nx), scale * (-vy + ratio * ny)
    return (-fx * ty + fy * tx, -fx * (ty - o2y) + fy * (tx - o2x),
            -fx * (ty - o3y) + fy * (tx - o3x))


def _lever(table: tuple, theta: float) -> tuple[float, float]:
    """(L, dL/dtheta) from one joint's table, unpacked as in ``advance``."""
    start, inv_step, step, coefficients, last = table
    i = int((theta - start) * inv_step)
    i = 0 if i < 0 else (last if i > last else i)
    s = theta - (start + i * step)
    c0, c1, c2, c3, c4, c5, e1, e2, e3, e4, e5 = coefficients[i]
    return (c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5)))),
            e1 + s * (e2 + s * (e3 + s * (e4 + s * e5))))


def advance(plant: Plant, state: State, command: tuple[float, float, float], steps: int,
            h: float, hydraulic: bool = True,
            cache: tuple | None = None) -> tuple[State, int, tuple]:
    """``steps`` plant steps of ``h`` (s) under a held command: spool commands u (-1..1) for the
    hydraulic actuator, cylinder forces (N) for the ideal force actuator.

    ``cache``: (L0, L1, L2, dL0, dL1, dL2, qdd0, qdd1, qdd2) at ``state``, as the previous call
    returned it (lengths m, levers m/rad, joint accelerations rad/s^2, or None for unknown
    accelerations); it saves a table lookup and an ABA call. The accelerations of a hydraulic
    plant depend only on the state, so they carry over a change of command; a force actuator's
    are recomputed. Returns the new state, a bit mask of the cylinders whose port reliefs opened
    (bit j for cylinder j) and the new cache.

    This is where a simulation spends its time, so the three cylinders and six chambers are
    written out in float arithmetic with no helper call on the common path (a call costs as much
    as a chamber's arithmetic). ``reference_step`` is the same step written with loops and
    ``hydraulics.chamber_flow``; the tests hold the two to rounding.
    """
    model, data = plant.model, plant.data
    aba, tanh, sqrt = pin.aba, math.tanh, math.sqrt
    q0, q1, q2, w0, w1, w2, pa0, pb0, pa1, pb1, pa2, pb2 = state
    qv, wv, tau = np.array((q0, q1, q2)), np.array((w0, w1, w2)), np.zeros(3)
    consts, (t0, t1, t2), cylinders, inv_vs = plant.kernel
    ps, pt, lam, cl, ci, crack, kr, km, beta = consts
    pspt, leak_slope, hb, hh, inv_h = ps + pt, 2.0 * cl + ci, h * beta, 0.5 * h, 1.0 / h
    inv_lam, lam_scale = 1.0 / lam, 0.25 / sqrt(lam)
    (aa0, ab0, st0, va0, vb0, fc0, b0, k0), (aa1, ab1, st1, va1, vb1, fc1, b1, k1), \
        (aa2, ab2, st2, va2, vb2, fc2, b2, k2) = cylinders
    f0, f1, f2 = command
    op0, op1, op2 = k0 * abs(f0), k1 * abs(f1), k2 * abs(f2)
    ex0, ex1, ex2 = f0 >= 0.0, f1 >= 0.0, f2 >= 0.0
    lm0, lm1, lm2 = plant.min_lengths
    soil = plant.soil_resistance_per_depth > 0.0
    s0 = s1 = s2 = 0.0
    relief = 0
    if cache is None:
        (L0, d0), (L1, d1), (L2, d2) = _lever(t0, q0), _lever(t1, q1), _lever(t2, q2)
        a0 = a1 = a2 = None
    else:
        L0, L1, L2, d0, d1, d2, a0, a1, a2 = cache
    if a0 is None or not hydraulic:
        # accelerations at the start state (the force actuator's depend on the new command)
        if soil:
            s0, s1, s2 = _soil_torques(plant, q0, q1, q2, w0, w1, w2)
        v0, v1, v2 = d0 * w0, d1 * w1, d2 * w2
        if hydraulic:
            f0, f1, f2 = aa0 * pa0 - ab0 * pb0, aa1 * pa1 - ab1 * pb1, aa2 * pa2 - ab2 * pb2
        tau[0] = (f0 - fc0 * tanh(v0 * inv_vs) - b0 * v0) * d0 + s0
        tau[1] = (f1 - fc1 * tanh(v1 * inv_vs) - b1 * v1) * d1 + s1
        tau[2] = (f2 - fc2 * tanh(v2 * inv_vs) - b2 * v2) * d2 + s2
        a0, a1, a2 = aba(model, data, qv, wv, tau).tolist()
    for _ in range(steps):
        # 1. half a step of velocity, a full step of angle (velocity Verlet)
        w0 += hh * a0
        w1 += hh * a1
        w2 += hh * a2
        q0 += h * w0
        q1 += h * w1
        q2 += h * w2
        # 2. lengths and levers at the new angles (the table's quintic pieces)
        o0, o1, o2 = L0, L1, L2
        i = int((q0 - t0[0]) * t0[1])
        i = 0 if i < 0 else (t0[4] if i > t0[4] else i)
        s = q0 - (t0[0] + i * t0[2])
        c0, c1, c2, c3, c4, c5, e1, e2, e3, e4, e5 = t0[3][i]
        L0 = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
        d0 = e1 + s * (e2 + s * (e3 + s * (e4 + s * e5)))
        i = int((q1 - t1[0]) * t1[1])
        i = 0 if i < 0 else (t1[4] if i > t1[4] else i)
        s = q1 - (t1[0] + i * t1[2])
        c0, c1, c2, c3, c4, c5, e1, e2, e3, e4, e5 = t1[3][i]
        L1 = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
        d1 = e1 + s * (e2 + s * (e3 + s * (e4 + s * e5)))
        i = int((q2 - t2[0]) * t2[1])
        i = 0 if i < 0 else (t2[4] if i > t2[4] else i)
        s = q2 - (t2[0] + i * t2[2])
        c0, c1, c2, c3, c4, c5, e1, e2, e3, e4, e5 = t2[3][i]
        L2 = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
        d2 = e1 + s * (e2 + s * (e3 + s * (e4 + s * e5)))
        if hydraulic:
            # 3. chamber pressures, linearly implicit Euler, with the rod's mean speed over the
            #    step (its exact stroke change over h, so the oil volume balance is exact).
            #    The six chamber updates below are ``hydraulics.chamber_flow`` written out by
            #    hand, once per chamber: a function call per chamber per step would cost about a
            #    third of the simulation's speed (it runs at ~100x real time on 2 cores).
            # boom: mean rod speed over the step, displacement, then the two chambers
            v = (L0 - o0) * inv_h
            x = L0 - lm0
            old_a = pa0
            gh = hb / (va0 + aa0 * x)
            supply = ex0
            dp = ps - pa0 if supply else pa0 - pt
            ad = dp if dp >= 0.0 else -dp
            if ad >= lam:
                g = sqrt(ad)
                dg = 0.5 / g
                if dp < 0.0:
                    g = -g
            else:
                r = dp * inv_lam
                g, dg = dp * (5.0 - r * r) * lam_scale, (5.0 - 3.0 * r * r) * lam_scale
            flow = (op0 * g if supply else -op0 * g) + cl * (pspt - 2.0 * pa0) - ci * (pa0 - pb0)
            slope = -op0 * dg - leak_slope
            if pa0 > crack:
                flow -= kr * (pa0 - crack)
                slope -= kr
            elif pa0 < pt:
                flow += km * (pt - pa0)
                slope -= km
            new = pa0 + gh * (flow - aa0 * v) / (1.0 - gh * slope)
            if (new > crack) != (pa0 > crack) or (new < pt) != (pa0 < pt):
                new = _newton_chamber(pa0, new, pb0, supply, op0, aa0 * v, gh, consts)
            if new > crack:
                relief |= 1
            pa0 = new
            gh = hb / (vb0 + ab0 * (st0 - x))
            supply = not ex0
            dp = ps - pb0 if supply else pb0 - pt
            ad = dp if dp >= 0.0 else -dp
            if ad >= lam:
                g = sqrt(ad)
                dg = 0.5 / g
                if dp < 0.0:
                    g = -g
            else:
                r = dp * inv_lam
                g, dg = dp * (5.0 - r * r) * lam_scale, (5.0 - 3.0 * r * r) * lam_scale
            flow = (op0 * g if supply else -op0 * g) + cl * (pspt - 2.0 * pb0) - ci * (pb0 - old_a)
            slope = -op0 * dg - leak_slope
            if pb0 > crack:
                flow -= kr * (pb0 - crack)
                slope -= kr
            elif pb0 < pt:
                flow += km * (pt - pb0)
                slope -= km
            new = pb0 + gh * (flow + ab0 * v) / (1.0 - gh * slope)
            if (new > crack) != (pb0 > crack) or (new < pt) != (pb0 < pt):
                new = _newton_chamber(pb0, new, old_a, supply, op0, -ab0 * v, gh, consts)
            if new > crack:
                relief |= 1
            pb0 = new
            # stick: mean rod speed over the step, displacement, then the two chambers
            v = (L1 - o1) * inv_h
            x = L1 - lm1
            old_a = pa1
            gh = hb / (va1 + aa1 * x)
            supply = ex1
            dp = ps - pa1 if supply else pa1 - pt
            ad = dp if dp >= 0.0 else -dp
            if ad >= lam:
                g = sqrt(ad)
                dg = 0.5 / g
                if dp < 0.0:
                    g = -g
            else:
                r = dp * inv_lam
                g, dg = dp * (5.0 - r * r) * lam_scale, (5.0 - 3.0 * r * r) * lam_scale
            flow = (op1 * g if supply else -op1 * g) + cl * (pspt - 2.0 * pa1) - ci * (pa1 - pb1)
            slope = -op1 * dg - leak_slope
            if pa1 > crack:
                flow -= kr * (pa1 - crack)
                slope -= kr
            elif pa1 < pt:
                flow += km * (pt - pa1)
                slope -= km
            new = pa1 + gh * (flow - aa1 * v) / (1.0 - gh * slope)
            if (new > crack) != (pa1 > crack) or (new < pt) != (pa1 < pt):
                new = _newton_chamber(pa1, new, pb1, supply, op1, aa1 * v, gh, consts)
            if new > crack:
                relief |= 2
            pa1 = new
            gh = hb / (vb1 + ab1 * (st1 - x))
            supply = not ex1
            dp = ps - pb1 if supply else pb1 - pt
            ad = dp if dp >= 0.0 else -dp
            if ad >= lam:
                g = sqrt(ad)
                dg = 0.5 / g
                if dp < 0.0:
                    g = -g
            else:
                r = dp * inv_lam
                g, dg = dp * (5.0 - r * r) * lam_scale, (5.0 - 3.0 * r * r) * lam_scale
            flow = (op1 * g if supply else -op1 * g) + cl * (pspt - 2.0 * pb1) - ci * (pb1 - old_a)
            slope = -op1 * dg - leak_slope
            if pb1 > crack:
                flow -= kr * (pb1 - crack)
                slope -= kr
            elif pb1 < pt:
                flow += km * (pt - pb1)
                slope -= km
            new = pb1 + gh * (flow + ab1 * v) / (1.0 - gh * slope)
            if (new > crack) != (pb1 > crack) or (new < pt) != (pb1 < pt):
                new = _newton_chamber(pb1, new, old_a, supply, op1, -ab1 * v, gh, consts)
            if new > crack:
                relief |= 2
            pb1 = new
            # bucket: mean rod speed over the step, displacement, then the two chambers
            v = (L2 - o2) * inv_h
            x = L2 - lm2
            old_a = pa2
            gh = hb / (va2 + aa2 * x)
            supply = ex2
            dp = ps - pa2 if supply else pa2 - pt
            ad = dp if dp >= 0.0 else -dp
            if ad >= lam:
                g = sqrt(ad)
                dg = 0.5 / g
                if dp < 0.0:
                    g = -g
            else:
                r = dp * inv_lam
                g, dg = dp * (5.0 - r * r) * lam_scale, (5.0 - 3.0 * r * r) * lam_scale
            flow = (op2 * g if supply else -op2 * g) + cl * (pspt - 2.0 * pa2) - ci * (pa2 - pb2)
            slope = -op2 * dg - leak_slope
            if pa2 > crack:
                flow -= kr * (pa2 - crack)
                slope -= kr
            elif pa2 < pt:
                flow += km * (pt - pa2)
                slope -= km
            new = pa2 + gh * (flow - aa2 * v) / (1.0 - gh * slope)
            if (new > crack) != (pa2 > crack) or (new < pt) != (pa2 < pt):
                new = _newton_chamber(pa2, new, pb2, supply, op2, aa2 * v, gh, consts)
            if new > crack:
                relief |= 4
            pa2 = new
            gh = hb / (vb2 + ab2 * (st2 - x))
            supply = not ex2
            dp = ps - pb2 if supply else pb2 - pt
            ad = dp if dp >= 0.0 else -dp
            if ad >= lam:
                g = sqrt(ad)
                dg = 0.5 / g
                if dp < 0.0:
                    g = -g
            else:
                r = dp * inv_lam
                g, dg = dp * (5.0 - r * r) * lam_scale, (5.0 - 3.0 * r * r) * lam_scale
            flow = (op2 * g if supply else -op2 * g) + cl * (pspt - 2.0 * pb2) - ci * (pb2 - old_a)
            slope = -op2 * dg - leak_slope
            if pb2 > crack:
                flow -= kr * (pb2 - crack)
                slope -= kr
            elif pb2 < pt:
                flow += km * (pt - pb2)
                slope -= km
            new = pb2 + gh * (flow + ab2 * v) / (1.0 - gh * slope)
            if (new > crack) != (pb2 > crack) or (new < pt) != (pb2 < pt):
                new = _newton_chamber(pb2, new, old_a, supply, op2, -ab2 * v, gh, consts)
            if new > crack:
                relief |= 4
            pb2 = new
            f0, f1, f2 = aa0 * pa0 - ab0 * pb0, aa1 * pa1 - ab1 * pb1, aa2 * pa2 - ab2 * pb2
        # 4. forces at the new state, with the velocity predicted to the step's end
        p0, p1, p2 = w0 + hh * a0, w1 + hh * a1, w2 + hh * a2
        if soil:
            s0, s1, s2 = _soil_torques(plant, q0, q1, q2, p0, p1, p2)
        v0, v1, v2 = d0 * p0, d1 * p1, d2 * p2
        tau[0] = (f0 - fc0 * tanh(v0 * inv_vs) - b0 * v0) * d0 + s0
        tau[1] = (f1 - fc1 * tanh(v1 * inv_vs) - b1 * v1) * d1 + s1
        tau[2] = (f2 - fc2 * tanh(v2 * inv_vs) - b2 * v2) * d2 + s2
        qv[0], qv[1], qv[2] = q0, q1, q2
        wv[0], wv[1], wv[2] = p0, p1, p2
        # 5. forward dynamics, then the second half step of velocity
        a0, a1, a2 = aba(model, data, qv, wv, tau).tolist()
        w0 += hh * a0
        w1 += hh * a1
        w2 += hh * a2
    return ((q0, q1, q2, w0, w1, w2, pa0, pb0, pa1, pb1, pa2, pb2), relief,
            (L0, L1, L2, d0, d1, d2, a0, a1, a2))


def _accelerations(plant: Plant, q, w, forces) -> np.ndarray:
    """Joint accelerations (rad/s^2) under net cylinder ``forces`` (N) plus friction and soil."""
    params = plant.params
    lever = [_lever(t, q[j])[1] for j, t in enumerate(plant.kernel[1])]
    soil = (_soil_torques(plant, *q, *w) if plant.soil_resistance_per_depth > 0
            else (0.0, 0.0, 0.0))
    tau = np.zeros(3)
    for j, c in enumerate(plant.cylinders):
        v = lever[j] * w[j]
        force = forces[j]
        if plant.friction:
            force -= c.coulomb * math.tanh(v / params.friction_smoothing_speed_mps) + c.viscous * v
        tau[j] = force * lever[j] + soil[j]
    return pin.aba(plant.model, plant.model.createData(), np.array(q, dtype=float),
                   np.array(w, dtype=float), tau)


def reference_step(plant: Plant, state: State, command: tuple[float, float, float], h: float,
                   hydraulic: bool = True) -> tuple[State, int]:
    """One plant step as ``advance`` takes it, written with loops and helpers (slow; for tests)."""
    params = plant.params
    consts = circuit_constants(params)
    beta = params.bulk_modulus_pa
    crack, tank = params.port_relief_pressure_pa, params.tank_pressure_pa
    q, w = np.array(state[:3]), np.array(state[3:6])
    pa, pb = list(state[6::2]), list(state[7::2])

    def forces(pa, pb):
        if not hydraulic:
            return list(command)
        return [c.piston_area * a - c.annulus_area * b
                for c, a, b in zip(plant.cylinders, pa, pb)]

    old_lengths = [_lever(t, q[j])[0] for j, t in enumerate(plant.kernel[1])]
    start_acc = _accelerations(plant, q, w, forces(pa, pb))
    half = w + 0.5 * h * start_acc
    q = q + h * half
    relief = 0
    if hydraulic:
        for j, c in enumerate(plant.cylinders):
            length = _lever(plant.kernel[1][j], q[j])[0]
            v, x = (length - old_lengths[j]) / h, length - plant.min_lengths[j]
            opening = c.valve_gain * abs(command[j])
            chambers = ((pa[j], pb[j], command[j] >= 0.0, c.piston_area * v,
                         c.dead_volume_piston + c.piston_area * x),
                        (pb[j], pa[j], command[j] < 0.0, -c.annulus_area * v,
                         c.dead_volume_rod + c.annulus_area * (c.stroke - x)))
            new = []
            for p, other, to_supply, area_flow, volume in chambers:
                gain_h = h * beta / volume
                flow, slope = chamber_flow(p, other, to_supply, opening, consts)
                x_new = p + gain_h * (flow - area_flow) / (1.0 - gain_h * slope)
                if (x_new > crack) != (p > crack) or (x_new < tank) != (p < tank):
                    x_new = _newton_chamber(p, x_new, other, to_supply, opening, area_flow,
                                            gain_h, consts)
                if x_new > crack:
                    relief |= 1 << j
                new.append(x_new)
            pa[j], pb[j] = new
    predicted = half + 0.5 * h * start_acc
    w = half + 0.5 * h * _accelerations(plant, q, predicted, forces(pa, pb))
    return (*q, *w, pa[0], pb[0], pa[1], pb[1], pa[2], pb[2]), relief


def mechanical_energy(plant: Plant, state: State) -> float:
    """Kinetic plus potential energy of the rigid chain (J), potential zero at O1's height."""
    q = np.array(state[:3])
    v = np.array(state[3:6])
    data = plant.model.createData()
    kinetic = pin.computeKineticEnergy(plant.model, data, q, v)
    potential = pin.computePotentialEnergy(plant.model, data, q)
    return float(kinetic + potential)
