"""Matplotlib figures of plans and simulations, laid out like the paper's Figs. 4-14.

Every function takes /plan or /simulate payloads (SI units) and returns a Figure; axes are in
s, m, m/s and m/s^2, tracking errors in mm. Agg backend only: nothing is displayed.
"""

from __future__ import annotations

import functools

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from planning.machine.model import JOINTS, Machine  # noqa: E402

PANELS = ("(a) boom", "(b) stick", "(c) bucket")
ROD = {  # quantity -> (axis label, plan key)
    "displacement": ("rod displacement L (m)", "displacement"),
    "velocity": ("rod velocity v (m/s)", "velocity"),
    "acceleration": ("rod acceleration a (m/s²)", "acceleration"),
}
PLAN_COLOUR, SIM_COLOUR, LIMIT_COLOUR = "tab:blue", "tab:orange", "tab:red"
METHOD_COLOURS = {"quintic": "tab:blue", "lspb": "tab:orange", "toppra": "tab:green",
                  "min_jerk": "tab:purple"}
STYLE = {"font.size": 9, "axes.titlesize": 9.5, "axes.grid": True, "grid.alpha": 0.3,
         "legend.fontsize": 8, "legend.framealpha": 0.8, "figure.titlesize": 11,
         "axes.spines.top": False, "axes.spines.right": False}


def _styled(draw):
    """Run a drawing function under the figures' rc style."""
    @functools.wraps(draw)
    def wrapper(*args, **kwargs):
        with plt.rc_context(STYLE):
            return draw(*args, **kwargs)
    return wrapper


def _figure(columns: int, rows: int = 1, height: float = 3.3, width: float = 4.0) -> tuple:
    figure = Figure(figsize=(width * columns, height * rows), layout="constrained")
    return figure, figure.subplots(rows, columns, squeeze=False)


def _title(figure: Figure, text: str) -> None:
    figure.suptitle(text, fontsize=11)


@_styled
def rod_figure(plan: dict, simulation: dict | None, quantity: str, title: str) -> Figure:
    """Rod displacement, velocity or acceleration of boom (a), stick (b), bucket (c) against
    time: the plan, and for displacements the simulated rod too; for velocity and acceleration
    the ±limits (dashed red)."""
    label, key = ROD[quantity]
    figure, axes = _figure(3)
    t = np.asarray(plan["t"])
    limits = plan["summary"]["cylinders"]
    for ax, name, panel in zip(axes[0], JOINTS, PANELS):
        values = np.asarray(plan["cylinders"][name][key])
        ax.plot(t, values, color=PLAN_COLOUR, lw=1.6, label="planned")
        if quantity == "displacement" and simulation is not None:
            ax.plot(simulation["t"], simulation["cylinders"][name]["actual"], color=SIM_COLOUR,
                    lw=1.2, ls="--", label="simulated")
            ax.set_title(f"{panel}: {values[0]:.3f} m at the start → {values[-1]:.3f} m at the "
                         "end")
        else:
            limit = limits[name]["max_speed" if quantity == "velocity" else "max_acceleration"]
            unit = "m/s" if quantity == "velocity" else "m/s²"
            for sign in (1, -1):
                ax.axhline(sign * limit, color=LIMIT_COLOUR, ls="--", lw=1,
                           label=f"±limit {limit:g} {unit}" if sign > 0 else None)
            ax.set_ylim(-1.15 * limit, 1.15 * limit)
            ax.set_title(f"{panel}: peak |{key[0]}| = {np.abs(values).max():.3f} {unit}")
        ax.set_xlabel("time t (s)")
        ax.set_ylabel(label)
        ax.set_xlim(t[0], t[-1])
    axes[0][0].legend(loc="best")
    _title(figure, title)
    return figure


def _error_panel(ax, t: np.ndarray, error: np.ndarray, plan_end: float | None, panel: str,
                 symbol: str, label: str) -> None:
    """One tracking-error panel (mm): the error, zero, and past ``plan_end`` (s) the hold, where
    the title also gives the error left at the end."""
    ax.plot(t, error, color=PLAN_COLOUR, lw=1.4)
    ax.axhline(0.0, color="0.4", lw=0.8)
    title = f"{panel}: max |{symbol}| = {np.abs(error).max():.2f} mm"
    if plan_end is not None and t[-1] > plan_end:
        ax.axvspan(plan_end, t[-1], color="0.92", zorder=0, label="holding the last pose")
        ax.axvline(plan_end, color="0.4", ls=":", lw=1.0)
        title += f"\n|{symbol}| = {abs(error[-1]):.2f} mm after {t[-1] - plan_end:.1f} s held"
    ax.set_title(title)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(label)
    ax.set_xlim(t[0], t[-1])


@_styled
def rod_error_figure(simulation: dict, title: str, plan_end: float | None = None) -> Figure:
    """Rod tracking errors (desired minus simulated displacement, mm) of the three cylinders;
    past ``plan_end`` (s), the settling while the last pose is held (shaded)."""
    figure, axes = _figure(3)
    t = np.asarray(simulation["t"])
    for ax, name, panel in zip(axes[0], JOINTS, PANELS):
        error = np.asarray(simulation["cylinders"][name]["error"]) * 1e3
        _error_panel(ax, t, error, plan_end, panel, "e", "rod tracking error e (mm)")
    if plan_end is not None and t[-1] > plan_end:
        axes[0][0].legend(loc="best")
    _title(figure, title)
    return figure


