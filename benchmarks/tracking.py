"""Tracking on the dynamic model: the paper's presets with and without PID, loads, model error.

    python -m benchmarks.tracking

Through `/simulate` (in process): for `paper-digging` and `paper-levelling` (quintic plans at
their shortest durations), the peak rod tracking error of each cylinder and the tip's peak error
in x and y, for feedforward only, the tuned PID and the paper's Table 1 gains, then with a full
bucket (450 kg), soil category II, and plant masses 30 % above the controller's; last, the
plant's valve and seal leaks three times the machine file's (the controller's model has none). The paper's
figures (Sections 7-8, Table 1, its own plans on its Simscape model) are printed beside them.
"""

from __future__ import annotations

import dataclasses

from fastapi.testclient import TestClient

from service.app import create_app
from service.settings import Settings

PAPER = {  # rod peak errors (mm) boom/stick/bucket without PID; tip x/y with PID (Table 1)
    "paper-digging": ("1.3 / 6 / 2.2", "stick 3", "15 / 6"),
    "paper-levelling": ("- / 7 / -", "stick 3", "10 / 5"),
}
CASES = [
    ("feedforward only", {"controller": {"kind": "none"}}),
    ("PID, tuned", {"controller": {"kind": "pid"}}),
    ("PID, paper Table 1", {"controller": {"kind": "pid", "gains": "paper_table1"}}),
    ("PID, 450 kg payload", {"controller": {"kind": "pid"}, "payload": 450}),
    ("PID, soil II", {"controller": {"kind": "pid"}, "soil": {"category": "II"}}),
    ("PID, masses +30 %", {"controller": {"kind": "pid"}, "model_error": 1.3}),
]


def main() -> None:
    client = TestClient(create_app(dataclasses.replace(Settings.from_environment(),
                                                       log_level="warning")))
    print(f"{'scenario':16s} {'case':22s} {'rod peak error boom/stick/bucket (mm)':>38s} "
          f"{'tip peak x / y (mm)':>20s} {'saturated':>9s} {'x real time':>11s}")
    for scenario in ("paper-digging", "paper-levelling"):
        for name, extra in CASES:
            response = client.post("/simulate", json={"plan": {"scenario": scenario}, **extra})
            response.raise_for_status()
            s = response.json()["summary"]
            rods = " / ".join(f"{s['cylinders'][c]['max_abs_error'] * 1e3:.2f}"
                              for c in ("boom", "stick", "bucket"))
            tip = f"{s['tip_max_abs_error_x'] * 1e3:.1f} / {s['tip_max_abs_error_y'] * 1e3:.1f}"
            print(f"{scenario:16s} {name:22s} {rods:>38s} {tip:>20s} {str(s['saturated']):>9s} "
                  f"{s['real_time_factor']:11.0f}")
        without, with_pid, tip = PAPER[scenario]
        print(f"{scenario:16s} {'paper (its own plans)':22s} {without + ' -> ' + with_pid:>38s} "
              f"{tip:>20s}")


def leak_sensitivity() -> None:
    """The plant's leaks three times the machine file's (the controller's model has none)."""
    from planning.machine.catalog import MachineCatalog
    from planning.planners import plan
    from planning.simulation.closed_loop import simulate
    from service.convert import plan_problem, with_scenario
    from service.schemas.plan import PlanRequest

    settings = Settings.from_environment()
    machine = MachineCatalog(settings.models_dir).get(settings.default_machine)
    leaks = {key: 3 * machine.extras[key] for key in ("valve_leakage_m3pspa",
                                                  "cylinder_leakage_m3pspa")}
    for scenario in ("paper-digging", "paper-levelling"):
        request = with_scenario(PlanRequest.model_validate({"scenario": scenario}))
        planned = plan(plan_problem(request, machine, settings), request.method)
        s = simulate(machine, planned.joints, hydraulics=leaks).summary
        rods = " / ".join(f"{e * 1e3:.2f}" for e in s.max_abs_error)
        tip = f"{s.tip_max_abs_error_x * 1e3:.1f} / {s.tip_max_abs_error_y * 1e3:.1f}"
        print(f"{scenario:16s} {'PID, plant leaks x3':22s} {rods:>38s} {tip:>20s} "
              f"{str(s.saturated):>9s}")


if __name__ == "__main__":
    main()
    leak_sensitivity()
