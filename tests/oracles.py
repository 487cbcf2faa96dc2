"""Independent references for the tests: plain vector geometry of the machine's pins.

Nothing here uses the paper's triangle chain: bodies are placed by rotating their pins, and the
bucket linkage is closed by intersecting the rocker and link circles.
"""

from __future__ import annotations

import numpy as np


def rotate(angle, point):
    """Rotate (N, 2) or (2,) points by (N,) or scalar angles (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    p = np.asarray(point, dtype=float)
    return np.stack([c * p[..., 0] - s * p[..., 1], s * p[..., 0] + c * p[..., 1]], axis=-1)


def cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def world_pins(machine, q):
    """World positions of every pin for (N, 3) joint angles: dict name -> (N, 2)."""
    q = np.atleast_2d(q)
    pins = machine.pins
    n = q.shape[0]
    a2, a3 = q[:, 0], q[:, 0] + q[:, 1]
    a4 = a3 + q[:, 2]
    out = {name: np.tile(np.asarray(p, dtype=float), (n, 1)) for name, p in pins["base"].items()}
    for name, p in pins["boom"].items():
        out[name] = rotate(a2, p)
    o2 = out["O2"]
    for name, p in pins["stick"].items():
        out[name] = o2 + rotate(a3, p)
    o3 = out["O3"]
    for name, p in pins["bucket"].items():
        out[name] = o3 + rotate(a4, p)
    # C2: where the rocker circle about C3 meets the link circle about C4, on the assembly's side.
    c3, c4 = out["C3"], out["C4"]
    d = c4 - c3
    dist = np.linalg.norm(d, axis=1)
    along = (machine.rocker**2 - machine.link**2 + dist**2) / (2 * dist)
    height = np.sqrt(machine.rocker**2 - along**2)
    unit = d / dist[:, None]
    normal = np.stack([-unit[:, 1], unit[:, 0]], axis=1)
    out["C2"] = c3 + along[:, None] * unit + machine.assembly_sign * height[:, None] * normal
    return out


def cylinder_lengths(machine, q):
    """(N, 3) cylinder lengths |A1A2|, |B1B2|, |C1C2| from vector geometry."""
    p = world_pins(machine, q)
    return np.stack([np.linalg.norm(p["A2"] - p["A1"], axis=1),
                     np.linalg.norm(p["B2"] - p["B1"], axis=1),
                     np.linalg.norm(p["C2"] - p["C1"], axis=1)], axis=1)


def tip_inverse(machine, x, y, psi):
    """(N, 3) joint angles putting the tooth tip at (x, y) (m) with bucket angle psi (rad), by
    plane geometry of the pins: the wrist O3 back from the tip along the bucket, then the elbow O2
    where the boom circle about O1 meets the stick circle about O3, on the side whose stick angle
    lies in the stick's range. Angles are wrapped into the joint ranges by whole turns."""
    pins = machine.pins
    x, y, psi = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, y, psi)))
    boom, stick, tip = (np.asarray(pins[b][p], dtype=float)
                        for b, p in (("boom", "O2"), ("stick", "O3"), ("bucket", "tip")))
    wrist = np.stack([x, y], axis=-1) - rotate(psi, tip)
    r1, r2 = np.hypot(*boom), np.hypot(*stick)
    dist = np.linalg.norm(wrist, axis=-1)
    along = (r1**2 - r2**2 + dist**2) / (2 * dist)
    height = np.sqrt(r1**2 - along**2)
    unit = wrist / dist[..., None]
    normal = np.stack([-unit[..., 1], unit[..., 0]], axis=-1)
    low, high = machine.joint_limits[:, 0], machine.joint_limits[:, 1]

    def wrapped(angle, j):
        return angle - 2 * np.pi * np.floor((angle - low[j]) / (2 * np.pi))

    for side in (1.0, -1.0):
        elbow = along[..., None] * unit + side * height[..., None] * normal
        a2 = np.arctan2(elbow[..., 1], elbow[..., 0]) - np.arctan2(boom[1], boom[0])
        arm = wrist - elbow
        a3 = np.arctan2(arm[..., 1], arm[..., 0]) - np.arctan2(stick[1], stick[0])
        q = np.stack([wrapped(a2, 0), wrapped(a3 - a2, 1), wrapped(psi - a3, 2)], axis=-1)
        if np.all((q[..., 1] >= low[1] - 1e-9) & (q[..., 1] <= high[1] + 1e-9)):
            return q
    raise ValueError("no elbow side keeps the stick in its range")


def rod_coefficients_by_differences(lengths_of_s, s, step=1e-4):
    """(c1, c2) = (dL/ds, d2L/ds2), (N, 3) each, at (N,) values of s by fourth-order central
    differences of ``lengths_of_s`` ((M,) s -> (M, 3) cylinder lengths, m)."""
    s = np.asarray(s, dtype=float)
    at = [lengths_of_s(s + k * step) for k in (-2, -1, 0, 1, 2)]
    c1 = (at[0] - 8 * at[1] + 8 * at[3] - at[4]) / (12 * step)
    c2 = (-at[0] + 16 * at[1] - 30 * at[2] + 16 * at[3] - at[4]) / (12 * step**2)
    return c1, c2


