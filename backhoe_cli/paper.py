"""The paper's figures for our model: which data each needs, computed once, drawn, written.

Digging (Figs. 5-9) and levelling (Figs. 10-14) use the scenarios ``paper-digging`` and
``paper-levelling`` with the method each scenario sets (the quintic (21) for both), at their
shortest durations, simulated on the hydraulic model with the tuned PID (``{"kind": "pid"}``).
``methods_<path>.png`` plans the same path with every requested method.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from backhoe_cli.errors import CliError, describe
from backhoe_cli.progress import Progress
from planning.errors import PlanningError

PATHS = {"digging": "paper-digging", "levelling": "paper-levelling"}
SETTLE_S = 1.0
"""s simulated past each plan's end, holding its last pose, so the error figures show settling."""
"""Figure path name -> scenario."""

ROD_FIGURES = (("displacement", "rod_displacement", "rod displacements"),
               ("velocity", "rod_velocity", "rod velocities"),
               ("acceleration", "rod_acceleration", "rod accelerations"),
               ("rod_error", "rod_tracking_error", "rod tracking errors"),
               ("tip_error", "tip_error", "tooth tip errors"))
"""kind, file stem, title words of Figs. 5-9 (digging) and 10-14 (levelling), in order."""


@dataclass(frozen=True)
class Spec:
    file: str           # PNG file name
    kind: str           # displacement, velocity, acceleration, rod_error, tip_error, paths, methods
    path: str | None    # digging, levelling, or None (both)
    paper: str          # the paper's figure it reproduces ("" for our own)
    words: str          # what it shows, for the title

    def needs(self) -> list[tuple[str, str]]:
        """The data it is drawn from: ("plan" | "simulation" | "methods", path)."""
        if self.kind == "paths":
            return [("plan", path) for path in PATHS]
        if self.kind == "methods":
            return [("methods", self.path)]
        needs = {"displacement": ["plan", "simulation"], "velocity": ["plan"],
                 "acceleration": ["plan"], "rod_error": ["plan", "simulation"],
                 "tip_error": ["plan", "simulation"]}[self.kind]
        return [(need, self.path) for need in needs]


def _registry() -> dict[str, Spec]:
    figures = {"fig04": Spec("fig04_paths.png", "paths", None, "Fig. 4", "tooth paths")}
    for path, first in (("digging", 5), ("levelling", 10)):
        for offset, (kind, stem, words) in enumerate(ROD_FIGURES):
            number = first + offset
            figures[f"fig{number:02d}"] = Spec(f"fig{number:02d}_{path}_{stem}.png", kind, path,
                                               f"Fig. {number}", words)
    for path in PATHS:
        figures[f"methods_{path}"] = Spec(f"methods_{path}.png", "methods", path, "",
                                          "rod velocity and acceleration by method")
    return figures


FIGURES = _registry()
"""Figure name (fig04 ... fig14, methods_digging, methods_levelling) -> Spec."""


def selected(only: str | None) -> list[str]:
    """Figure names from ``--only`` (comma-separated names or file names; all when None)."""
    if only is None:
        return list(FIGURES)
    by_file = {spec.file: name for name, spec in FIGURES.items()}
    names = []
    for item in (part.strip() for part in only.split(",") if part.strip()):
        name = by_file.get(item, item)
        if name not in FIGURES:
            raise CliError(f"--only: unknown figure {item} (limit one of {', '.join(FIGURES)})")
        names.append(name)
    return list(dict.fromkeys(names))


