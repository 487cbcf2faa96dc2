"""Record the simulations ``test_recorded.py`` compares against (run once, before a change to the
simulator's code that must keep its answers; commit the .npz).

    python -m tests.planning.simulation.record_fixture [case ...]

With case names, only those cases are recorded again (their plans and the other cases kept):
for a change of the maths of one case. ``digging_force`` was recorded again when the ideal force
actuator took the seal friction into its forces and the whole rod-space inertia matrix into its
velocity loop; the five hydraulic cases when the valve feedforward's model took the machine
file's leaks and the plant's chamber steps (with ``test_recorded.RECORDED_VALVES``, as that test
runs them; ``levelling_table1`` then no longer grows the oscillation that opened its valves). Each case stores its plan (so planner changes do not move it) and, every ``STRIDE``-th controller
sample, the plant state (q, qd, chamber pressures) and the held command. Recorded on the commit
before the numba kernel (one valve model, one PID): the kernel must give the same numbers to 1e-9.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from benchmarks.simulation_speed import DIGGING_POSES, LEVELLING_POSES, through
from planning.machine.catalog import MachineCatalog
from planning.simulation import simulate
from planning.trajectory import JointTrajectory

FIXTURE = Path(__file__).with_name("fixtures") / "recorded_simulations.npz"
STRIDE = 20
PLAN_STRIDE = 8
"""The plans are kept at every 8th of their samples (the simulator interpolates between them)."""

CASES = {
    "digging_pid": ("digging", dict(controller="pid")),
    "digging_none": ("digging", dict(controller="none")),
    "digging_force": ("digging", dict(controller="pid", actuator="force")),
    "digging_masses_leaks": ("digging", dict(controller="pid", model_error=(1.2, 0.9, 1.1),
                                             hold_time=0.5,
                                             hydraulics={"valve_leakage_m3pspa": 3e-12})),
    "levelling_table1": ("levelling", dict(controller="paper_table1", plant_step=5e-4)),
    "levelling_no_friction": ("levelling", dict(controller="pid", friction=False,
                                                sample_time=0.004)),
}
"""name: (plan, simulate options). No payload or soil: the planned load changes their feedforward;
no case where a make-up valve opens (its gain is changed)."""


def plans(machine) -> dict[str, JointTrajectory]:
    return {"digging": through(machine, DIGGING_POSES, duration=4.0),
            "levelling": through(machine, LEVELLING_POSES, duration=3.2)}


def main(cases: list[str]) -> None:
    machine = MachineCatalog().get("boreks2201")
    arrays = {}
    if cases:
        with np.load(FIXTURE) as data:
            arrays = dict(data)
    else:
        for name, joints in plans(machine).items():
            keep = np.unique(np.append(np.arange(0, joints.t.size, PLAN_STRIDE),
                                       joints.t.size - 1))
            for field in ("t", "q", "qd", "qdd", "qddd"):
                arrays[f"plan_{name}_{field}"] = getattr(joints, field)[keep]
    for case, (plan_name, options) in CASES.items():
        if cases and case not in cases:
            continue
        joints = JointTrajectory(*(arrays[f"plan_{plan_name}_{f}"]
                                   for f in ("t", "q", "qd", "qdd", "qddd")))
        result = simulate(machine, joints, **options)
        c = result.cylinders
        arrays[f"{case}_q"] = result.joints.actual[::STRIDE]
        arrays[f"{case}_rod_speed"] = c.velocity_actual[::STRIDE]
        arrays[f"{case}_pressure"] = np.concatenate([c.pressure_piston, c.pressure_rod],
                                                    axis=1)[::STRIDE]
        arrays[f"{case}_command"] = c.command[::STRIDE]
        arrays[f"{case}_relief"] = result.summary.relief_opened
        arrays[f"{case}_saturated"] = result.summary.valve_saturated_fraction
        print(case, result.summary.tip_max_abs_error_x, result.summary.real_time_factor,
              np.minimum(c.pressure_piston, c.pressure_rod).min())
    FIXTURE.parent.mkdir(exist_ok=True)
    np.savez_compressed(FIXTURE, **arrays)
    print(FIXTURE, FIXTURE.stat().st_size, "bytes")


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
