"""Plans made with the machine's pump-flow limit, run on the flow-limited pump supply.

    python -m benchmarks.pump_supply

For ``paper-levelling`` and ``paper-digging``, an empty and a full bucket (450 kg), every method
planned with ``limits.use_machine_pump_flow`` (the pump's delivery less the circuit's leaks from
the supply) and the load, then simulated through ``/simulate`` (in process) on ``supply: "pump"``
with that load, the controller planning for it: tip peak error x / y, whether a valve saturated
or a relief opened, and the lowest supply pressure. The last rows plan TOPP-RA to the whole
delivery (``max_pump_flow`` = ``pump_flow_m3ps``), as ``use_machine_pump_flow`` did before.
On a loaded machine give the planners time: ``BACKHOE_PLAN_BUDGET_S=300`` (durations and errors,
not timings, are what it prints).
"""

from __future__ import annotations

import numpy as np
from fastapi.testclient import TestClient

from planning.machine.catalog import MachineCatalog
from planning.planners import plan as run_planner
from service.app import create_app
from service.settings import Settings

METHODS = ("quintic", "lspb", "toppra", "min_jerk", "jerk_limited")
SCENARIOS = ("paper-levelling", "paper-digging")
PAYLOADS = (0.0, 450.0)


def _lowest_supply_pressure(machine, scenario, method, limits, payload) -> float:
    """The simulated supply pressure's minimum (Pa), from the library (not in the answer)."""
    from application.convert import plan_problem
    from application.schemas.plan import PlanRequest
    from application.settings import ApplicationSettings
    from planning.dynamics.load import Load
    from planning.simulation.closed_loop import simulate

    body = PlanRequest.model_validate({"scenario": scenario, "method": method,
                                       "limits": limits})
    problem = plan_problem(body, machine, ApplicationSettings.from_environment(),
                           Load.of(machine, payload, None, field=""))
    result = simulate(machine, run_planner(problem, method).joints, payload_kg=payload,
                      supply="pump")
    return float(np.min(result.supply_pressure))


def main() -> None:
    client = TestClient(create_app(Settings.from_environment(log_level="warning")))
    machine = MachineCatalog().get("boreks2201")
    print("| scenario | payload (kg) | method | pump flow planned (m^3/s) | T (s) | tip peak error "
          "x / y (mm) | saturated or relief | lowest supply pressure (MPa) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    rows = [(s, p, m, {"use_machine_pump_flow": True}) for s in SCENARIOS for p in PAYLOADS
            for m in METHODS]
    rows += [(s, 450.0, "toppra", {"max_pump_flow": machine.extras["pump_flow_m3ps"]})
             for s in SCENARIOS]
    for scenario, payload, method, limits in rows:
        plan = {"scenario": scenario, "method": method, "limits": limits}
        planned = client.post("/plan", json={**plan, "load": {"payload": payload}}).json()
        answer = client.post("/simulate", json={"plan": plan, "payload": payload,
                                                "supply": "pump"})
        if answer.status_code != 200:
            print(f"| {scenario} | {payload:g} | {method} | | | {answer.status_code}: "
                  f"{answer.json()['error']['message'][:60]} | | |")
            continue
        s = answer.json()["summary"]
        low = _lowest_supply_pressure(machine, scenario, method, limits, payload)
        print(f"| {scenario} | {payload:g} | {method} | {planned['summary']['max_pump_flow']:.4e} "
              f"| {planned['summary']['duration']:.3f} | {1e3 * s['tip_max_abs_error_x']:.1f} / "
              f"{1e3 * s['tip_max_abs_error_y']:.1f} | {'yes' if s['saturated'] else 'no'} | "
              f"{low / 1e6:.2f} |", flush=True)


if __name__ == "__main__":
    main()
