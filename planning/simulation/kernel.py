"""The simulation's compiled kernel (numba): the valve and chambers, the supply, the PID, the
chain's dynamics, the plant step and the closed loop's samples. One model of each, called by the
plant's hot loop and by the Python code around it (steady states, feedforward, tuning, tests).

Why one file: numba caches each compiled function on disk keyed on its own source file, so a
compiled caller in one file would keep a stale copy of a compiled callee from another file after
that file changed. Everything compiled lives here; the modules that own the physics
(``hydraulics``, ``controller``, ``chain``, ``plant``, ``feedforward``, ``closed_loop``) document
it and re-export what they own.

Why numba: a step of the plant is ~100 float operations per cylinder; written in Python it ran
at 80-105x real time, and every call from Python into Pinocchio costs about 1.2 us, as much as
the whole step. Compiled, with the chain's forward dynamics computed here from the Pinocchio
model's numbers (``chain.py``), a simulation runs at thousands of times real time.

Conventions: SI units, pressures gauge (Pa), flows m^3/s positive into a chamber. The
plant's state is a float array (``plant.STATE_SIZE``): q0..q2 (rad), w0..w2 (rad/s), pA, pB of
boom, stick, bucket (Pa), the supply pressure (Pa). The constants come as the tuples and arrays
``plant.Plant.kernel`` builds.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from planning.simulation.soil import SMOOTHING_SPEED

IMPULSE_CAP = 0.01
"""The largest impulse correction of a force target, as a share of the cylinder's force at the
supply pressure (A_A p_S): a plan's step of acceleration inside an interval leaves an impulse
the model cannot deliver within it; corrected in one interval it opened the valve fully for a
sample (TOPP-RA's 450 kg dig at the pump's flow), so it is recovered over a few."""

IMPULSE_GAIN = 1.0
"""The valve feedforward's correction of its force targets by the impulse its zero-order hold
left over (``feedforward_steps``). Between two samples the force under a held spool does not
follow the plan's (the rod's speed changes the compression within the interval), so matching
the force at each interval's end alone leaves a bias in the impulse, which the rods integrate:
0.13 / 0.06 mm of the tooth on ``paper-digging`` on feedforward alone, the same for any plan.
With the target less ``IMPULSE_GAIN`` times the impulse so far over the plan's, per ``Ts``, the
impulse's error e follows ``e_{k+1} = (1 - g/2) e_k - (g/2) e_{k-1} + bias_k``, settling at
``bias / g``: with g = 1 its roots have modulus 0.71 (stable, damped within a few samples)."""


@njit(cache=True)
def orifice(dp, laminar):
    """(g, dg/d dp) of the rounded orifice law: ``sign(dp) sqrt(|dp|)`` above ``laminar`` (Pa),
    ``dp (5 - (dp / laminar)^2) / (4 sqrt(laminar))`` below (same value and slope at the join)."""
    a = abs(dp)
    if a >= laminar:
        root = math.sqrt(a)
        return (root if dp >= 0 else -root), 0.5 / root
    r = dp / laminar
    scale = 0.25 / math.sqrt(laminar)
    return dp * (5.0 - r * r) * scale, (5.0 - 3.0 * r * r) * scale


@njit(cache=True)
def chamber_flow(p, other, to_supply, opening, constants):
    """Net flow into one chamber (m^3/s) at pressure ``p`` (Pa), and its slope dQ/dp: the valve.

    ``other``: the other chamber's pressure (seal leak from this one to it); ``to_supply``:
    whether the open valve edge connects this chamber to supply (else to tank); ``opening``:
    ``K_v |u|``; ``constants``: ``circuit_constants`` (its first, the supply pressure). Sums the
    open edge, both edges' laminar leakage, the seal leak, the port relief and the make-up valve.
    Compiled: the plant's step, the feedforward and the steady states all call this one.
    """
    ps, pt, lam, cl, ci, crack, kr, km, _beta = constants
    g, dg = orifice(ps - p if to_supply else p - pt, lam)
    q = (opening * g if to_supply else -opening * g) + cl * (ps + pt - 2.0 * p) - ci * (p - other)
    dq = -opening * dg - 2.0 * cl - ci
    if p > crack:
        q -= kr * (p - crack)
        dq -= kr
    elif p < pt:
        q += km * (pt - p)
        dq -= km
    return q, dq


@njit(cache=True)
def chamber_step(p, other, to_supply, opening, area_flow, gain_h, constants):
    """One step of a chamber's pressure (Pa): ``dp/dt = beta / V (Q(p) - area_flow)`` with
    ``gain_h = h beta / V`` (Pa s/m^3) and ``area_flow`` the rod's displacement flow out of it
    (m^3/s). Linearly implicit Euler, ``p + gain_h (Q - area_flow) / (1 - gain_h dQ/dp)``; where
    that step crosses a relief's or make-up valve's opening point, Newton on the fully implicit
    equation from it (the valve's flow is not smooth there)."""
    crack, pt = constants[5], constants[1]
    flow, slope = chamber_flow(p, other, to_supply, opening, constants)
    new = p + gain_h * (flow - area_flow) / (1.0 - gain_h * slope)
    if (new > crack) != (p > crack) or (new < pt) != (p < pt):
        x = new
        for _ in range(8):
            q, dq = chamber_flow(x, other, to_supply, opening, constants)
            residual = x - p - gain_h * (q - area_flow)
            x -= residual / (1.0 - gain_h * dq)
            if abs(residual) < 1e-3:
                break
        new = x
    return new


@njit(cache=True)
def supply_flows(ps, state, command, cylinders, circuit, pump):
    """(valves' draw, main relief flow, d(draw + relief)/dp_S) at supply pressure ``ps``."""
    lam, cl = circuit[2], circuit[3]
    draw, slope = 0.0, 0.0
    for j in range(3):
        pa, pb = state[6 + 2 * j], state[7 + 2 * j]
        inlet = pa if command[j] >= 0.0 else pb
        g, dg = orifice(ps - inlet, lam)
        opening = cylinders[j, 7] * abs(command[j])
        draw += opening * g + cl * (2.0 * ps - pa - pb)
        slope += opening * dg + 2.0 * cl
    relief = 0.0
    if ps > pump[2]:
        relief = pump[3] * (ps - pump[2])
        slope += pump[3]
    return draw, relief, slope


@njit(cache=True)
def supply_step(state, command, h, cylinders, circuit, pump, totals):
    """The pump's supply pressure after one step ``h`` (s): ``dp_S/dt = beta / V_S (Q_pump -
    Q_valves - Q_relief)`` at the chambers' pressures of ``state``, linearly implicit, Newton
    where the main relief opens or closes. Adds the step's pump delivery, relief flow and valve
    draw (m^3, at the new pressure) to ``totals``."""
    ps = state[12]
    gain = h * pump[1]
    draw, relief, slope = supply_flows(ps, state, command, cylinders, circuit, pump)
    new = ps + gain * (pump[0] - draw - relief) / (1.0 + gain * slope)
    if (new > pump[2]) != (ps > pump[2]):
        for _ in range(8):
            draw, relief, slope = supply_flows(new, state, command, cylinders, circuit, pump)
            residual = new - ps - gain * (pump[0] - draw - relief)
            new -= residual / (1.0 + gain * slope)
            if abs(residual) < 1e-3:
                break
    draw, relief, _slope = supply_flows(new, state, command, cylinders, circuit, pump)
    totals[0] += pump[0] * h
    totals[1] += relief * h
    totals[2] += draw * h
    return new


@njit(cache=True)
def model_interval(pa, pb, command, x, first, substeps, h, cylinder, constants, out):
    """The controller's chamber model over one hold interval: ``substeps`` steps of ``h`` (s) of
    the plant's own ``chamber_step`` (both chambers from the step's start pressures, as the
    plant steps them) under the held spool ``command``, the rod at the planned displacements
    ``x[first:first + substeps + 1]`` (m); the pressures after each step into ``out[1:]``
    ((substeps + 1, 2), Pa). Returns the force ``A_A p_A - A_B p_B`` at its end (N) and its
    impulse over it (N s; the trapezoid on the steps' ends, as the plant's velocity Verlet
    applies it)."""
    aa, ab, stroke, va0, vb0, kv = cylinder
    opening, gain = kv * abs(command), h * constants[8]
    force, impulse = aa * pa - ab * pb, 0.0
    for i in range(substeps):
        x1 = x[first + i + 1]
        v = (x1 - x[first + i]) / h
        new_a = chamber_step(pa, pb, command >= 0.0, opening, aa * v, gain / (va0 + aa * x1),
                             constants)
        new_b = chamber_step(pb, pa, command < 0.0, opening, -ab * v,
                             gain / (vb0 + ab * (stroke - x1)), constants)
        pa, pb = new_a, new_b
        out[i + 1, 0], out[i + 1, 1] = pa, pb
        end = aa * pa - ab * pb
        impulse += 0.5 * h * (force + end)
        force = end
    return force, impulse


@njit(cache=True)
def feedforward_steps(x, f, impulse, substeps, h, pa, pb, cylinder, constants, impulse_gain):
    """``valve_feedforward`` on arrays: ``x`` (K substeps + 1) the planned rod displacements at
    the model's steps (m), ``f`` (K + 1) the planned forces at the interval ends (N), ``impulse``
    (K) the plan's impulse over each interval (N s), ``cylinder`` (A_A, A_B, stroke, V0_A, V0_B,
    K_v), ``constants`` ``circuit_constants``. Returns the commands (K,) and the model's
    pressures (K substeps + 1, 2) at its steps.

    Per interval the delivered force at its end rises with the signed command u (opening A to
    supply and B to tank for u > 0, the reverse below: more flow into A, less into B, either
    way): u is the root of that monotonic residual in [-1, 1] (clipped where even a fully open
    valve misses), by secant steps from the last interval's command and slope, kept within a
    bracket of the root (the Illinois rule once it is bracketed), to 1e-6 N. The target is the
    planned force at the interval's end less ``impulse_gain`` (``IMPULSE_GAIN``) times the
    model's impulse so far over the plan's, per ``Ts``."""
    count = f.size - 1
    ts = h * substeps
    u_out = np.empty(count)
    p_out = np.empty((x.size, 2))
    p_out[0, 0], p_out[0, 1] = pa, pb
    trial = np.empty((substeps + 1, 2))
    last, slope, excess = 0.0, 0.0, 0.0
    for k in range(count):
        first = k * substeps
        trial[0, 0], trial[0, 1] = p_out[first, 0], p_out[first, 1]
        correction = impulse_gain * excess / ts
        cap = IMPULSE_CAP * cylinder[0] * constants[0]
        need = f[k + 1] - min(max(correction, -cap), cap)
        low, high, g_low, g_high = -1.0, 1.0, -math.inf, math.inf
        u, side = last, 0
        force, delivered = model_interval(trial[0, 0], trial[0, 1], u, x, first, substeps, h,
                                        cylinder, constants, trial)
        g = force - need
        for _ in range(60):
            if abs(g) <= 1e-6:
                break
            if g < 0.0:
                low, g_low = u, g
            else:
                high, g_high = u, g
            if math.isfinite(g_low) and math.isfinite(g_high):        # bracketed
                if high - low <= 1e-15:
                    break
                new = low - g_low * (high - low) / (g_high - g_low)
            else:             # not yet: a secant step on the last slope, past the clip at most
                if not slope > 0.0:
                    slope = 1e6
                new = u - g / slope
                if new <= low:
                    new = low if g_low == -math.inf else 0.5 * (u + low)
                elif new >= high:
                    new = high if g_high == math.inf else 0.5 * (u + high)
            if (g < 0.0 and u == 1.0) or (g > 0.0 and u == -1.0):
                break         # fully open is not enough: clipped
            old_u, old_g = u, g
            u = new
            force, delivered = model_interval(trial[0, 0], trial[0, 1], u, x, first, substeps,
                                              h, cylinder, constants, trial)
            g = force - need
            if u != old_u and (g - old_g) / (u - old_u) > 0.0:
                slope = (g - old_g) / (u - old_u)
            # the Illinois rule: a side kept twice in a row has its residual halved
            if math.isfinite(g_low) and math.isfinite(g_high):
                if g < 0.0:
                    if side == -1:
                        g_high *= 0.5
                    side = -1
                else:
                    if side == 1:
                        g_low *= 0.5
                    side = 1
        last = u
        u_out[k] = u
        p_out[first + 1:first + substeps + 1] = trial[1:]
        excess += delivered - impulse[k]
    return u_out, p_out


@njit(cache=True)
def pid_update(kp, ki, kd, n, ts, integral, derivative, last_error, error, push_blocked,
               integral_limit, first):
    """One sample of (22) for one cylinder: (velocity correction c_k (m/s), next integrator,
    next filtered derivative); the next sample's last error is ``error``.

    ``integral``, ``derivative`` (m/s) and ``last_error`` (m) are the controller's memory.
    ``push_blocked`` is +1 (-1) when the last command was saturated at +1 (-1), else 0: an
    integrator step of that sign is skipped (conditional anti-windup); the integrator is clamped
    to +-``integral_limit`` (m/s). ``first`` seeds the last error with this one (no derivative
    kick at start). Compiled: the closed loop calls it every sample.
    """
    last = error if first else last_error
    step = ki * ts * last
    if not (push_blocked != 0.0 and step * push_blocked > 0.0):
        integral = min(max(integral + step, -integral_limit), integral_limit)
    derivative = (1.0 - n * ts) * derivative + kd * (error - last)
    return kp * error + integral + derivative, integral, derivative


@njit(cache=True)
def spool_command(speed, extend_slope, retract_slope):
    """(u in [-1, 1], saturation sign +1/-1/0) for a commanded rod ``speed`` (m/s, the valve
    feedforward as a velocity plus the correction) through the slopes ``s_+``, ``s_-`` (s/m) of
    the steady valve inverse (``reference.py``); an infinite slope (no supply margin that way)
    saturates."""
    if speed > 0.0:
        u = speed * extend_slope
    elif speed < 0.0:
        u = speed * retract_slope
    else:
        u = 0.0
    if u > 1.0:
        return 1.0, 1.0
    if u < -1.0:
        return -1.0, -1.0
    return u, 0.0


@njit(cache=True)
def load_compensated_slopes(extend_slope, retract_slope, excess, capacity_slope):
    """The slopes ``s_+``, ``s_-`` (s/m) of the steady valve inverse, taken at the planned force,
    moved to a force ``excess`` (N) higher: the open valve's squared speed is linear in the force
    (``hydraulics.open_valve_speed_squared``, ``capacity_slope`` = K_v^2 / (A_A^3 + A_B^3), m^2 /
    (s^2 N)), falling with it extending and rising retracting; infinite where the supply no
    longer moves the rod that way."""
    out = np.empty(2)
    for i, (slope, sign) in enumerate(((extend_slope, -1.0), (retract_slope, 1.0))):
        if not np.isfinite(slope):
            out[i] = slope
            continue
        capacity = 1.0 / (slope * slope) + sign * capacity_slope * excess
        out[i] = 1.0 / np.sqrt(capacity) if capacity > 0.0 else np.inf
    return out[0], out[1]


@njit(cache=True)
def mass_and_bias(chain, q0, q1, q2, w0, w1, w2):
    """The chain's mass matrix (upper triangle m00, m01, m02, m11, m12, m22; kg m^2) and bias
    torques ``b = C(q, qd) qd + g(q)`` (N m) at angles ``q`` (rad) and rates ``w`` (rad/s), for
    ``chain = chain.chain_parameters(model)`` (``chain.py`` gives the formulas)."""
    # absolute angles, their cosines and sines
    p0 = q0
    p1 = p0 + q1
    p2 = p1 + q2
    c0, s0 = math.cos(p0), math.sin(p0)
    c1, s1 = math.cos(p1), math.sin(p1)
    c2, s2 = math.cos(p2), math.sin(p2)
    # joint origins (o0 from the base placement, then each on its parent) and centres of mass
    o0x, o0y = chain[0, 0], chain[0, 1]
    o1x = o0x + c0 * chain[1, 0] - s0 * chain[1, 1]
    o1y = o0y + s0 * chain[1, 0] + c0 * chain[1, 1]
    o2x = o1x + c1 * chain[2, 0] - s1 * chain[2, 1]
    o2y = o1y + s1 * chain[2, 0] + c1 * chain[2, 1]
    r0x, r0y = c0 * chain[0, 3] - s0 * chain[0, 4], s0 * chain[0, 3] + c0 * chain[0, 4]
    r1x, r1y = c1 * chain[1, 3] - s1 * chain[1, 4], s1 * chain[1, 3] + c1 * chain[1, 4]
    r2x, r2y = c2 * chain[2, 3] - s2 * chain[2, 4], s2 * chain[2, 3] + c2 * chain[2, 4]
    g1x, g1y = o1x + r1x, o1y + r1y
    g2x, g2y = o2x + r2x, o2y + r2y
    m0, m1, m2 = chain[0, 2], chain[1, 2], chain[2, 2]
    i0, i1, i2 = chain[0, 5], chain[1, 5], chain[2, 5]
    # mass matrix: body i contributes m_i (g_i - o_j).(g_i - o_k) + I_i for j, k <= i
    a0x, a0y = g2x - o0x, g2y - o0y          # bucket centre from each joint
    a1x, a1y = g2x - o1x, g2y - o1y
    b0x, b0y = g1x - o0x, g1y - o0y          # stick centre from boom and stick joints
    m22 = m2 * (r2x * r2x + r2y * r2y) + i2
    m12 = m2 * (a1x * r2x + a1y * r2y) + i2
    m02 = m2 * (a0x * r2x + a0y * r2y) + i2
    m11 = m2 * (a1x * a1x + a1y * a1y) + i2 + m1 * (r1x * r1x + r1y * r1y) + i1
    m01 = (m2 * (a0x * a1x + a0y * a1y) + i2
           + m1 * (b0x * r1x + b0y * r1y) + i1)
    m00 = (m2 * (a0x * a0x + a0y * a0y) + i2 + m1 * (b0x * b0x + b0y * b0y) + i1
           + m0 * (r0x * r0x + r0y * r0y) + i0)
    # bias by Newton-Euler at zero joint acceleration, gravity as the base accelerating up
    e0, e1, e2 = w0, w0 + w1, w0 + w1 + w2              # body angular rates
    ax, ay = 0.0, chain[3, 0]                           # acceleration of o0
    f0x, f0y = ax - e0 * e0 * r0x, ay - e0 * e0 * r0y   # of the boom's centre
    ax, ay = ax - e0 * e0 * (o1x - o0x), ay - e0 * e0 * (o1y - o0y)
    f1x, f1y = ax - e1 * e1 * r1x, ay - e1 * e1 * r1y
    ax, ay = ax - e1 * e1 * (o2x - o1x), ay - e1 * e1 * (o2y - o1y)
    f2x, f2y = ax - e2 * e2 * r2x, ay - e2 * e2 * r2y
    # inwards: force on each body's subtree, moment about its joint (planar cross products)
    fx, fy = m2 * f2x, m2 * f2y
    n2 = r2x * fy - r2y * fx
    b2 = n2
    fx1, fy1 = m1 * f1x, m1 * f1y
    n1 = r1x * fy1 - r1y * fx1 + n2 + ((o2x - o1x) * fy - (o2y - o1y) * fx)
    fx, fy = fx + fx1, fy + fy1
    b1 = n1
    fx0, fy0 = m0 * f0x, m0 * f0y
    b0 = r0x * fy0 - r0y * fx0 + n1 + ((o1x - o0x) * fy - (o1y - o0y) * fx)
    return m00, m01, m02, m11, m12, m22, b0, b1, b2


@njit(cache=True)
def forward_dynamics(chain, q0, q1, q2, w0, w1, w2, t0, t1, t2):
    """Joint accelerations (rad/s^2) at angles ``q`` (rad), rates ``w`` (rad/s) and joint torques
    ``t`` (N m): what ``pinocchio.aba`` returns. ``M^-1 (tau - b)`` by the cofactors of M."""
    m00, m01, m02, m11, m12, m22, b0, b1, b2 = mass_and_bias(chain, q0, q1, q2, w0, w1, w2)
    y0, y1, y2 = t0 - b0, t1 - b1, t2 - b2
    k00 = m11 * m22 - m12 * m12
    k01 = m02 * m12 - m01 * m22
    k02 = m01 * m12 - m02 * m11
    k11 = m00 * m22 - m02 * m02
    k12 = m01 * m02 - m00 * m12
    k22 = m00 * m11 - m01 * m01
    inv = 1.0 / (m00 * k00 + m01 * k01 + m02 * k02)
    return ((k00 * y0 + k01 * y1 + k02 * y2) * inv, (k01 * y0 + k11 * y1 + k12 * y2) * inv,
            (k02 * y0 + k12 * y1 + k22 * y2) * inv)


@njit(cache=True)
def table_lever(tables, heads, j, theta):
    """(L m, dL/dtheta m/rad) of joint ``j`` at ``theta`` (rad) from the linkage table."""
    i = int((theta - heads[j, 0]) * heads[j, 1])
    last = tables.shape[1] - 1
    i = 0 if i < 0 else (last if i > last else i)
    s = theta - (heads[j, 0] + i * heads[j, 2])
    c = tables[j, i]
    return (c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5])))),
            c[6] + s * (c[7] + s * (c[8] + s * (c[9] + s * c[10]))))