def time_optimal_duration(s, c1, c2, max_acceleration, max_extend_speed, max_retract_speed,
                          pistons=None, annuli=None, max_pump_flow=None, sd_start=0.0,
                          sd_end=0.0, profile=False, velocity_cap=None):
    """The shortest time (s) to follow a path s in [0, 1] under rod limits, by phase-plane
    integration in x = (ds/dt)^2 on the grid ``s`` (N,): the velocity limit curve from the speed,
    pump-flow and acceleration limits at each point, a backward pass of the largest x from which
    the end is still reachable braking as hard as the limits allow (min s''), and a forward pass
    accelerating as hard as they allow (max s'') under it. Rod velocity c1 s', rod acceleration
    c2 s'^2 + c1 s''; limits per cylinder (3,), pump flow sum(area by direction x |rod speed|).

    Explicit Euler along s with the limits held at the grid points: its error falls as 1/N (about
    1e-4 at 20,000 points on the test paths). With ``profile``: (duration, x (N,), the velocity
    limit curve (N,)). ``velocity_cap`` (N,): a further bound on x at the grid points (1/s^2).
    """
    s = np.asarray(s, dtype=float)
    delta = np.diff(s)
    a_max = np.asarray(max_acceleration, dtype=float)
    moving = np.abs(c1) > 1e-12
    safe = np.where(moving, c1, 1.0)
    # u bounds per cylinder from -a_max <= c1 u + c2 x <= a_max, linear in x:
    # lo = alpha + beta x <= u <= gamma + beta x = hi
    beta = -c2 / safe
    alpha = np.where(moving, -a_max / np.abs(safe), -np.inf)
    gamma = np.where(moving, a_max / np.abs(safe), np.inf)
    # velocity limit curve: speeds, pump flow, cylinders that do not move, and lo <= hi
    speed = np.where(c1 >= 0, max_extend_speed, max_retract_speed)
    with np.errstate(divide="ignore", invalid="ignore"):
        limit = np.min(np.where(moving, speed**2 / c1**2, np.inf), axis=1)
        still = np.where(~moving & (np.abs(c2) > 0), a_max / np.abs(c2), np.inf)
        limit = np.minimum(limit, np.min(still, axis=1))
        if max_pump_flow is not None:
            area = np.where(c1 >= 0, pistons, annuli)
            limit = np.minimum(limit, (max_pump_flow / np.sum(area * np.abs(c1), axis=1))**2)
        for j in range(3):
            for k in range(3):
                if j == k:
                    continue       # lo_j <= hi_j always: their gap is 2 a_max / |c1|
                # alpha_j + beta_j x <= gamma_k + beta_k x
                slope = beta[:, j] - beta[:, k]
                bound = (gamma[:, k] - alpha[:, j]) / slope
                ok = moving[:, j] & moving[:, k] & (slope > 0)
                limit = np.minimum(limit, np.where(ok, bound, np.inf))
    if velocity_cap is not None:
        limit = np.minimum(limit, velocity_cap)
    n = s.size
    # backward pass: the largest controllable x at each point
    reach = np.empty(n)
    reach[-1] = sd_end**2
    al, be, ga = alpha.tolist(), beta.tolist(), gamma.tolist()
    lim, dl = limit.tolist(), delta.tolist()
    for k in range(n - 2, -1, -1):
        best, h2, nxt = lim[k], 2.0 * dl[k], reach[k + 1]
        for j in range(3):
            if al[k][j] == -np.inf:
                continue
            factor = 1.0 + h2 * be[k][j]
            if factor > 0:
                best = min(best, (nxt - h2 * al[k][j]) / factor)
        reach[k] = max(best, 0.0)
    if sd_start**2 > reach[0] * (1 + 1e-9):
        raise ValueError("the start rate cannot be followed within the limits")
    x = np.empty(n)
    x[0] = sd_start**2
    rch = reach.tolist()
    for k in range(n - 1):
        h2, xk = 2.0 * dl[k], x[k]
        best = rch[k + 1]
        for j in range(3):
            if ga[k][j] == np.inf:
                continue
            best = min(best, xk + h2 * (ga[k][j] + be[k][j] * xk))
        x[k + 1] = max(best, 0.0)
    root = np.sqrt(x)
    duration = float(np.sum(2.0 * delta / (root[:-1] + root[1:])))
    return (duration, x, limit) if profile else duration


def symbolic_cylinder_lengths(machine, q):
    """The cylinder lengths of ``cylinder_lengths`` as CasADi expressions of the joint angles ``q``
    (a 3-vector of symbols): the same rotations of the pins and the same circle intersection, for
    references that optimise (``tests/planning/optimisation/test_min_jerk_accuracy.py``)."""
    import casadi as ca

    pins = machine.pins

    def placed(origin, angle, point):
        c, s = ca.cos(angle), ca.sin(angle)
        return ca.vertcat(origin[0] + c * point[0] - s * point[1],
                          origin[1] + s * point[0] + c * point[1])

    a2 = q[0]
    a3 = a2 + q[1]
    origin = ca.DM([0.0, 0.0])
    a1 = ca.DM(pins["base"]["A1"])
    boom = {name: placed(origin, a2, p) for name, p in pins["boom"].items()}
    stick = {name: placed(boom["O2"], a3, p) for name, p in pins["stick"].items()}
    c4 = placed(stick["O3"], a3 + q[2], pins["bucket"]["C4"])
    d = c4 - stick["C3"]
    dist = ca.norm_2(d)
    along = (machine.rocker**2 - machine.link**2 + dist**2) / (2 * dist)
    height = ca.sqrt(machine.rocker**2 - along**2)
    unit = d / dist
    normal = ca.vertcat(-unit[1], unit[0])
    c2 = stick["C3"] + along * unit + machine.assembly_sign * height * normal
    return ca.vertcat(ca.norm_2(boom["A2"] - a1), ca.norm_2(stick["B2"] - boom["B1"]),
                      ca.norm_2(c2 - stick["C1"]))
