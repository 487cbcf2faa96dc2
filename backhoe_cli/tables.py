"""Plain-text summary tables of plans and simulations from their typed answers (SI units, errors
in mm, forces in kN)."""

from __future__ import annotations

from collections.abc import Sequence

from application.schemas.plan import PlanSummary
from application.schemas.simulate import SimulationSummarySchema
from planning.machine.model import JOINTS


def render(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """Columns padded to their widest cell: the first left-aligned, the others right-aligned."""
    widths = [max(len(str(row[i])) for row in [header, *rows]) for i in range(len(header))]

    def line(cells):
        return "  ".join(str(c).ljust(w) if i == 0 else str(c).rjust(w)
                         for i, (c, w) in enumerate(zip(cells, widths))).rstrip()

    rule = "  ".join("-" * w for w in widths)
    return "\n".join([line(header), rule, *(line(row) for row in rows)])


def _number(value, digits: int = 4) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def plan_table(results: dict[str, PlanSummary | str], title: str) -> str:
    """One column per method: duration and shortest duration (s), sample count, peak rod speed
    (m/s) and acceleration (m/s^2) per cylinder beside the limit, largest path error (m).

    ``results`` maps a method to its answer's typed summary, or to the one-line error it failed
    with.
    """
    plans = [r for r in results.values() if isinstance(r, PlanSummary)]
    limits = plans[0].cylinders if plans else None

    def row(label, limit, cell):
        return [label, limit, *(cell(r) if isinstance(r, PlanSummary) else "failed"
                                for r in results.values())]

    rows = [row("duration (s)", "", lambda s: _number(s.duration)),
            row("shortest duration (s)", "", lambda s: _number(s.shortest_duration)),
            row("samples", "", lambda s: str(s.sample_count))]
    for quantity, unit in (("speed", "m/s"), ("acceleration", "m/s^2")):
        for name in JOINTS:
            limit = _number(getattr(getattr(limits, name), f"max_{quantity}"), 3) if limits else ""
            rows.append(row(f"{name} rod peak {quantity} ({unit})", limit,
                            lambda s, n=name, q=quantity:
                            _number(getattr(getattr(s.cylinders, n), f"peak_{q}"))))
    # Direction limits tighter than the speed limit get rows of their own: they may bind.
    for direction in ("extend", "retract"):
        for name in JOINTS if limits else ():
            cylinder = getattr(limits, name)
            limit = getattr(cylinder, f"max_{direction}_speed")
            if limit < cylinder.max_speed:
                rows.append(row(f"{name} rod peak {direction} speed (m/s)", _number(limit, 3),
                                lambda s, n=name, d=direction:
                                _number(getattr(getattr(s.cylinders, n), f"peak_{d}_speed"))))
    rows.append(row("max path error (m)", "",
                    lambda s: "-" if s.max_path_error is None else f"{s.max_path_error:.2e}"))
    text = f"{title}\n{render(['', 'limit', *results], rows)}"
    failures = [f"{m} failed: {r}" for m, r in results.items() if isinstance(r, str)]
    return "\n".join([text, *failures])


def simulation_table(summary: SimulationSummarySchema, title: str) -> str:
    """Per cylinder: largest and RMS rod error (mm), peak force (kN), valve saturation; then the
    tip's largest error in x and y (mm) and the real-time factor, from a simulation's typed
    summary."""
    rows = [[name, f"{c.max_abs_error * 1e3:.2f}", f"{c.rms_error * 1e3:.2f}",
             f"{c.peak_force / 1e3:.1f}", "yes" if c.valve_saturated else "no"]
            for name, c in ((n, getattr(summary.cylinders, n)) for n in JOINTS)]
    table = render(["cylinder", "max rod error (mm)", "rms rod error (mm)", "peak force (kN)",
                    "valve saturated"], rows)
    s = summary
    tip = (f"tip max error: x {s.tip_max_abs_error_x * 1e3:.2f} mm, "
           f"y {s.tip_max_abs_error_y * 1e3:.2f} mm "
           f"(rms x {s.tip_rms_error_x * 1e3:.2f} mm, y {s.tip_rms_error_y * 1e3:.2f} mm)")
    timing = (f"simulated {s.simulated_time:.3f} s in {s.wall_time:.3f} s: "
              f"real-time factor {s.real_time_factor:.1f}")
    heading = f"{title}\ncontroller {s.controller}, actuator {s.actuator}"
    return f"{heading}\n{table}\n{tip}\n{timing}"