class Data:
    """Plans and simulations computed once each, announcing every step on ``progress``."""

    def __init__(self, methods: list[str], sample_time: float, progress: Progress) -> None:
        self.methods, self.sample_time, self.progress = methods, sample_time, progress
        self._cache: dict[tuple[str, str], object] = {}

    @staticmethod
    def steps(need: tuple[str, str], methods: list[str]) -> int:
        return len(methods) if need[0] == "methods" else 1

    def get(self, need: tuple[str, str]):
        if need not in self._cache:
            self._cache[need] = getattr(self, f"_{need[0]}")(need[1])
        return self._cache[need]

    def method(self, path: str) -> str:
        """The method the path's scenario sets (what the paper figures use)."""
        from application.schemas.plan import PlanRequest

        return PlanRequest.model_validate(self._plan_body(path)).method

    def _plan_body(self, path: str, method: str | None = None) -> dict:
        # planned as the paper plans, under the rod limits alone (kinematic)
        body = {"scenario": PATHS[path], "sample_time": self.sample_time,
                "limits": {"dynamics": False}}
        return {**body, "method": method} if method else body

    def _plan(self, path: str) -> dict:
        from backhoe_cli import engine
        from application.schemas.plan import PlanRequest

        self.progress.step(f"planning {PATHS[path]} (the scenario's method)")
        return engine.plan(PlanRequest.model_validate(self._plan_body(path)))

    def _simulation(self, path: str) -> dict:
        from backhoe_cli import engine
        from application.schemas.simulate import SimulateRequest

        self.progress.step(f"simulating {PATHS[path]} (tuned PID, {SETTLE_S:g} s held after)")
        return engine.simulate(SimulateRequest.model_validate(
            {"plan": self._plan_body(path), "controller": {"kind": "pid"},
             "hold_time": SETTLE_S}))

    def _methods(self, path: str) -> dict[str, dict]:
        from backhoe_cli import engine
        from application.schemas.plan import PlanRequest

        plans = {}
        for method in self.methods:
            self.progress.step(f"planning {PATHS[path]} with {method}")
            try:
                plans[method] = engine.plan(PlanRequest.model_validate(
                    self._plan_body(path, method)))
            except PlanningError as exc:
                print(f"  {method} left out: {describe(exc)}", file=sys.stderr)
        if not plans:
            raise CliError(f"no method could plan {PATHS[path]}")
        return plans


def _controller(name: str) -> str:
    """``pid:tuned`` -> ``tuned PID``; ``none`` -> ``feedforward only``."""
    kind, _, gains = name.partition(":")
    return f"{gains} PID" if kind == "pid" else "feedforward only"


def _draw(spec: Spec, data: Data):
    from application.answers import plan_answer, simulation_answer
    from backhoe_cli import engine, figures

    if spec.kind == "paths":
        plans = {f"({'ab'[i]}) {path}": data.get(("plan", path)) for i, path in enumerate(PATHS)}
        return figures.paths_figure(engine.machine(next(iter(plans.values()))["machine"]), plans,
                                    f"{spec.paper} (our model): requested tooth paths in the "
                                    f"arm's reach (grey)")
    if spec.kind == "methods":
        plans = data.get(("methods", spec.path))
        return figures.methods_figure(plans, f"{PATHS[spec.path]}: rod velocity and acceleration"
                                             f" by method, each at its shortest duration")
    if spec.kind in ("rod_error", "tip_error"):
        simulation = data.get(("simulation", spec.path))
        s = simulation_answer(simulation).summary
        title = (f"{spec.paper} (our model): {spec.words}, {spec.path} ({data.method(spec.path)}"
                 f", {_controller(s.controller)}, {s.actuator})")
        draw = figures.rod_error_figure if spec.kind == "rod_error" else figures.tip_error_figure
        return draw(simulation, title,
                    plan_answer(data.get(("plan", spec.path))).summary.duration)
    plan = data.get(("plan", spec.path))
    simulation = data.get(("simulation", spec.path)) if spec.kind == "displacement" else None
    s = plan_answer(plan).summary
    title = (f"{spec.paper} (our model): {spec.words}, {spec.path} "
             f"({s.method}, T = {s.duration:.2f} s)")
    return figures.rod_figure(plan, simulation, spec.kind, title)


def run(out: str, names: list[str], methods: list[str], sample_time: float,
        dpi: int = 100) -> list[Path]:
    """Compute what ``names`` need, draw them and write the PNGs into ``out``; the paths
    written. Progress goes to stderr, one line per step."""
    folder = Path(out)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(f"--out {out}: cannot create the folder: {exc.strerror}") from None
    needs = list(dict.fromkeys(need for name in names for need in FIGURES[name].needs()))
    progress = Progress(sum(Data.steps(need, methods) for need in needs) + len(names))
    data = Data(methods, sample_time, progress)
    from backhoe_cli.figures import save

    written = []
    for name in names:
        spec = FIGURES[name]
        for need in spec.needs():
            data.get(need)
        progress.step(f"drawing {spec.file}")
        figure = _draw(spec, data)
        save(figure, folder / spec.file, dpi)
        written.append(folder / spec.file)
    progress.done(f"{len(written)} figures")
    return written
