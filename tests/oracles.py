"""Independent references for the tests: plain vector geometry of the machine's pins.

Nothing here uses the paper's triangle chain: bodies are placed by rotating their pins, and the
bucket linkage is closed by intersecting the rocker and link circles.
"""

from __future__ import annotations

import numpy as np


def rotate(angle, point):
    """Rotate (N, 2) or (2,) points by (N,) or scalar angles (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    p = np.asarray(point, dtype=float)
    return np.stack([c * p[..., 0] - s * p[..., 1], s * p[..., 0] + c * p[..., 1]], axis=-1)


def cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def world_pins(machine, q):
    """World positions of every pin for (N, 3) joint angles: dict name -> (N, 2)."""
    q = np.atleast_2d(q)
    pins = machine.pins
    n = q.shape[0]
    a2, a3 = q[:, 0], q[:, 0] + q[:, 1]
    a4 = a3 + q[:, 2]
    out = {name: np.tile(np.asarray(p, dtype=float), (n, 1)) for name, p in pins["base"].items()}
    for name, p in pins["boom"].items():
        out[name] = rotate(a2, p)
    o2 = out["O2"]
    for name, p in pins["stick"].items():
        out[name] = o2 + rotate(a3, p)
    o3 = out["O3"]
    for name, p in pins["bucket"].items():
        out[name] = o3 + rotate(a4, p)
    # C2: where the rocker circle about C3 meets the link circle about C4, on the assembly's side.
    c3, c4 = out["C3"], out["C4"]
    d = c4 - c3
    dist = np.linalg.norm(d, axis=1)
    along = (machine.rocker**2 - machine.link**2 + dist**2) / (2 * dist)
    height = np.sqrt(machine.rocker**2 - along**2)
    unit = d / dist[:, None]
    normal = np.stack([-unit[:, 1], unit[:, 0]], axis=1)
    out["C2"] = c3 + along[:, None] * unit + machine.assembly_sign * height[:, None] * normal
    return out


def cylinder_lengths(machine, q):
    """(N, 3) cylinder lengths |A1A2|, |B1B2|, |C1C2| from vector geometry."""
    p = world_pins(machine, q)
    return np.stack([np.linalg.norm(p["A2"] - p["A1"], axis=1),
                     np.linalg.norm(p["B2"] - p["B1"], axis=1),
                     np.linalg.norm(p["C2"] - p["C1"], axis=1)], axis=1)
