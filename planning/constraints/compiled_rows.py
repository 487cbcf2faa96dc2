"""The dynamic limits' rows, compiled (numba), element by element: the force bounds
(``cylinder_force``), the cylinder force rows, the outlet chamber's speed w(L) (documented by
``hydraulics.outlet_limited_speed``), its tangent and rows (``outlet_pressure``), the valve
capacity's rows (``valve_capacity``), every row's stretch need (``base.stretch_needs``), and
``dynamic_needs``: the largest need of every dynamic row at each point without building the
rows (the dense check's question). Those modules document the rows and call these; a plan takes
them at a few hundred grid points and a few thousand dense points per solve, where numpy's
temporaries (a hundred small array operations, and arrays of rows that the dense check only
reduces) cost more than a millisecond a call, as much as the rest of a solve.

One definition of each row: the array kernels and ``dynamic_needs`` call the same inline
functions (``_bounds``, ``_force``, ``_outlet``, ``_valve``). The same IEEE arithmetic as the
numpy expressions they replaced, to the bit (numba keeps it: no fused multiply-add). In one
file for numba's cache (keyed on the source file: a compiled caller in another file would keep
a stale copy of these); compiled when imported (explicit signatures), so that no request pays.

The argument groups, (3,) per rod unless said: ``bound_terms`` (viscous N s/m, coulomb N,
where the viscous bound touches the friction extending and retracting, m/s, and the Coulomb
term's smoothing speed, m/s: (5, 3));
``force_limits`` (2, 3): the largest force extending and retracting (N); ``outlet`` (8, 3):
L_zero and the load where w is the rod speed limit, extending and retracting (N), the rod speed
limits extending and retracting (m/s), piston and annulus areas (m^2), and ``outlet_scalars``
(7,): the planned outlet pressure, supply, tank (Pa), valve-edge and seal leakage (m^3/(s Pa)),
the tangent's slope step (N), and 1 where the tangent is taken at the reachable speed's load
(``outlet_tables``: -w (m/s) and L (N), (2, 2, 3, K): extending first, rising -w), 0 at the
rod speed limit's; ``valve`` (6, 3): the open valve's squared speed at zero force and its slope
extending, the same retracting, the inlet speeds squared extending and retracting, and
``valve_margin2``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_A = "float64[:, :]"
_V = "float64[:]"
_GROUPS = "float64[:, :], float64[:, :], float64[:, :], float64[:], float64[:, :, :, :], " \
          "float64[:, :], float64"
"""bound_terms, force_limits, outlet, outlet_scalars, outlet_tables, valve, valve_margin2."""

# rows of ``outlet``
_ZERO, _FAST, _VMAX, _AREA = 0, 2, 4, 6
# entries of ``outlet_scalars``
_PRESSURE, _SUPPLY, _TANK, _VALVE_LEAK, _SEAL_LEAK, _STEP, _REACHABLE = range(7)
OWN_BISECTIONS = 30
"""Bisection steps of the nearest outlet tangent that allows rest (``_outlet``, own speeds)."""
OWN_FLOOR = 0.1
"""The least own rod speed a friction tangent is taken at, of the default tangent's speed (a
rod at rest at a plan's ends, or reversing: the tangent's x term grows as 1 / speed)."""


@njit("float64(float64, float64, float64, float64, boolean, float64, float64, float64, "
      "float64)", cache=True, error_model="numpy")
def outlet_speed(piston_area, annulus_area, force, pressure, extending, supply, tank,
                 valve_leakage, seal_leakage):
    """The steady rod speed (m/s) above which the outlet chamber passes ``pressure`` (Pa gauge)
    against ``force`` (N, + extending): inf where it never does, 0 where it does at rest
    (``hydraulics.outlet_limited_speed`` derives it): the two flow balances at ``p_O =
    pressure`` solved for (opening, speed) in closed form; the orifices' area split where no
    positive pair solves them."""
    outlet, inlet = (annulus_area, piston_area) if extending else (piston_area, annulus_area)
    against = -force if extending else force          # the load against the motion, N
    p_in = (pressure * outlet - against) / inlet
    if p_in >= supply:      # the inlet cannot take more: the outlet stays below at any speed
        return np.inf
    if p_in <= tank:        # the make-up valves feed the inlet: the outlet is above at rest
        return 0.0
    root_in = math.sqrt(supply - p_in)
    ratio = math.sqrt(pressure - tank) / root_in
    leak_out = -valve_leakage * (supply + tank - 2.0 * pressure) + seal_leakage * (pressure
                                                                                   - p_in)
    leak_in = valve_leakage * (supply + tank - 2.0 * p_in) + seal_leakage * (pressure - p_in)
    speed = (leak_in * ratio - leak_out) / (inlet * ratio - outlet)
    opening = (inlet * speed - leak_in) / root_in
    if speed > 0.0 and opening > 0.0:
        return speed
    split = tank + outlet * outlet * (inlet * supply - outlet * tank + against) / (
        outlet * outlet * outlet + inlet * inlet * inlet)
    return np.inf if split < pressure else 0.0


@njit("float64[:](float64[:], float64[:], float64[:], float64, boolean[:], float64, float64, "
      "float64, float64)", cache=True, error_model="numpy")
def outlet_speeds(piston_area, annulus_area, force, pressure, extending, supply, tank,
                  valve_leakage, seal_leakage):
    """``outlet_speed`` of each element of equally long 1-D arrays."""
    out = np.empty(force.size)
    for k in range(force.size):
        out[k] = outlet_speed(piston_area[k], annulus_area[k], force[k], pressure, extending[k],
                              supply, tank, valve_leakage, seal_leakage)
    return out


@njit(inline="always", error_model="numpy")
def _interp(x, xp, fp):
    """``np.interp(x, xp, fp)`` for a scalar ``x`` by numpy's own steps (``arr_interp``: the
    last ``xp[j] <= x``, the values at the ends outside), without numba's per-call checks."""
    n = xp.size
    if x > xp[n - 1]:
        return fp[n - 1]
    if x < xp[0]:
        return fp[0]
    low, high = 0, n
    while low < high:
        middle = (low + high) >> 1
        if x >= xp[middle]:
            low = middle + 1
        else:
            high = middle
    j = low - 1
    if j == n - 1 or xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    value = slope * (x - xp[j]) + fp[j]
    if np.isnan(value):
        value = slope * (x - xp[j + 1]) + fp[j + 1]
        if np.isnan(value) and fp[j] == fp[j + 1]:
            value = fp[j]
    return value


