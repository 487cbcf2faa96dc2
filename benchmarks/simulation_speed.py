"""How fast ``planning.simulation.simulate`` runs against real time, on this machine.

    python -m benchmarks.simulation_speed [--runs 7]

For each case (a quintic plan of 3-5 s, controller, actuator, load) prints the median wall time
of the full ``simulate`` call over ``--runs`` runs (after one warm-up), its real-time factor
(simulated seconds per wall second; median and best), the compiled closed loop's share of it
(``loop``: plant steps, valves, PID; the rest is setting up the plant and the feedforward and
assembling the result), and the bare Pinocchio loop beside it: the same number of ``pin.aba``
calls, one per plant step, in a Python loop (what a step calling Pinocchio from Python cannot
beat), timed alternately with ``simulate`` so that both see the same load; ``sim/aba speed`` is
the median over the runs of the simulation's speed over that loop's.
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


def aba_loop(model: pin.Model, q: np.ndarray, steps: int):
    """A call making ``steps`` ABA calls on configurations along a plan, in a Python loop."""
    data = model.createData()
    rows = q[np.linspace(0, len(q) - 1, steps).astype(int)]
    v, tau = np.zeros(3), np.zeros(3)

    def call():
        for row in rows:
            pin.aba(model, data, row, v, tau)

    return call


def side_by_side(first, second, runs: int) -> tuple[list[float], list[float]]:
    """Wall times (s) of ``first`` and ``second`` called alternately ``runs`` times each after a
    warm-up of both, so that both see the same load of a shared machine."""
    first(), second()
    a, b = [], []
    for _ in range(runs):
        a += timed(first, 1)
        b += timed(second, 1)
    return a, b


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
          f"{'x real time':>11s} {'best x rt':>9s} {'loop (ms)':>9s} {'loop x rt':>9s} "
          f"{'aba loop (ms)':>13s} {'aba x rt':>8s} {'sim/aba speed':>13s}")
    for name, options in CASES:
        joints = trajectories[name]
        result = simulate(machine, joints, **options)
        steps = result.summary.plant_steps
        simulated = result.summary.simulated_time_s
        walls, floors = side_by_side(lambda: simulate(machine, joints, **options),
                                     aba_loop(model, joints.q, steps), args.runs)
        wall, floor = statistics.median(walls), statistics.median(floors)
        ratio = statistics.median(f / w for w, f in zip(walls, floors))
        loop = loop_share(machine, joints, options, args.runs)
        label = ", ".join(f"{k}={v}" for k, v in options.items())
        print(f"{name:15s} {label:42s} {simulated:7.3f} {steps:6d} {wall * 1e3:9.1f} "
              f"{simulated / wall:11.0f} {simulated / min(walls):9.0f} {loop * 1e3:9.2f} "
              f"{simulated / loop:9.0f} {floor * 1e3:13.2f} {simulated / floor:8.0f} "
              f"{ratio:13.2f}")


if __name__ == "__main__":
    main()
