"""Load-aware plans against an independent phase-plane optimum under the same limits.

    python -m benchmarks.load_optimality

For the digging cases of table 1 of ``benchmarks.load_planning`` with a full bucket (450 kg), where
the outlet chamber's limit binds, and a soil: the shortest duration of TOPP-RA, min_jerk and
jerk_limited, and the optimum of the phase-plane oracle of
``tests/planning/dynamics/test_time_optimal_with_load.py`` (its own rows from Pinocchio's RNEA on
the URDF, the simulator's valve function and soil law, the outlet chamber's balance; reachability
by bisection on 2,001 points). TOPP-RA's goal is 1 % of the optimum, the optimisers' 15 % (they
keep jerk limits or least jerk too).
"""

from __future__ import annotations

import numpy as np

from planning.dynamics.load import Load
from planning.machine.catalog import MachineCatalog
from planning.paths.tip_paths import ParabolaPath
from planning.planners import plan
from planning.planners.problem import CartesianPath, PlanProblem, RodLimits
from planning.simulation.soil import SOILS
from tests.planning.dynamics.test_time_optimal_with_load import _rows, phase_plane_duration

ANGLES = (-1.9198621771937625, -np.pi)
PATHS = {"paper-digging": ParabolaPath((3.6, -1.1), (1.6, -1.1), 0.5, ANGLES),
         "shallower cut 0.3 m": ParabolaPath((3.8, -1.1), (1.8, -1.1), 0.3, ANGLES)}
CASES = (("paper-digging", None), ("paper-digging", "I"), ("shallower cut 0.3 m", None),
         ("shallower cut 0.3 m", "I"), ("shallower cut 0.3 m", "II"))
PAYLOAD = 450.0
METHODS = ("toppra", "min_jerk", "jerk_limited")


def main() -> None:
    machine = MachineCatalog().get("boreks2201")
    print("| path | soil | payload (kg) | optimum (s) | "
          + " | ".join(f"{m} T (s), over the optimum" for m in METHODS) + " |")
    print("| --- | --- | --- | --- | " + " | ".join("---" for _ in METHODS) + " |")
    for name, soil in CASES:
        tip_path = PATHS[name]
        soil_spec = SOILS[soil] if soil else None
        optimum = phase_plane_duration(*_rows(machine, tip_path, PAYLOAD, soil_spec))
        problem = PlanProblem(machine, CartesianPath((tip_path,), "digging"),
                              RodLimits.of(machine), load=Load(PAYLOAD, soil_spec),
                              budget_s=300.0)
        cells = []
        for method in METHODS:
            duration = plan(problem, method).duration
            cells.append(f"{duration:.4f}, {100 * (duration / optimum - 1):+.2f} %")
        print(f"| {name} | {soil or 'none'} | {PAYLOAD:g} | {optimum:.4f} | "
              + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
