"""Reading a machine data file (TOML) into a validated, frozen ``Machine``.

Validation: frame conventions (O2, O3 and the tip on their bodies' x axes), the bucket four-bar
closes with a usable transmission angle over the whole bucket range, every cylinder length is
monotonic in its joint, and each joint range ends where its cylinder reaches a stroke end (to the
file's stated tolerance), so every cylinder stays inside its stroke over the whole range. The joint
limits the planners use are those stroke ends, solved exactly: a real machine's stops are its
cylinder ends, and the file's ranges are rounded.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from types import MappingProxyType

import numpy as np
from scipy.optimize import brentq

from planning.errors import InvalidModel
from planning.kinematics import linkage
from planning.machine.model import JOINTS, Body, Cylinder, Machine, frozen_pins

BODY_PINS = {
    "base": ("O1", "A1"),
    "boom": ("A2", "B1", "O2"),
    "stick": ("B2", "C1", "C3", "O3"),
    "bucket": ("C4", "tip"),
}
BODY_ORIGINS = {"boom": "O1", "stick": "O2", "bucket": "O3"}
MIN_TRANSMISSION_ANGLE = math.radians(10.0)
"""Smallest angle between rocker and link at C2 we accept: below it the bucket linkage binds."""

def _get(table: dict, key: str, where: str):
    try:
        return table[key]
    except (KeyError, TypeError):
        raise InvalidModel(f"machine file: missing '{where}.{key}'", field=f"{where}.{key}") from None


def _number(table: dict, key: str, where: str, positive: bool = True) -> float:
    value = _get(table, key, where)
    if not isinstance(value, (int, float)) or not math.isfinite(value) or (positive and value <= 0):
        raise InvalidModel(f"machine file: '{where}.{key}' must be a "
                           f"{'positive ' if positive else ''}finite number, got {value!r}",
                           field=f"{where}.{key}", value=value)
    return float(value)


def _point(table: dict, key: str, where: str) -> tuple[float, float]:
    value = _get(table, key, where)
    if (not isinstance(value, list) or len(value) != 2
            or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in value)):
        raise InvalidModel(f"machine file: '{where}.{key}' must be [x, y] in m, got {value!r}",
                           field=f"{where}.{key}", value=value)
    return (float(value[0]), float(value[1]))


def _read_pins(data: dict) -> dict:
    pins = {}
    for body, names in BODY_PINS.items():
        table = _get(_get(data, "pins", ""), body, "pins")
        pins[body] = {name: _point(table, name, f"pins.{body}") for name in names}
    if pins["base"]["O1"] != (0.0, 0.0):
        raise InvalidModel("pin O1 must be the world origin [0, 0]", field="pins.base.O1",
                           value=pins["base"]["O1"])
    for body, distal in (("boom", "O2"), ("stick", "O3"), ("bucket", "tip")):
        x, y = pins[body][distal]
        if abs(y) > 1e-9 or x <= 0:
            raise InvalidModel(f"pin {distal} must lie on the {body} frame's positive x axis "
                               f"(the frame's convention), got [{x}, {y}]",
                               field=f"pins.{body}.{distal}", value=[x, y])
    for body, origin in BODY_ORIGINS.items():
        pins[body] = {origin: (0.0, 0.0), **pins[body]}
    return pins


def _check_four_bar(constants: linkage.LinkageConstants, bucket_range) -> None:
    """The rocker and link must meet at C2 with a usable angle over the whole bucket range."""
    theta4 = np.linspace(bucket_range[0], bucket_range[1], 2001)
    c3c4 = np.sqrt(constants.O3C3**2 + constants.O3C4**2 - 2 * constants.O3C3 * constants.O3C4
                   * np.cos(math.pi - theta4 - constants.phi6 - constants.phi7))
    r, l = constants.C2C3, constants.C2C4
    cos_c2 = (r**2 + l**2 - c3c4**2) / (2 * r * l)
    worst = int(np.argmax(np.abs(cos_c2)))
    if abs(cos_c2[worst]) > math.cos(MIN_TRANSMISSION_ANGLE):
        angle = math.degrees(theta4[worst])
        state = "does not close" if abs(cos_c2[worst]) > 1 else "nearly folds flat"
        raise InvalidModel(
            f"bucket linkage {state} at theta4 = {angle:.2f} deg inside the bucket range: "
            f"|C3C4| = {c3c4[worst]:.4f} m against rocker {r} m and link {l} m (pins C3, C4)",
            field="linkage", value=angle)


def _joint_limits(constants, cylinders, nominal, tolerance: float) -> np.ndarray:
    """Joint limits (rad) where each cylinder reaches its stroke ends.

    The data file's ranges must end where the strokes do, to within ``tolerance`` (m) of cylinder
    length; the limits returned are the exact stroke ends, found by root finding on the linkage.
    """
    limits = np.array(nominal, dtype=float)
    for j, (name, f, cyl) in enumerate(zip(JOINTS, linkage.LENGTH_FUNCTIONS, cylinders)):
        grid = np.linspace(nominal[j][0], nominal[j][1], 4001)
        lengths = f(constants, grid)
        slope = np.diff(lengths)
        if not (np.all(slope > 0) or np.all(slope < 0)):
            raise InvalidModel(f"{name} cylinder length is not monotonic over the {name} joint "
                               f"range {np.degrees(nominal[j]).round(2).tolist()} deg",
                               field=f"joints.{name}.range_deg")
        increasing = slope[0] > 0
        for side in (0, 1):
            stroke_end = cyl.min_length if (side == 0) == increasing else cyl.max_length
            angle = nominal[j][side]
            length = float(f(constants, angle))
            if abs(length - stroke_end) > tolerance:
                raise InvalidModel(
                    f"the {name} joint range ends at {math.degrees(angle):.3f} deg, where the "
                    f"{name} cylinder is {length:.5f} m long, but its stroke ends at "
                    f"{stroke_end} m (tolerance {tolerance} m): the range and the stroke disagree",
                    field=f"joints.{name}.range_deg", value=math.degrees(angle), limit=stroke_end)
            bracket = sorted((angle - math.radians(2.0), angle + math.radians(2.0)))
            limits[j, side] = brentq(lambda t: float(f(constants, t)) - stroke_end, *bracket,
                                     xtol=1e-15)
    return limits


def load_machine(path: str | Path) -> Machine:
    """Load and validate one machine data file. Raises ``InvalidModel`` naming the fault."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise InvalidModel(f"machine file {path.name}: {exc}") from None
    pins = _read_pins(data)
    link_table = _get(data, "linkage", "")
    rocker = _number(link_table, "rocker_m", "linkage")
    link = _number(link_table, "link_m", "linkage")
    assembly = _get(link_table, "assembly_sign", "linkage")
    if assembly not in (1, -1):
        raise InvalidModel("linkage.assembly_sign must be +1 or -1", field="linkage.assembly_sign",
                           value=assembly)
    constants = linkage.derive_constants(pins, rocker, link, assembly)

    nominal = []
    for name in JOINTS:
        low, high = _point(_get(_get(data, "joints", ""), name, "joints"), "range_deg",
                           f"joints.{name}")
        if not low < high:
            raise InvalidModel(f"joints.{name}.range_deg must be [min, max] with min < max",
                               field=f"joints.{name}.range_deg", value=[low, high])
        nominal.append((math.radians(low), math.radians(high)))

    cylinders = []
    for name in JOINTS:
        where = f"cylinders.{name}"
        table = _get(_get(data, "cylinders", ""), name, "cylinders")
        values = {key: _number(table, key, where) for key in (
            "min_length_m", "max_length_m", "bore_m", "rod_m", "max_speed_mps",
            "max_acceleration_mps2", "mass_kg", "max_jerk_mps3")}
        if values["min_length_m"] >= values["max_length_m"]:
            raise InvalidModel(f"{where}: min_length_m must be below max_length_m", field=where)
        if values["rod_m"] >= values["bore_m"]:
            raise InvalidModel(f"{where}: rod_m must be below bore_m", field=where)
        cylinders.append(Cylinder(name, values["min_length_m"], values["max_length_m"],
                                  values["bore_m"], values["rod_m"], values["max_speed_mps"],
                                  values["max_acceleration_mps2"], values["mass_kg"],
                                  values["max_jerk_mps3"]))

    bodies = []
    for name in JOINTS:
        where = f"bodies.{name}"
        table = _get(_get(data, "bodies", ""), name, "bodies")
        bodies.append(Body(name, _number(table, "mass_kg", where), _point(table, "com_m", where),
                           _number(table, "inertia_kgm2", where)))

    _check_four_bar(constants, nominal[2])
    tolerance = _number(_get(data, "tolerances", ""), "stroke_m", "tolerances", positive=False)
    limits = _joint_limits(constants, cylinders, nominal, tolerance)
    limits.setflags(write=False)
    nominal_array = np.array(nominal)
    nominal_array.setflags(write=False)

    extras = {
        "rocker_and_link_mass_kg": float(data.get("linkage_masses", {}).get("rocker_and_link_kg", 0.0)),
        **{k: float(v) for k, v in data.get("hydraulics", {}).items()},
        "o1_ahead_of_swing_axis_m": float(data.get("o1_ahead_of_swing_axis_m", 0.0)),
    }
    return Machine(
        id=str(_get(data, "id", "")), name=str(data.get("name", data["id"])),
        estimated=bool(data.get("estimated", True)), pins=frozen_pins(pins),
        rocker=rocker, link=link, assembly_sign=int(assembly), cylinders=tuple(cylinders),
        bodies=tuple(bodies), nominal_joint_ranges=nominal_array, joint_limits=limits,
        o1_height=_number(data, "o1_height_m", ""), linkage_constants=constants,
        extras=MappingProxyType(extras),
        reference_pose=MappingProxyType(dict(data.get("reference_pose", {}))),
    )