@njit(inline="always", error_model="numpy")
def _own(own, i, j):
    """The own rod speed (m/s) of rod j at point i, or -1 where none is given (``own`` (0, 3))."""
    return own[i, j] if own.shape[0] else -1.0


@njit(inline="always", error_model="numpy")
def _bounds(v, quadratic, static, soil, j, bound_terms, own_speed, credit=False):
    """(upper x term, upper constant, lower x term, lower constant) of the required force's
    linear bounds (``cylinder_force``; both bounds' u term is the inertia) for rod j at rate
    ``v`` = c1 (m per unit s); the viscous bound touches the friction at ``own_speed`` (m/s, at
    least ``OWN_FLOOR`` of ``bound_terms``' speed) where it is >= 0, else at ``bound_terms``'
    speed. ``credit`` (with an own speed): the bound that friction eases counts it too, at its
    value at the own speed (exact there, more than it is at a slower speed): not a bound but a
    model, for a search whose answer the exact limits then judge."""
    viscous, coulomb = bound_terms[0, j], bound_terms[1, j]
    up_b = up_c = down_b = down_c = 0.0
    if v != 0.0:
        way = 2 if v > 0.0 else 3
        speed = bound_terms[way, j]
        if own_speed >= 0.0:
            speed = max(own_speed, OWN_FLOOR * speed)
        fb = viscous * (v * v) / (2.0 * speed)
        fc = coulomb + viscous * speed / 2.0
        eased_b = eased_c = 0.0
        if credit and own_speed >= 0.0:
            eased_c = coulomb * math.tanh(own_speed / bound_terms[4, j]) + viscous * own_speed
        if v > 0.0:
            up_b, up_c, down_b, down_c = fb, fc, -eased_b, -eased_c
        else:
            up_b, up_c, down_b, down_c = -eased_b, -eased_c, fb, fc
    return (quadratic + up_b, static + (soil if soil > 0.0 else 0.0) + up_c,
            quadratic - down_b, static + (soil if soil < 0.0 else 0.0) - down_c)


