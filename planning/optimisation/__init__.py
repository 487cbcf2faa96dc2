"""Optimisation-based time laws: minimum jerk under the rod limits, with CasADi and Ipopt.

Entry points (``min_jerk.py``)::

    solve_joint_min_jerk(machine, waypoints, limits=None, boundary=None, duration=None, *,
                         time_weight=1e4, intervals_per_segment=None, budget_s=10.0)
    solve_path_min_jerk(machine, q_of_s, limits=None, duration=None, *, parameters=None,
                        time_weight=1e4, intervals=24, budget_s=10.0)

Both return a ``MinJerkResult`` (``result.py``): ``sample(t)`` -> (q, qd, qdd, qddd), each (M, 3);
``duration``, ``jerk_cost``, ``time_cost``, dense rod ``peaks``, ``status``, ``iterations``,
``solve_time``, ``build_time``. Modules, one job each:

- ``timelaw``      piecewise-constant jerk or snap: exact piecewise cubics and quartics (numpy)
- ``motion``       joint motion of a plan: joint-space, or a path and its time law (numpy)
- ``checks``       dense re-check of rod limits and joint ranges; the jerk integral (numpy)
- ``result``       the result dataclass (numpy)
- ``stacks``       derivative stacks of the linkage (and of paths) as CasADi functions
- ``compiled``     CasADi functions compiled with the machine's C compiler, cached on disk
- ``rod_rows``     rod speed/acceleration rows with hand-written Jacobian and Hessian
- ``nlp``          an NLP spec into an Ipopt ``nlpsol`` with those derivatives
- ``solver``       the thread-safe cache of built solvers, deadlines, outcomes
- ``joint_problem``, ``path_problem``   the two formulations
- ``driver``       the solve loop: solve, re-check, tighten or stretch, diagnose infeasibility
"""

from planning.optimisation.min_jerk import (
                                            DEFAULT_BUDGET_S,
                                            DEFAULT_INTERVALS_PER_SEGMENT,
                                            DEFAULT_PATH_INTERVALS,
                                            DEFAULT_TIME_WEIGHT,
                                            solve_joint_min_jerk,
                                            solve_path_min_jerk,
)
from planning.optimisation.motion import JointMotion, JointStates, PathMotion
from planning.optimisation.result import MinJerkResult

__all__ = [
    "DEFAULT_BUDGET_S", "DEFAULT_INTERVALS_PER_SEGMENT", "DEFAULT_PATH_INTERVALS",
    "DEFAULT_TIME_WEIGHT", "JointMotion", "JointStates", "MinJerkResult", "PathMotion",
    "solve_joint_min_jerk", "solve_path_min_jerk",
]