@njit(cache=True)
def table_levers(tables, heads, q):
    """(lengths (M, 3) m, levers (M, 3) m/rad) of ``table_lever`` at (M, 3) angles (rad)."""
    length, lever = np.empty(q.shape), np.empty(q.shape)
    for i in range(q.shape[0]):
        for j in range(3):
            length[i, j], lever[i, j] = table_lever(tables, heads, j, q[i, j])
    return length, lever


@njit(cache=True)
def tooth_torques(soil, q0, q1, q2, w0, w1, w2):
    """Joint torques (N m) of the digging force on the tooth (``soil.tooth_force``), ``J^T F``
    with the planar Jacobian (column i: the tip's offset from joint i turned by +90 degrees)."""
    resistance, ratio, ground_y, l1, l2, l3 = soil
    a3 = q0 + q1
    a4 = a3 + q2
    o2x, o2y = l1 * math.cos(q0), l1 * math.sin(q0)
    o3x, o3y = o2x + l2 * math.cos(a3), o2y + l2 * math.sin(a3)
    tx, ty = o3x + l3 * math.cos(a4), o3y + l3 * math.sin(a4)
    depth = ground_y - ty
    if depth <= 0.0:
        return 0.0, 0.0, 0.0
    vx = -(w0 * ty + w1 * (ty - o2y) + w2 * (ty - o3y))
    vy = w0 * tx + w1 * (tx - o2x) + w2 * (tx - o3x)
    scale = resistance * depth / math.sqrt(vx * vx + vy * vy + SMOOTHING_SPEED * SMOOTHING_SPEED)
    nx, ny = -vy, vx
    if ny < 0.0:
        nx, ny = -nx, -ny
    fx, fy = scale * (-vx + ratio * nx), scale * (-vy + ratio * ny)
    return (-fx * ty + fy * tx, -fx * (ty - o2y) + fy * (tx - o2x),
            -fx * (ty - o3y) + fy * (tx - o3x))