@njit(inline="always", error_model="numpy")
def _force(inertia, up_b, up_c, down_b, down_c, j, force_limits):
    """The cylinder force rows of rod j, extending then retracting: ((a, b, c), (a, b, c))."""
    return ((inertia, up_b, force_limits[0, j] - up_c),
            (-inertia, -down_b, force_limits[1, j] + down_c))


@njit(inline="always", error_model="numpy")
def _path_speed(c1, i, outlet):
    """The fastest path rate (1/s) the rod speed limits allow at point i (inf: no rod moves)."""
    fastest = np.inf
    for j in range(3):
        v = c1[i, j]
        if v != 0.0:
            vmax = outlet[_VMAX, j] if v > 0.0 else outlet[_VMAX + 1, j]
            fastest = min(fastest, vmax / abs(v))
    return fastest


@njit(inline="always", error_model="numpy")
def _w(load, extending, j, outlet, scalars):
    """``outlet_speed`` of rod j against ``load`` (N, against the motion)."""
    return outlet_speed(outlet[_AREA, j], outlet[_AREA + 1, j], -load if extending else load,
                        scalars[_PRESSURE], extending, scalars[_SUPPLY], scalars[_TANK],
                        scalars[_VALVE_LEAK], scalars[_SEAL_LEAK])


@njit(inline="always", error_model="numpy")
def _tangent(l0, extending, j, outlet, scalars):
    """(w^2 at the load ``l0`` (N), its slope there: a central difference of ``_STEP``, one-sided
    where w is infinite a step below, never rising, and whether w is finite at ``l0``)."""
    step = scalars[_STEP]
    w0 = _w(l0, extending, j, outlet, scalars)
    w1 = _w(l0 + step, extending, j, outlet, scalars)
    w2 = _w(l0 - step, extending, j, outlet, scalars)
    g0, up, down = w0 * w0, w1 * w1, w2 * w2
    valid = np.isfinite(g0)
    slope = (up - down) / (2.0 * step) if np.isfinite(down) else (up - g0) / step
    if not valid or slope > 0.0:
        slope = 0.0
    return g0, slope, valid


@njit(inline="always", error_model="numpy")
def _outlet(v, path_speed, inertia, up_b, up_c, down_b, down_c, j, outlet, scalars, tables,
            own_speed):
    """The outlet chamber's rows of rod j, its force row then its speed row, and L_zero of the
    force row (NaN for a rod at rest): ((a, b, c), (a, b, c), limit). The tangent's load L0:
    the load against the motion at rest from the tightening side (retracting L = F <= upper,
    extending L = -F <= -lower), at least the load where w is the fastest the rod can move
    there, ``|c1| s'_max`` (by linear interpolation in the table; with ``_REACHABLE`` 0 the
    load where it is the rod speed limit), at most L_zero; the slope of w^2 there a central
    difference (one-sided where w is infinite a step below), never rising; no speed row where
    w is infinite at L0 (it then drops straight to 0: the force row holds it). With
    ``own_speed`` >= 0 (m/s, a plan's own rod speed there) L0 is the load where w is that speed
    (no lower clamp): the row is then the exact limit at that speed, so a plan that binds it
    there is held exactly, and any other is held safely (every tangent is)."""
    extending = v > 0.0
    way = 0 if extending else 1
    zero = outlet[_ZERO + way, j]
    if own_speed >= 0.0 and scalars[_REACHABLE] != 0.0:
        lowest = _interp(-min(own_speed, outlet[_VMAX + way, j]), tables[0, way, j],
                         tables[1, way, j])
    elif scalars[_REACHABLE] != 0.0:
        # a point where no rod moves (path speed inf) has no rod to reach anything
        reach = min(abs(v) * (path_speed if np.isfinite(path_speed) else 0.0),
                    outlet[_VMAX + way, j])
        lowest = _interp(-reach, tables[0, way, j], tables[1, way, j])
    else:
        lowest = outlet[_FAST + way, j]
    at_rest = -down_c if extending else up_c
    l0 = min(lowest if own_speed >= 0.0 else max(at_rest, lowest), zero)
    g0, slope, valid = _tangent(l0, extending, j, outlet, scalars)
    if own_speed >= 0.0 and valid and g0 + slope * (at_rest - l0) < 0.0:
        # the own speed's tangent would forbid rest here (the plan's inertia eases the load
        # below the load at rest): the nearest tangent that allows rest, the one through
        # (load at rest, 0), by bisection (its value at rest rises with its load, w^2 convex)
        low, high = l0, min(max(at_rest, lowest), zero)
        for _ in range(OWN_BISECTIONS):
            middle = 0.5 * (low + high)
            g, m, ok = _tangent(middle, extending, j, outlet, scalars)
            if ok and g + m * (at_rest - middle) >= 0.0:
                high = middle
            else:
                low = middle
        l0 = high
        g0, slope, valid = _tangent(l0, extending, j, outlet, scalars)
    c1sq = v * v
    if v < 0.0:
        force = (inertia, up_b, outlet[_ZERO + 1, j] - up_c)
        limit = outlet[_ZERO + 1, j]
        speed = ((-slope * inertia, c1sq - slope * up_b, g0 + slope * (up_c - l0)) if valid
                 else (0.0, 0.0, 1.0))
    elif v > 0.0:
        force = (-inertia, -down_b, outlet[_ZERO, j] + down_c)
        limit = outlet[_ZERO, j]
        speed = ((slope * inertia, c1sq + slope * down_b, g0 - slope * (down_c + l0)) if valid
                 else (0.0, 0.0, 1.0))
    else:
        force, speed, limit = (0.0, 0.0, 1.0), (0.0, 0.0, 1.0), np.nan
    return force, speed, limit


