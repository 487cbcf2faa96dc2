"""The arm in motion: a GIF of a plan, drawn to scale from the machine's pins.

Boom, stick and bucket as outlines through their pins, the three cylinders, the rocker and the
link, the tooth's trace over the requested path, and the time. World frame at O1, m.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402

from planning.kinematics.pins import world_pins  # noqa: E402
from planning.machine.model import JOINTS, Machine  # noqa: E402

BODIES = {  # outline pins of each body, and its colour
    "boom": (("O1", "A2", "O2", "B1"), "#f0b400"),
    "stick": (("O2", "B2", "C1", "C3", "O3"), "#d99a00"),
    "bucket": (("O3", "C4", "tip"), "#5b6670"),
}
LINKS = {  # bars drawn as lines: (from, to, colour, width)
    "boom cylinder": ("A1", "A2", "#3a4148", 5.0),
    "stick cylinder": ("B1", "B2", "#3a4148", 5.0),
    "bucket cylinder": ("C1", "C2", "#3a4148", 4.0),
    "rocker": ("C3", "C2", "#3a4148", 2.5),
    "link": ("C2", "C4", "#3a4148", 2.5),
}


def frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """Sample indices nearest to 0, 1/fps, 2/fps, ... and the last sample (s, Hz)."""
    times = np.append(np.arange(0.0, t[-1], 1.0 / fps), t[-1])
    return np.unique(np.clip(np.searchsorted(t, times - 1e-12), 0, t.size - 1))


def arm_frames(machine: Machine, plan: dict, fps: float = 25.0, title: str = ""):
    """(figure, draw, frame count) for a /plan payload (SI units): ``draw(k)`` puts the figure
    in frame k, the plan at time k/fps s (the last frame: its end)."""
    t = np.asarray(plan["t"])
    index = frame_indices(t, fps)
    q = np.stack([np.asarray(plan["joints"][name]["angle"]) for name in JOINTS], axis=1)[index]
    pins = world_pins(machine, q)
    tip_x, tip_y = np.asarray(plan["tip"]["x"]), np.asarray(plan["tip"]["y"])
    speeds = np.stack([np.asarray(plan["cylinders"][name]["velocity"]) for name in JOINTS],
                      axis=1)[index]

    figure, ax = plt.subplots(figsize=(6.4, 4.6), dpi=100, layout="constrained")
    every = np.concatenate([p for p in pins.values()])
    low, high = every.min(axis=0), every.max(axis=0)
    ground = -machine.o1_height
    ax.set_xlim(min(low[0], -0.5) - 0.3, high[0] + 0.3)
    ax.set_ylim(min(low[1], ground) - 0.3, high[1] + 0.3)
    ax.set_aspect("equal")
    ax.grid(alpha=0.25)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.axhspan(ax.get_ylim()[0], ground, color="#efe4d0", zorder=0)
    ax.axhline(ground, color="saddlebrown", lw=1.0, zorder=1)
    ax.plot(tip_x, tip_y, "--", color="0.55", lw=1.2, label="planned tooth path", zorder=2)
    trace, = ax.plot([], [], color="tab:blue", lw=2.0, label="tooth so far", zorder=3)
    outlines = {name: ax.fill([], [], color=colour, ec="0.2", lw=1.0, zorder=4)[0]
                for name, (_, colour) in BODIES.items()}
    bars = {name: ax.plot([], [], color=colour, lw=width, solid_capstyle="round", zorder=5,
                          gid=name)[0]
            for name, (_, _, colour, width) in LINKS.items()}
    joints, = ax.plot([], [], "o", ms=3.5, mfc="white", mec="0.2", zorder=6)
    # The clock is the axes' title, above the plot, so it never covers the arm.
    clock = ax.set_title("t\nrod", loc="left", fontsize=9, family="monospace")
    ax.legend(loc="lower left", fontsize=8)
    figure.suptitle(title, fontsize=10)

    def draw(k: int):
        for name, (outline, _) in BODIES.items():
            outlines[name].set_xy(np.array([pins[p][k] for p in outline]))
        for name, (a, b, _, _) in LINKS.items():
            bars[name].set_data([pins[a][k, 0], pins[b][k, 0]], [pins[a][k, 1], pins[b][k, 1]])
        points = np.array([p[k] for p in pins.values()])
        joints.set_data(points[:, 0], points[:, 1])
        upto = index[k] + 1
        trace.set_data(tip_x[:upto], tip_y[:upto])
        rods = "  ".join(f"{name} {v:+.2f}" for name, v in zip(JOINTS, speeds[k]))
        clock.set_text(f"t = {t[index[k]]:5.2f} s of {t[-1]:.2f} s\nrod m/s: {rods}")
        return [*outlines.values(), *bars.values(), joints, trace, clock]

    return figure, draw, len(index)


def write_gif(machine: Machine, plan: dict, path: Path, fps: float = 25.0, title: str = "") -> int:
    """Write a plan's animation as a looping GIF at ``fps`` frames per second; the frame count."""
    figure, draw, frames = arm_frames(machine, plan, fps, title)
    try:
        animation = FuncAnimation(figure, draw, frames=frames, interval=1000.0 / fps)
        animation.save(str(path), writer=PillowWriter(fps=fps))
    finally:
        plt.close(figure)
    return frames