@njit(cache=True)
def joint_accelerations(state, forces, cache, chain, cylinders, inv_vs, soil, w0, w1, w2):
    """Joint accelerations (rad/s^2) at the state's angles, rates ``w``, net cylinder ``forces``
    (N) less friction, plus soil; the levers from ``cache``."""
    s0 = s1 = s2 = 0.0
    if soil[0] > 0.0:
        s0, s1, s2 = tooth_torques(soil, state[0], state[1], state[2], w0, w1, w2)
    tau = (s0, s1, s2)
    torque = [0.0, 0.0, 0.0]
    rates = (w0, w1, w2)
    for j in range(3):
        lever = cache[3 + j]
        v = lever * rates[j]
        friction = cylinders[j, 5] * math.tanh(v * inv_vs) + cylinders[j, 6] * v
        torque[j] = (forces[j] - friction) * lever + tau[j]
    return forward_dynamics(chain, state[0], state[1], state[2], w0, w1, w2,
                            torque[0], torque[1], torque[2])


@njit(cache=True)
def plant_steps(state, command, steps, h, hydraulic, cache, totals, chain, tables, heads,
                cylinders, circuit, inv_vs, min_lengths, soil, pump):
    """``steps`` plant steps of ``h`` (s) under a held command (spool commands u in [-1, 1], or
    cylinder forces (N) for the ideal force actuator), updating ``state``, ``cache`` and
    ``totals`` in place. Returns the bit mask of cylinders whose port reliefs opened. The
    accelerations of a hydraulic plant depend only on the state, so the cache carries them over
    a change of command; a force actuator's are recomputed."""
    hh, inv_h = 0.5 * h, 1.0 / h
    relief = 0
    forces = np.empty(3)
    if cache[9] == 0.0:
        for j in range(3):
            cache[j], cache[3 + j] = table_lever(tables, heads, j, state[j])
    if cache[9] == 0.0 or not hydraulic:
        for j in range(3):
            forces[j] = (cylinders[j, 0] * state[6 + 2 * j] - cylinders[j, 1] * state[7 + 2 * j]
                         if hydraulic else command[j])
        cache[6], cache[7], cache[8] = joint_accelerations(state, forces, cache, chain, cylinders,
                                                      inv_vs, soil, state[3], state[4], state[5])
        cache[9] = 1.0
    for _ in range(steps):
        # 1. half a step of velocity, a full step of angle
        for j in range(3):
            state[3 + j] += hh * cache[6 + j]
            state[j] += h * state[3 + j]
        # 2.-3. lengths, levers and, for the valves, the supply and chamber pressures
        for j in range(3):
            old = cache[j]
            cache[j], cache[3 + j] = table_lever(tables, heads, j, state[j])
            if not hydraulic:
                forces[j] = command[j]
                continue
            if j == 0 and pump[0] > 0.0:
                state[12] = supply_step(state, command, h, cylinders, circuit, pump, totals)
            c = (state[12],) + circuit[1:]
            v = (cache[j] - old) * inv_h
            x = cache[j] - min_lengths[j]
            aa, ab, opening = cylinders[j, 0], cylinders[j, 1], cylinders[j, 7] * abs(command[j])
            pa, pb = state[6 + 2 * j], state[7 + 2 * j]
            new_a = chamber_step(pa, pb, command[j] >= 0.0, opening, aa * v,
                                 h * circuit[8] / (cylinders[j, 3] + aa * x), c)
            new_b = chamber_step(pb, pa, command[j] < 0.0, opening, -ab * v,
                                 h * circuit[8] / (cylinders[j, 4] + ab * (cylinders[j, 2] - x)),
                                 c)
            if new_a > circuit[5] or new_b > circuit[5]:
                relief |= 1 << j
            state[6 + 2 * j], state[7 + 2 * j] = new_a, new_b
            forces[j] = aa * new_a - ab * new_b
        # 4. forces at the new state, the rate predicted to the step's end; dynamics; half step
        p0, p1, p2 = (state[3] + hh * cache[6], state[4] + hh * cache[7],
                      state[5] + hh * cache[8])
        cache[6], cache[7], cache[8] = joint_accelerations(state, forces, cache, chain, cylinders,
                                                      inv_vs, soil, p0, p1, p2)
        for j in range(3):
            state[3 + j] += hh * cache[6 + j]
    return relief