@njit(inline="always", error_model="numpy")
def _valve(v, inertia, up_b, up_c, down_b, down_c, j, valve, margin2):
    """The valve capacity row of rod j, then its inlet speed row: ((a, b, c), (a, b, c)), in
    the rod's direction (c1 >= 0 extending) with the force bound that tightens the row."""
    if v >= 0.0:
        bound, force_b, k, slope, inlet = up_c, up_b, valve[0, j], valve[1, j], valve[4, j]
    else:
        bound, force_b, k, slope, inlet = down_c, down_b, valve[2, j], valve[3, j], valve[5, j]
    c1sq = v * v
    return ((-margin2 * slope * inertia, c1sq - margin2 * slope * force_b,
             margin2 * (k + slope * bound)),
            (0.0 * inertia, c1sq, margin2 * inlet))


@njit(f"float64[:, :, :]({_A}, {_A}, {_A}, {_A}, {_A}, {_A}, boolean)", cache=True,
      error_model="numpy")
def force_bound_terms(c1, quadratic, static, soil, bound_terms, own, credit):
    """(4, M, 3): ``_bounds`` at M points, the upper bound's x and constant terms, then the
    lower's (``own``: (M, 3) own rod speeds, m/s, or (0, 3): none; ``credit`` as ``_bounds``)."""
    out = np.empty((4, c1.shape[0], 3))
    for i in range(c1.shape[0]):
        for j in range(3):
            out[0, i, j], out[1, i, j], out[2, i, j], out[3, i, j] = _bounds(
                c1[i, j], quadratic[i, j], static[i, j], soil[i, j], j, bound_terms,
                _own(own, i, j), credit)
    return out


@njit(f"UniTuple(float64[:, :], 3)({_A}, {_A}, {_A}, {_A}, {_A}, {_A}, {_A})", cache=True,
      error_model="numpy")
def force_rows(c1, inertia, up_b, up_c, down_b, down_c, force_limits):
    """(a, b, c) (M, 6): ``_force`` of the three rods extending, then retracting."""
    m = c1.shape[0]
    a, b, c = np.empty((m, 6)), np.empty((m, 6)), np.empty((m, 6))
    for i in range(m):
        for j in range(3):
            rows = _force(inertia[i, j], up_b[i, j], up_c[i, j], down_b[i, j], down_c[i, j], j,
                          force_limits)
            for k in range(2):
                a[i, 3 * k + j], b[i, 3 * k + j], c[i, 3 * k + j] = rows[k]
    return a, b, c


@njit(f"UniTuple(float64[:, :], 4)({_A}, {_A}, {_A}, {_A}, {_A}, {_A}, {_A}, {_V}, "
      f"float64[:, :, :, :], {_A})", cache=True, error_model="numpy")
