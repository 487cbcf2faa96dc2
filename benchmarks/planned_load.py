"""Tracking with the planned load: paper-digging at its shortest duration and stretched 3x,
soils none / I / II / III and payloads 0 / 200 / 450 kg, each simulated with the load the
controller's feedforward plans for (the default: the simulated payload and soil).

    python -m benchmarks.planned_load

Prints a markdown table: duration (s), soil, payload (kg), tip peak error x / y (mm), the
fraction of samples with each valve saturated (boom / stick / bucket), whether a port relief
opened. The plans are kinematic (the planner does not know the load yet): a stretched duration
stands in for a load-aware one.
"""

from planning.machine.catalog import MachineCatalog
from planning.planners import plan as run_planner
from planning.simulation import simulate
from service.convert import plan_problem, with_scenario
from service.schemas.plan import PlanRequest
from planning.errors import InvalidProblem
from service.settings import Settings


def main() -> None:
    settings = Settings.from_environment()
    m = MachineCatalog(settings.models_dir).get(settings.default_machine)
    r = with_scenario(PlanRequest.model_validate({"scenario": "paper-digging"}))
    base = run_planner(plan_problem(r, m, settings), r.method)
    for scale in (1, 3):
        r = with_scenario(PlanRequest.model_validate({"scenario": "paper-digging", "duration": base.joints.duration * scale}))
        p = run_planner(plan_problem(r, m, settings), r.method).joints
        for soil in (None, "I", "II", "III"):
            for pay in (0.0, 200.0, 450.0):
                try:
                    s = simulate(m, p, soil=soil, payload_kg=pay).summary
                    print(f"| {p.duration:.2f} | {soil or 'none'} | {pay:.0f} | {s.tip_max_abs_error_x*1e3:.1f} / {s.tip_max_abs_error_y*1e3:.1f} | {' / '.join(f'{v:.2f}' for v in s.valve_saturated_fraction)} | {'yes' if s.relief_opened.any() else 'no'} |", flush=True)
                except InvalidProblem:   # the run diverged
                    print(f"| {p.duration:.2f} | {soil or 'none'} | {pay:.0f} | diverged | | |", flush=True)


if __name__ == "__main__":
    main()
