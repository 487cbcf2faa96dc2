"""Tracking on the dynamic model: the paper's presets with and without PID, loads, model error.

    python -m benchmarks.tracking            # the presets' cases, then the load matrix
    python -m benchmarks.tracking --loads    # the load matrix only

The load matrix: `paper-digging` for soils none / I / II / III and payloads 0 / 200 / 450 kg,
each planned for that load (the plan's load defaults to the simulation's, so the planner is
load-aware and the controller's feedforward knows the load), and the same simulation whose plan
states an empty bucket and no soil (what the controller plans for when it does not know the
load): duration, tip peak error x / y, valves saturated, port relief opened; a 422 where no
speed makes the path feasible for the load.

Through `/simulate` (in process): for `paper-digging` and `paper-levelling` (quintic plans at
their shortest durations), the peak rod tracking error of each cylinder and the tip's peak error
in x and y, for feedforward only, the tuned PID and the paper's Table 1 gains, then with a full
bucket (450 kg), soil category II, and plant masses 30 % above the controller's; last, the
plant's valve and seal leaks three times the machine file's (the controller's model has the machine
file's). The paper's
figures (Sections 7-8, Table 1, its own plans on its Simscape model) are printed beside them.
"""

from __future__ import annotations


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


def _client() -> TestClient:
    return TestClient(create_app(Settings.from_environment(log_level="warning")))


def load_matrix(client: TestClient) -> None:
    """The load matrix of the module notes, as a markdown table."""
    print("| soil | payload (kg) | controller plans for | duration (s) | tip peak x / y (mm) | "
          "saturated boom/stick/bucket | relief opened |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for soil in (None, "I", "II", "III"):
        for payload in (0, 200, 450):
            for unaware in (False, True):
                body = {"plan": {"scenario": "paper-digging"}, "payload": payload}
                if soil:
                    body["soil"] = {"category": soil}
                if unaware:
                    body["plan"]["load"] = {"payload": 0}
                planned = "empty, no soil" if unaware else "the load"
                response = client.post("/simulate", json=body)
                if response.status_code != 200:
                    message = response.json()["error"]["message"]
                    print(f"| {soil or 'none'} | {payload} | {planned} | "
                          f"{response.status_code}: {message[:70]} | | | |")
                    break
                answer = response.json()
                s = answer["summary"]
                saturated = "/".join("yes" if s["cylinders"][c]["valve_saturated"] else "no"
                                     for c in ("boom", "stick", "bucket"))
                relief = any(s["cylinders"][c]["relief_opened"] for c in s["cylinders"])
                print(f"| {soil or 'none'} | {payload} | {planned} | {answer['t'][-1]:.2f} | "
                      f"{s['tip_max_abs_error_x'] * 1e3:.3f} / "
                      f"{s['tip_max_abs_error_y'] * 1e3:.3f} | {saturated} | "
                      f"{'yes' if relief else 'no'} |", flush=True)


def main() -> None:
    client = _client()
    print(f"{'scenario':16s} {'case':22s} {'rod peak error boom/stick/bucket (mm)':>38s} "
          f"{'tip peak x / y (mm)':>20s} {'saturated':>9s} {'x real time':>11s}")
    for scenario in ("paper-digging", "paper-levelling"):
        for name, extra in CASES:
            response = client.post("/simulate", json={"plan": {"scenario": scenario}, **extra})
            if response.status_code != 200:
                print(f"{scenario:16s} {name:22s} {response.status_code}: "
                      f"{response.json()['error']['message'][:90]}")
                continue
            s = response.json()["summary"]
            rods = " / ".join(f"{s['cylinders'][c]['max_abs_error'] * 1e3:.4f}"
                              for c in ("boom", "stick", "bucket"))
            tip = f"{s['tip_max_abs_error_x'] * 1e3:.3f} / {s['tip_max_abs_error_y'] * 1e3:.3f}"
            print(f"{scenario:16s} {name:22s} {rods:>38s} {tip:>20s} {str(s['saturated']):>9s} "
                  f"{s['real_time_factor']:11.0f}")
        without, with_pid, tip = PAPER[scenario]
        print(f"{scenario:16s} {'paper (its own plans)':22s} {without + ' -> ' + with_pid:>38s} "
              f"{tip:>20s}")


def leak_sensitivity() -> None:
    """The plant's leaks three times the machine file's (the controller's model has the machine
    file's)."""
    from planning.machine.catalog import MachineCatalog
    from planning.planners import plan
    from planning.simulation.closed_loop import simulate
    from application.convert import plan_problem
    from application.schemas.plan import PlanRequest

    settings = Settings.from_environment()
    machine = MachineCatalog(settings.models_dir).get(settings.default_machine)
    leaks = {key: 3 * machine.extras[key] for key in ("valve_leakage_m3pspa",
                                                  "cylinder_leakage_m3pspa")}
    for scenario in ("paper-digging", "paper-levelling"):
        request = PlanRequest.model_validate({"scenario": scenario})
        planned = plan(plan_problem(request, machine, settings), request.method)
        s = simulate(machine, planned.joints, hydraulics=leaks).summary
        rods = " / ".join(f"{e * 1e3:.4f}" for e in s.max_abs_error)
        tip = f"{s.tip_max_abs_error_x * 1e3:.3f} / {s.tip_max_abs_error_y * 1e3:.3f}"
        print(f"{scenario:16s} {'PID, plant leaks x3':22s} {rods:>38s} {tip:>20s} "
              f"{str(s.saturated):>9s}")


if __name__ == "__main__":
    import sys

    if "--loads" not in sys.argv:
        main()
        leak_sensitivity()
    load_matrix(_client())