def outlet_rows(c1, inertia, up_b, up_c, down_b, down_c, outlet, scalars, tables, own):
    """(a, b, c, limit) (M, 6): ``_outlet`` of the three rods, force rows then speed rows;
    ``limit`` L_zero of the force rows (N), NaN elsewhere (``own`` as ``force_bound_terms``)."""
    m = c1.shape[0]
    a, b, c = np.empty((m, 6)), np.empty((m, 6)), np.empty((m, 6))
    limit = np.full((m, 6), np.nan)
    for i in range(m):
        path_speed = _path_speed(c1, i, outlet)
        for j in range(3):
            force, speed, limit[i, j] = _outlet(c1[i, j], path_speed, inertia[i, j],
                                                up_b[i, j], up_c[i, j], down_b[i, j],
                                                down_c[i, j], j, outlet, scalars, tables,
                                                _own(own, i, j))
            a[i, j], b[i, j], c[i, j] = force
            a[i, 3 + j], b[i, 3 + j], c[i, 3 + j] = speed
    return a, b, c, limit


@njit(f"UniTuple(float64[:, :], 3)({_A}, {_A}, {_A}, {_A}, {_A}, {_A}, {_A}, float64)",
      cache=True, error_model="numpy")
def valve_rows(c1, inertia, up_b, up_c, down_b, down_c, valve, margin2):
    """(a, b, c) (M, 6): ``_valve`` of the three rods, capacity rows then inlet speed rows."""
    m = c1.shape[0]
    a, b, c = np.empty((m, 6)), np.empty((m, 6)), np.empty((m, 6))
    for i in range(m):
        for j in range(3):
            rows = _valve(c1[i, j], inertia[i, j], up_b[i, j], up_c[i, j], down_b[i, j],
                          down_c[i, j], j, valve, margin2)
            for k in range(2):
                a[i, 3 * k + j], b[i, 3 * k + j], c[i, 3 * k + j] = rows[k]
    return a, b, c


@njit(inline="always", error_model="numpy")
def _need(row, u, x):
    """``stretch_needs`` of one row (a, b, bound) at (u, x)."""
    value = row[0] * u + row[1] * x
    if value <= 0.0 or not value == value:
        return 0.0
    need = value / (row[2] if row[2] > 0.0 else 0.0)
    return need if need == need else np.inf


@njit(f"{_A}({_A}, {_A}, {_A}, {_V}, {_V})", cache=True, error_model="numpy")
def stretch_needs(a, b, bound, u, x):
    """(M, R): ``base.stretch_needs``, (a u + b x) / bound where a u + b x > 0 (else 0; inf
    where the bound is not positive)."""
    m, rows = a.shape
    out = np.empty((m, rows))
    for i in range(m):
        for r in range(rows):
            out[i, r] = _need((a[i, r], b[i, r], bound[i, r]), u[i], x[i])
    return out


@njit(f"UniTuple(float64[:], 2)({_A}, {_A}, {_A}, {_A}, {_A}, {_V}, {_V}, {_GROUPS}, {_A}, "
      "boolean)", cache=True, error_model="numpy")
def dynamic_needs(c1, inertia, quadratic, static, soil, u, x, bound_terms, force_limits,
                  outlet, outlet_scalars, outlet_tables, valve, valve_margin2, own, credit):
    """(M,) each: the largest ``_need`` at (u, x) of every row of the cylinder force, outlet
    pressure and valve capacity at M points, and their least bound: what ``stretch_needs`` and
    the bounds of those limits' rows give, without the rows (``own`` as
    ``force_bound_terms``, ``credit`` as ``_bounds``)."""
    m = c1.shape[0]
    need, lowest = np.zeros(m), np.full(m, np.inf)
    for i in range(m):
        path_speed = _path_speed(c1, i, outlet)
        for j in range(3):
            v = c1[i, j]
            speed_here = _own(own, i, j)
            up_b, up_c, down_b, down_c = _bounds(v, quadratic[i, j], static[i, j], soil[i, j],
                                                 j, bound_terms, speed_here, credit)
            e = inertia[i, j]
            extend, retract = _force(e, up_b, up_c, down_b, down_c, j, force_limits)
            chamber, speed, _ = _outlet(v, path_speed, e, up_b, up_c, down_b, down_c, j,
                                        outlet, outlet_scalars, outlet_tables, speed_here)
            capacity, inlet = _valve(v, e, up_b, up_c, down_b, down_c, j, valve,
                                     valve_margin2)
            for row in (extend, retract, chamber, speed, capacity, inlet):
                need[i] = max(need[i], _need(row, u[i], x[i]))
                lowest[i] = min(lowest[i], row[2])
    return need, lowest