@_styled
def tip_error_figure(simulation: dict, title: str, plan_end: float | None = None) -> Figure:
    """The tooth tip's error (desired minus simulated, mm) in x (a) and y (b); past
    ``plan_end`` (s), the settling while the last pose is held (shaded)."""
    figure, axes = _figure(2, width=5.0)
    t = np.asarray(simulation["t"])
    for ax, axis, panel in zip(axes[0], ("x", "y"), ("(a) x-direction", "(b) y-direction")):
        error = np.asarray(simulation["tip"][f"error_{axis}"]) * 1e3
        _error_panel(ax, t, error, plan_end, panel, f"Δ{axis}", f"tip error Δ{axis} (mm)")
    if plan_end is not None and t[-1] > plan_end:
        axes[0][0].legend(loc="best")
    _title(figure, title)
    return figure


def _reach(machine: Machine, points: int = 70) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grid x, y (m) and a mask of where the tooth tip can be, over the whole joint range."""
    from planning.kinematics.tip import tip_pose

    axes = [np.linspace(low, high, points) for low, high in machine.joint_limits]
    q = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    tip = tip_pose(machine, q)
    reach = sum(machine.segment_lengths)
    edges = np.linspace(-reach, reach, 161)
    counts, xe, ye = np.histogram2d(tip[:, 0], tip[:, 1], bins=[edges, edges])
    return 0.5 * (xe[1:] + xe[:-1]), 0.5 * (ye[1:] + ye[:-1]), counts.T > 0


@_styled
def paths_figure(machine: Machine, plans: dict[str, dict], title: str) -> Figure:
    """Each planned tooth path (x, y in m, world frame at O1) in its own panel over the region the
    tip can reach, with the arm drawn at the start (solid) and the end (faded) of the path."""
    from planning.kinematics.pins import world_pins

    figure, axes = _figure(len(plans), height=4.2, width=4.1)
    gx, gy, mask = _reach(machine)
    ground = -machine.o1_height
    for ax, (label, plan) in zip(axes[0], plans.items()):
        ax.contourf(gx, gy, mask.astype(float), levels=[0.5, 1.5], colors=["0.88"])
        ax.contour(gx, gy, mask.astype(float), levels=[0.5], colors=["0.6"], linewidths=0.8)
        ax.axhline(ground, color="saddlebrown", lw=1.2)
        ax.text(gx[-1], ground - 0.15, "ground", color="saddlebrown", ha="right", va="top",
                fontsize=8)
        q = np.stack([plan["joints"][n]["angle"] for n in JOINTS], axis=1)[[0, -1]]
        pins = world_pins(machine, q)
        for k, alpha in ((0, 1.0), (1, 0.35)):
            chain = np.array([pins[p][k] for p in ("O1", "O2", "O3", "tip")])
            ax.plot(chain[:, 0], chain[:, 1], "-o", color="0.25", lw=2.2, ms=3, alpha=alpha,
                    label="arm at start / end" if k == 0 else None)
        ax.plot(plan["tip"]["x"], plan["tip"]["y"], color=LIMIT_COLOUR, lw=2.2,
                label="tooth path")
        ax.plot(plan["tip"]["x"][0], plan["tip"]["y"][0], "o", color=LIMIT_COLOUR, ms=5)
        inside_x, inside_y = gx[mask.any(axis=0)], gy[mask.any(axis=1)]
        ax.set_xlim(min(inside_x[0], 0.0) - 0.3, inside_x[-1] + 0.3)
        ax.set_ylim(inside_y[0] - 0.3, inside_y[-1] + 0.3)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(label)
        ax.legend(loc="upper right")
    _title(figure, title)
    return figure


@_styled
def methods_figure(plans: dict[str, dict], title: str) -> Figure:
    """Rod velocity (top row, m/s) and acceleration (bottom row, m/s^2) of boom, stick and bucket
    for several methods on one path; durations in the legend, limits dashed red."""
    figure, axes = _figure(3, rows=2, height=3.0)
    first = next(iter(plans.values()))
    limits = first["summary"]["cylinders"]
    for row, (key, limit_key, unit) in enumerate((("velocity", "max_speed", "m/s"),
                                                   ("acceleration", "max_acceleration", "m/s²"))):
        for ax, name in zip(axes[row], JOINTS):
            for method, plan in plans.items():
                ax.plot(plan["t"], plan["cylinders"][name][key], lw=1.4,
                        color=METHOD_COLOURS.get(method),
                        label=f"{method} (T = {plan['summary']['duration']:.2f} s)")
            limit = limits[name][limit_key]
            for sign in (1, -1):
                ax.axhline(sign * limit, color=LIMIT_COLOUR, ls="--", lw=0.9,
                           label="±limit" if sign > 0 else None)
            ax.set_ylim(-1.15 * limit, 1.15 * limit)
            ax.set_title(f"{name} rod {key}")
            ax.set_xlabel("time t (s)")
            ax.set_ylabel(f"rod {key} ({unit})")
    axes[0][0].legend(loc="lower left", fontsize=7.5)
    _title(figure, title)
    return figure


def save(figure: Figure, path, dpi: int = 100) -> None:
    """Write a figure as PNG."""
    figure.savefig(path, dpi=dpi)
