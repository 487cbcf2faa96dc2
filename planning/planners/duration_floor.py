"""A duration no plan can beat, from the rods' net travel alone: refused before an optimiser
would wander to its budget on limits too tight for any plan of at most ``MAX_DURATION``.

Over a motion from rest to rest in which a rod travels d net, it needs at least d / v_max at
its speed limit (in the direction of the travel), 2 sqrt(d / a_max) within its acceleration
limit and, with a jerk limit, (32 d / j_max)^(1/3); and since the flow the rods draw is
sum A |L'| (piston area extending, annulus area retracting), the pump needs at least
sum A d / Q over the motion."""

from __future__ import annotations

import numpy as np

from planning.errors import Infeasible
from planning.planners.problem import MAX_DURATION, RodLimits


def duration_floor(limits: RodLimits, travels, jerk: bool = False) -> float:
    """The least duration (s) of motions from rest to rest one after another, each moving the
    rods by one row of ``travels`` (signed, m, (K, 3)); ``jerk``: count the jerk limit too."""
    total = 0.0
    for travel in np.atleast_2d(np.asarray(travels, dtype=float)):
        distance = np.abs(travel)
        speed = np.where(travel >= 0, limits.max_extend_speed, limits.max_retract_speed)
        bounds = [distance / speed, 2.0 * np.sqrt(distance / limits.max_acceleration)]
        if jerk and limits.max_jerk is not None:
            bounds.append(np.cbrt(32.0 * distance / limits.max_jerk))
        floor = float(np.max(np.maximum.reduce(bounds)))
        if limits.max_pump_flow is not None:
            area = np.where(travel >= 0, limits.piston_area, limits.annulus_area)
            floor = max(floor, float(area @ distance) / limits.max_pump_flow)
        total += floor
    return total


def refuse_beyond_max_duration(limits: RodLimits, travels, jerk: bool = False) -> None:
    """``Infeasible`` naming ``limits`` when ``duration_floor`` is past ``MAX_DURATION``."""
    floor = duration_floor(limits, travels, jerk)
    if floor > MAX_DURATION:
        raise Infeasible(f"the rod limits{' and the pump flow' if limits.max_pump_flow else ''} "
                         f"make any plan last at least {floor:.4g} s, longer than the "
                         f"{MAX_DURATION:.0f} s a plan may", field="limits", value=floor,
                         limit=MAX_DURATION)
