"""Boundary states that no duration can make feasible: one check for every method that takes them.

A joint velocity qd at a waypoint q gives each rod the velocity dL/dtheta qd whatever the plan's
duration, and with the acceleration qdd the rod acceleration d2L/dtheta2 qd^2 + dL/dtheta qdd; if
either alone reaches a rod limit (speed by direction, acceleration) or the pump flow, no plan
exists.

Moving boundary states (a replan from the state of a previous plan) may be given as joint rates
or rod rates; along a geometric path q(s) the time law needs the path rates they imply. By the chain rule

    q'   = q_s s'
    q''  = q_ss s'^2 + q_s s''
    q''' = q_sss s'^3 + 3 q_ss s' s'' + q_s s'''

so s', s'', s''' follow one after the other by projecting on q_s, and what is left over is a
rate that does not lie along the path: an ``InvalidProblem`` naming the field and the miss.
"""

from __future__ import annotations

import numpy as np

from planning.errors import Infeasible, InvalidProblem
from planning.kinematics.cylinders import cylinder_derivatives, cylinder_motion
from planning.machine.model import JOINTS, Machine
from planning.planners.problem import BoundaryState, RodLimits


def check_boundary_state(machine: Machine, waypoints: np.ndarray, boundary: BoundaryState,
                         limits: RodLimits, ratio: float) -> None:
    """``Infeasible`` naming the first boundary field that alone takes a rod past ``ratio`` of
    one of its limits (or the pump flow past ``ratio`` of its limit); ``InvalidProblem`` for a
    field that is not 3 finite numbers."""
    for name, q, qd, qdd in (("start", waypoints[0], boundary.start_velocity,
                              boundary.start_acceleration),
                             ("end", waypoints[-1], boundary.end_velocity,
                              boundary.end_acceleration)):
        for label, vector in (("velocity", qd), ("acceleration", qdd)):
            vector = np.asarray(vector, dtype=float)
            if vector.shape != (3,) or not np.all(np.isfinite(vector)):
                raise InvalidProblem(f"{name}_{label} must be 3 finite numbers",
                                     field=f"{name}_{label}")
        _length, velocity, acceleration = cylinder_motion(
            machine, np.asarray(q, dtype=float)[None], np.asarray(qd, dtype=float)[None],
            np.asarray(qdd, dtype=float)[None])
        velocity, acceleration = velocity[0], acceleration[0]
        extending = velocity >= 0
        speed_limit = np.where(extending, limits.max_extend_speed, limits.max_retract_speed)
        checks = [("velocity", j, abs(velocity[j]), speed_limit[j], "m/s",
                   "extend" if extending[j] else "retract") for j in range(3)]
        checks += [("acceleration", j, abs(acceleration[j]), limits.max_acceleration[j],
                    "m/s^2", "") for j in range(3)]
        for label, j, value, limit, unit, direction in checks:
            if value > limit * ratio:
                what = f"{direction} speed" if direction else label
                raise Infeasible(
                    f"{name}_{label}.{JOINTS[j]} alone gives the {JOINTS[j]} rod a {what} of "
                    f"{value:.4f} {unit}, at or over its limit {limit} {unit}: no duration helps",
                    field=f"{name}_{label}.{JOINTS[j]}", value=float(value), limit=float(limit))
        if limits.max_pump_flow is not None:
            flow = (np.maximum(velocity, 0.0) @ limits.piston_area
                    + np.maximum(-velocity, 0.0) @ limits.annulus_area)
            if flow > limits.max_pump_flow * ratio:
                raise Infeasible(
                    f"{name}_velocity alone draws a pump flow of {flow:.6f} m^3/s, at or over the "
                    f"limit {limits.max_pump_flow} m^3/s: no duration helps",
                    field=f"{name}_velocity", value=float(flow), limit=limits.max_pump_flow)


RATE_FIELDS = ("start_velocity", "start_acceleration", "end_velocity", "end_acceleration")
"""The boundary rate fields of a ``BoundaryState``, in the order a refusal names them."""


def first_non_zero(boundary: BoundaryState, names=RATE_FIELDS) -> tuple[str, np.ndarray] | None:
    """The first of the boundary fields ``names`` that is not zero and its value (rad/s or
    rad/s^2, (3,)), or None when all are zero."""
    for name in names:
        value = np.asarray(getattr(boundary, name), dtype=float)
        if np.any(value != 0):
            return name, value
    return None


