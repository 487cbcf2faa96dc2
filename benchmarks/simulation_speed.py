"""How fast ``planning.simulation.simulate`` runs against real time, on this machine.

    python -m benchmarks.simulation_speed [--runs 7]

For each case (a quintic plan of 3-5 s, controller, actuator, load) prints the median wall time
of the full ``simulate`` call over ``--runs`` runs (after one warm-up), its real-time factor
(simulated seconds per wall second), the compiled closed loop's share of it (``loop``: plant
steps, valves, PID; the rest is setting up the plant and the feedforward and assembling the
result), and the bare Pinocchio loop beside it: the same number of ``pin.aba`` calls, one per
plant step, in a Python loop (what a step calling Pinocchio from Python cannot beat).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pinocchio as pin

from planning.kinematics.tip import joints_for_tip
from planning.machine.catalog import MachineCatalog
from planning.planners import plan
from planning.planners.problem import JointPath, PlanProblem, RodLimits
from planning.simulation import closed_loop, simulate
from planning.simulation.multibody import build_model
from benchmarks.timing import timed


DIGGING_POSES = [(4.3, -0.9, -60), (3.6, -1.55, -95), (2.8, -1.6, -140), (2.3, -1.0, -190)]
LEVELLING_POSES = [(x, -1.15, -80) for x in np.linspace(4.2, 2.2, 5)]
"""Tip poses (x m, y m, bucket angle deg) the digging-like and levelling-like plans pass."""


def through(machine, poses, duration=None):
    """The quintic plan's joints through tip ``poses`` (x, y m, angle deg), kinematic limits."""
    poses = np.array(poses, dtype=float)
    poses[:, 2] = np.radians(poses[:, 2])
    problem = PlanProblem(machine, JointPath(joints_for_tip(machine, poses)),
                          RodLimits.of(machine), duration=duration)
    return plan(problem, "quintic").joints


def plans(machine):
    """Digging-like (stretched to 4 s) and levelling-like (its shortest, ~3 s) quintic plans."""
    return {"digging 4 s": through(machine, DIGGING_POSES, duration=4.0),
            "levelling 3 s": through(machine, LEVELLING_POSES)}


CASES = [
    ("digging 4 s", dict(controller="pid")),
    ("digging 4 s", dict(controller="none")),
    ("digging 4 s", dict(controller="pid", soil="I", payload_kg=200.0)),
    ("digging 4 s", dict(controller="pid", supply="pump")),
    ("digging 4 s", dict(controller="pid", actuator="force")),
    ("levelling 3 s", dict(controller="pid")),
    ("levelling 3 s", dict(controller="pid", plant_step=5e-4)),
]


def median_wall(call, runs: int) -> float:
    """Median wall time (s) of ``runs`` calls after a warm-up."""
    return statistics.median(timed(call, runs))


def aba_floor(model: pin.Model, q: np.ndarray, steps: int, runs: int) -> float:
    """Median wall time (s) of ``steps`` ABA calls on configurations along a plan."""
    data = model.createData()
    rows = q[np.linspace(0, len(q) - 1, steps).astype(int)]
    v, tau = np.zeros(3), np.zeros(3)

    def call():
        for row in rows:
            pin.aba(model, data, row, v, tau)

    return median_wall(call, runs)


def loop_share(machine, joints, options, runs: int) -> float:
    """Median wall time (s) of the compiled closed loop alone (``closed_loop._closed_loop``),
    timed by wrapping it inside ``simulate`` calls."""
    spent = []
    inner = closed_loop._closed_loop

    def timed_loop(*args):
        start = time.perf_counter()
        out = inner(*args)
        spent.append(time.perf_counter() - start)
        return out

    closed_loop._closed_loop = timed_loop
    try:
        for _ in range(runs + 1):
            simulate(machine, joints, **options)
    finally:
        closed_loop._closed_loop = inner
    return statistics.median(spent[1:])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--machine", default="boreks2201")
    args = parser.parse_args()
    machine = MachineCatalog().get(args.machine)
    trajectories = plans(machine)
    model = build_model(machine)
    print(f"{'case':15s} {'options':42s} {'sim (s)':>7s} {'steps':>6s} {'wall (ms)':>9s} "
          f"{'x real time':>11s} {'loop (ms)':>9s} {'loop x rt':>9s} {'aba loop (ms)':>13s} "
          f"{'aba x rt':>8s}")
    for name, options in CASES:
        joints = trajectories[name]
        result = simulate(machine, joints, **options)
        steps = result.summary.plant_steps
        simulated = result.summary.simulated_time_s
        wall = median_wall(lambda: simulate(machine, joints, **options), args.runs)
        loop = loop_share(machine, joints, options, args.runs)
        floor = aba_floor(model, joints.q, steps, args.runs)
        label = ", ".join(f"{k}={v}" for k, v in options.items())
        print(f"{name:15s} {label:42s} {simulated:7.3f} {steps:6d} {wall * 1e3:9.1f} "
              f"{simulated / wall:11.0f} {loop * 1e3:9.2f} {simulated / loop:9.0f} "
              f"{floor * 1e3:13.2f} {simulated / floor:8.0f}")


if __name__ == "__main__":
    main()
