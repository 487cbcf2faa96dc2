"""The simulator's reference from a plan's exact motion against the old rebuild from its samples.

    python -m benchmarks.plan_motion [--sample-time 0.05]

For each preset and method, planned with samples every ``--sample-time`` s, the same simulation
(hydraulics, tuned PID, 5 ms controller) twice: from the plan's motion (``result.joints``, which
carries it) and from its samples alone (quintic Hermite between them, how the reference was built
before). Prints the largest difference of the simulated rod displacements and each run's largest
rod tracking error. At the controller's own 5 ms both agree to the bit (the reference's knots are
the samples).
"""

from __future__ import annotations

import argparse

import numpy as np

from application.convert import plan_problem
from application.schemas.plan import PlanRequest
from application.settings import ApplicationSettings
from planning.machine.catalog import MachineCatalog
from planning.planners import PLANNERS, plan
from planning.simulation import simulate
from planning.trajectory import JointTrajectory


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--sample-time", type=float, default=0.05)
    args = parser.parse_args()
    machine = MachineCatalog().get("boreks2201")
    settings = ApplicationSettings.from_environment()
    print(f"plan samples every {args.sample_time} s")
    print(f"{'scenario':16s} {'method':13s} {'max |x exact - x rebuilt| (m)':>30s} "
          f"{'max |error| exact (m)':>22s} {'rebuilt (m)':>12s}")
    for scenario in ("paper-digging", "paper-levelling"):
        for method in PLANNERS:
            request = PlanRequest.model_validate({"scenario": scenario, "method": method,
                                                  "sample_time": args.sample_time})
            joints = plan(plan_problem(request, machine, settings), method).joints
            samples = JointTrajectory(joints.t, joints.q, joints.qd, joints.qdd, joints.qddd)
            exact, rebuilt = simulate(machine, joints), simulate(machine, samples)
            moved = np.abs(exact.cylinders.actual - rebuilt.cylinders.actual).max()
            print(f"{scenario:16s} {method:13s} {moved:30.3e} "
                  f"{np.abs(exact.cylinders.error).max():22.6f} "
                  f"{np.abs(rebuilt.cylinders.error).max():12.6f}")


if __name__ == "__main__":
    main()