def refuse_non_zero(boundary: BoundaryState, names, why: str) -> None:
    """``InvalidProblem`` naming the first joint of the first of the boundary fields ``names``
    that is not zero, its value and the limit 0; ``why``: what the method plans instead, for
    the message."""
    found = first_non_zero(boundary, names)
    if found is not None:
        name, value = found
        j = int(np.argmax(value != 0))
        raise InvalidProblem(f"{name}.{JOINTS[j]} = {value[j]}: {why}",
                             field=f"{name}.{JOINTS[j]}", value=float(value[j]), limit=0.0)


def moving_field(boundary: BoundaryState) -> tuple[str, list[float]]:
    """The first boundary rate field that is not zero and its value: what a refusal of a moving
    start or end names."""
    name, value = first_non_zero(boundary) or ("start_velocity", np.zeros(3))
    return name, value.tolist()


START_HOLD = 1e-4
"""s: the least time a moving start's path acceleration is held by the methods whose laws step
in acceleration (LSPB, TOPP-RA), as ``jerk_limited`` holds a start jerk; after it the law may
step, as at any of its switches."""
ALONG_TOLERANCE = 1e-6
"""Relative miss (of the given rate's size, plus 1e-9 absolute) allowed for a rate said to lie
along the path: a previous plan's samples, printed in shortest round-trip form, miss by ~1e-15."""


def joint_rates_from_rods(machine, q, velocity, acceleration, rod_velocity=None,
                          rod_acceleration=None) -> tuple[np.ndarray, np.ndarray]:
    """Joint velocity (rad/s) and acceleration (rad/s^2) at joint angles ``q`` (3,): the joint
    ``velocity`` and ``acceleration``, each replaced by the one that gives the rod velocity (m/s)
    or acceleration (m/s^2) when that is not None (L' = L_th th', L'' = L_thth th'^2 + L_th th'')."""
    _length, first, second = (a[0] for a in cylinder_derivatives(machine, np.asarray(q)[None]))
    velocity = np.asarray(velocity if rod_velocity is None else
                          np.asarray(rod_velocity, dtype=float) / first, dtype=float)
    if rod_acceleration is not None:
        acceleration = (np.asarray(rod_acceleration, dtype=float) - second * velocity**2) / first
    return velocity, np.asarray(acceleration, dtype=float)