@njit(cache=True)
def run_samples(first, last, state, cache, totals, memory, pid, gains, ts, limits, hydraulic,
                reference, bandwidth, substeps, h, low, high, states, rod_speeds, commands,
                saturated, *plant):
    """Samples ``first`` to ``last`` (exclusive) of the closed loop: at each, the controller's
    command from the sampled rods (``pid_update`` then ``spool_command``, or the force loop),
    recorded with the state, then ``plant_steps`` to the next sample. Returns (next sample,
    relief mask, diverged?). With load compensation (the reference's ``compensation`` > 0, the
    filter's step share) the valve inverse's slopes are moved by the measured force's excess over
    the planned one, both through the same first-order filter (memory rows 4 and 5)."""
    (desired, desired_velocity, hold_force, hold_mass, valve_velocity, slopes, nominal,
     compensation) = reference
    count = states.shape[0]
    command = np.zeros(3)
    relief = 0
    if cache[9] == 0.0:
        for j in range(3):
            cache[j], cache[3 + j] = table_lever(plant[1], plant[2], j, state[j])
    speeds, corrections = np.zeros(3), np.zeros(3)
    for k in range(first, last):
        for j in range(3):
            rod, speed = cache[j] - plant[6][j], cache[3 + j] * state[3 + j]
            speeds[j] = speed
            correction = 0.0
            if pid:
                correction, memory[0, j], memory[1, j] = pid_update(
                    gains[0, j], gains[1, j], gains[2, j], gains[3, j], ts, memory[0, j],
                    memory[1, j], memory[2, j], desired[k, j] - rod, memory[3, j], limits[j],
                    k == 0)
                memory[2, j] = desired[k, j] - rod
            if hydraulic:
                extend_slope, retract_slope = slopes[k, j, 0], slopes[k, j, 1]
                if compensation[0] > 0.0:
                    measured = nominal[j, 0] * state[6 + 2 * j] - nominal[j, 1] * state[7 + 2 * j]
                    planned = hold_force[max(k - 1, 0), j]
                    if k == 0:
                        memory[4, j], memory[5, j] = measured, planned
                    memory[4, j] += compensation[0] * (measured - memory[4, j])
                    memory[5, j] += compensation[0] * (planned - memory[5, j])
                    extend_slope, retract_slope = load_compensated_slopes(
                        extend_slope, retract_slope, memory[4, j] - memory[5, j], nominal[j, 2])
                command[j], memory[3, j] = spool_command(valve_velocity[k, j] + correction,
                                                         extend_slope, retract_slope)
                saturated[k, j] = memory[3, j] != 0.0
            corrections[j] = correction
            rod_speeds[k, j] = speed
        if not hydraulic:       # the velocity loop through the rod-space inertia matrix
            for j in range(3):
                command[j] = hold_force[k, j]
                for i in range(3):
                    command[j] += hold_mass[k, j, i] * bandwidth * (
                        desired_velocity[k, i] + corrections[i] - speeds[i])
        for j in range(3):
            commands[k, j] = command[j]
        states[k] = state
        if k == count - 1:
            return k + 1, relief, False
        relief |= plant_steps(state, command, substeps, h, hydraulic, cache, totals, *plant)
        for j in range(3):
            if not (low[j] <= state[j] <= high[j]):
                return k + 1, relief, True
    return last, relief, False
