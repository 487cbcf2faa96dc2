"""The outlet chamber's limit built independently of ``planning/constraints/outlet_pressure.py``:
the plant's steady chamber balance solved as a linear system, and the rows its docstring states."""

import numpy as np

from planning.constraints import PRESSURE_MARGIN


def outlet_speed(cyl, params, load, retracting):
    """Steady rod speed (m/s) at which the outlet chamber reaches PRESSURE_MARGIN x the port
    relief against ``load`` (N against the motion): the outlet's and the inlet's flow balance
    (the same opening o on both edges, the edges' and the seal's leakage) solved as a linear
    system in (o, w) at that outlet pressure; where no positive (o, w) solves it, inf if the
    orifices' area split alone (a fast rod) keeps the outlet below, else 0."""
    ps, pt = params.relief_pressure_pa, params.tank_pressure_pa
    cl, ci = params.valve_leakage_m3pspa, params.cylinder_leakage_m3pspa
    p_out = PRESSURE_MARGIN * params.port_relief_pressure_pa
    a_out, a_in = ((cyl.piston_area, cyl.annulus_area) if retracting
                   else (cyl.annulus_area, cyl.piston_area))
    p_in = (p_out * a_out - load) / a_in          # load = a_out p_out - a_in p_in
    if p_in >= ps:
        return np.inf
    if p_in <= pt:
        return 0.0
    matrix = np.array([[np.sqrt(p_out - pt), -a_out], [np.sqrt(ps - p_in), -a_in]])
    leaks = np.array([cl * (ps + pt - 2 * p_out) - ci * (p_out - p_in),
                      -cl * (ps + pt - 2 * p_in) - ci * (p_out - p_in)])
    opening, speed = np.linalg.solve(matrix, leaks)
    if opening > 0 and speed > 0:
        return float(speed)
    # no leakage, any speed: the outlet's share of the supply's margin by the areas' cubes
    split = pt + a_out**2 * (a_in * ps - a_out * pt + load) / (a_out**3 + a_in**3)
    return np.inf if split < p_out else 0.0


def _last_true(holds, low, high, steps=100):
    """The largest load in [low, high] where ``holds`` (true below some load, false above)."""
    if holds(high):
        return high
    for _ in range(steps):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if holds(middle) else (low, middle)
    return low


def outlet_rows(cyl, params, vmax, retracting, bound, moving, reach=None):
    """The two outlet rows of the constraint's docstring at the points where ``moving``:
    load <= L_zero, and v^2 <= g0 + m (load - L0), the tangent to w^2 at the load at rest L0
    clipped to [load at ``reach``, L_zero], ``reach`` (M,) the fastest the rod can move at each
    point (m/s; None: v_max everywhere); ``bound`` the (a, b, c) of the load's upper bound,
    (M,) each. Returns two lists of (a, b, rest, speed weight) per point."""
    def w2(load):
        return outlet_speed(cyl, params, load, retracting) ** 2

    top = 10 * params.relief_pressure_pa * cyl.piston_area
    zero = _last_true(lambda load: w2(load) > 0, -top, top)
    fast = _last_true(lambda load: w2(load) >= vmax**2, -top, zero)
    a, b, c = bound
    force_rows, speed_rows = [], []
    for k in range(a.size):
        lowest = fast
        if reach is not None and moving[k] and reach[k] < vmax:
            lowest = _last_true(lambda load, r=reach[k]: w2(load) >= r * r, fast, zero,
                                steps=50)
        l0 = min(max(c[k], lowest), zero)
        g0 = w2(l0)
        if not moving[k]:
            force_rows.append((0.0, 0.0, 1.0, 0.0))
            speed_rows.append((0.0, 0.0, 1.0, 0.0))
            continue
        force_rows.append((a[k], b[k], zero - c[k], 0.0))
        if not np.isfinite(g0):
            speed_rows.append((0.0, 0.0, 1.0, 0.0))
            continue
        below = w2(l0 - 1.0)
        slope = (w2(l0 + 1.0) - below) / 2.0 if np.isfinite(below) else w2(l0 + 1.0) - g0
        slope = min(slope, 0.0)
        # v^2 = c1^2 x <= g0 + slope (a u + b x + c - l0)
        speed_rows.append((-slope * a[k], -slope * b[k], g0 + slope * (c[k] - l0), 1.0))
    return force_rows, speed_rows