def end_poses(machine, path) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (rad) where a ``JointPath`` or ``CartesianPath`` starts and ends."""
    from planning.paths.joint_paths import TipFollowingPath

    if path.kind == "joint":
        return path.waypoints[0], path.waypoints[-1]
    return (TipFollowingPath(machine, path.segments[0]).positions(np.array([0.0]))[0],
            TipFollowingPath(machine, path.segments[-1]).positions(np.array([1.0]))[0])


def rate_along(direction: np.ndarray, rate: np.ndarray, field: str, unit: str) -> float:
    """The multiple of ``direction`` closest to ``rate``; ``InvalidProblem`` when it misses."""
    value = float(direction @ rate / (direction @ direction))
    miss = float(np.linalg.norm(rate - value * direction))
    if miss > ALONG_TOLERANCE * np.linalg.norm(rate) + 1e-9:
        j = int(np.argmax(np.abs(rate - value * direction)))
        raise InvalidProblem(
            f"{field} does not lie along the path: the closest rate along it misses by "
            f"{miss:.3g} {unit} (the {JOINTS[j]} joint most); the path's tangent there is "
            f"{np.round(direction / np.linalg.norm(direction), 6).tolist()}",
            field=field, value=rate.tolist(), limit=(value * direction).tolist())
    return value


def forwards_from_rest(sdd: float, acceleration) -> None:
    """``InvalidProblem`` naming ``start_acceleration`` (rad/s^2) when its path acceleration
    ``sdd`` (1/s^2) at rest does not move the path forwards: a path is followed from its start."""
    if sdd <= 0.0:
        raise InvalidProblem(
            f"start_acceleration points backwards along the path at rest (s'' = {sdd:.6g} "
            "1/s^2): a path is followed from its start to its end", field="start_acceleration",
            value=np.asarray(acceleration, dtype=float).tolist(), limit=0.0)


def path_rates(path, s: float, velocity, acceleration, jerk=None,
               end: str = "start") -> tuple[float, float, float]:
    """(s', s'', s''') at ``s`` of ``path`` (``derivatives(s)``) for the joint velocity (rad/s),
    acceleration (rad/s^2; None: not stated, s'' = 0) and jerk (rad/s^3, None: 0); ``end``
    names the fields (``start`` or ``end``). A path followed forwards: s' < 0 is refused too.

    An unstated acceleration is s'' = 0 rather than the joint acceleration 0: along a curved
    path a moving state's joint acceleration is q_ss s'^2 at least, so 0 would be refused."""
    q, q_s, q_ss, q_sss = (a[0] for a in path.derivatives(np.array([float(s)])))
    qd = np.asarray(velocity, dtype=float)
    sd = rate_along(q_s, qd, f"{end}_velocity", "rad/s")
    if sd < 0.0:
        raise InvalidProblem(f"{end}_velocity points backwards along the path (s' = {sd:.6g} "
                             "1/s): a path is followed from its start to its end",
                             field=f"{end}_velocity", value=qd.tolist(), limit=0.0)
    if acceleration is None:
        sdd = 0.0
    else:
        qdd = np.asarray(acceleration, dtype=float)
        sdd = rate_along(q_s, qdd - q_ss * sd**2, f"{end}_acceleration", "rad/s^2")
    if jerk is None:
        return sd, sdd, 0.0
    qddd = np.asarray(jerk, dtype=float)
    sddd = rate_along(q_s, qddd - q_sss * sd**3 - 3.0 * q_ss * sd * sdd, f"{end}_jerk", "rad/s^3")
    return sd, sdd, sddd


def shortest_feasible(feasible, longest: float, what: str, value=None,
                      guess: float | None = None, field: str = "duration") -> float:
    """The shortest duration (s) up to ``longest`` for which ``feasible(duration)`` holds, to
    1e-6 relative, for plans whose shape changes with the duration (no scaling law gives it).
    From ``guess``, steps of 1.25 down (or up) bracket it, else a geometric scan of [1e-2,
    ``longest``] does; then bisection. ``Infeasible`` naming ``what`` when none is found, with
    ``field`` and ``value`` (what the plan was asked that no duration fits)."""
    low = high = None
    if guess is not None:
        step = 1.25
        if feasible(guess):
            high = guess
            while high > 1e-3:
                if not feasible(high / step):
                    low = high / step
                    break
                high /= step
            else:
                return float(high)
        else:
            low = guess
            while low * step <= longest:
                if feasible(low * step):
                    high = low * step
                    break
                low *= step
    if high is None:
        grid = np.geomspace(1e-2, longest, 80)
        for i, duration in enumerate(grid):
            if feasible(duration):
                if i == 0:
                    return float(duration)
                low, high = grid[i - 1], duration
                break
    if high is None:
        raise Infeasible(f"no duration up to {longest:.0f} s keeps the rods within their limits "
                         f"and the joints within their ranges with {what}", field=field,
                         value=value)
    while high - low > 1e-6 * high:
        middle = 0.5 * (low + high)
        low, high = (low, middle) if feasible(middle) else (middle, high)
    return float(high)


def shortest_by_root(excess, longest: float, what: str, value=None,
                     guess: float | None = None, field: str = "duration") -> float:
    """As ``shortest_feasible``, for ``feasible(duration) = excess(duration) <= 0`` with
    ``excess`` continuous where it changes sign (a peak over its limit, minus 1): the bracket
    as there, then Brent's method to 1e-7 relative instead of bisection (a handful of
    evaluations instead of about twenty), and the feasible end of what it finds."""
    from scipy.optimize import brentq

    memo = {}

    def at(duration: float) -> float:
        if duration not in memo:
            memo[duration] = float(excess(duration))
        return memo[duration]

    def feasible(duration: float) -> bool:
        return at(duration) <= 0.0

    low = high = None
    if guess is not None and feasible(guess):
        high = guess
        while high > 1e-3:
            if not feasible(high / 1.25):
                low = high / 1.25
                break
            high /= 1.25
        else:
            return float(high)
    elif guess is not None:
        low = guess
        while low * 1.25 <= longest:
            if feasible(low * 1.25):
                high = low * 1.25
                break
            low *= 1.25
    if high is None:
        return shortest_feasible(feasible, longest, what, value, field=field)
    excess_low, excess_high = at(low), at(high)
    if not (np.isfinite(excess_low) and np.isfinite(excess_high)) or excess_high == 0.0:
        return shortest_feasible(feasible, longest, what, value, guess=high, field=field)
    root = brentq(at, low, high, xtol=1e-7 * high, rtol=1e-12)
    for candidate in (root, root * (1.0 + 2e-7)):
        if candidate < high and feasible(candidate):
            return float(candidate)
    return float(high)
