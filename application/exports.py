"""Other shapes of the /plan and /simulate payloads: CSV tables and ROS JointTrajectory JSON.

Both are built from the payload dicts (``convert.plan_payload``, ``simulation.simulation_payload``)
so every format carries the same numbers. CSV: one row per sample, the header naming each column
by its JSON path and its unit, e.g. ``cylinders.boom.velocity [m/s]``. JointTrajectory: the fields
of ROS 2 ``trajectory_msgs/msg/JointTrajectory``, ``time_from_start`` as ``{sec, nanosec}``.
"""

from __future__ import annotations

import numpy as np
import orjson

from planning.machine.model import JOINTS

PLAN_COLUMNS = (
    [("joints", name, key, unit) for name in JOINTS for key, unit in
     (("angle", "rad"), ("velocity", "rad/s"), ("acceleration", "rad/s^2"), ("jerk", "rad/s^3"))]
    + [("cylinders", name, key, unit) for name in JOINTS for key, unit in
       (("length", "m"), ("displacement", "m"), ("velocity", "m/s"), ("acceleration", "m/s^2"),
        ("force", "N"))]
    + [("tip", None, key, unit) for key, unit in (("x", "m"), ("y", "m"), ("bucket_angle", "rad"))])
"""(group, joint or cylinder, quantity, unit) of each /plan CSV column after t."""

SIMULATION_COLUMNS = (
    [("joints", name, key, unit) for name in JOINTS for key, unit in
     (("desired", "rad"), ("actual", "rad"), ("desired_velocity", "rad/s"),
      ("actual_velocity", "rad/s"), ("effort", "N m"))]
    + [("cylinders", name, key, unit) for name in JOINTS for key, unit in
       (("desired", "m"), ("actual", "m"), ("error", "m"), ("desired_velocity", "m/s"),
        ("actual_velocity", "m/s"), ("force", "N"), ("pressure_piston", "Pa"),
        ("pressure_rod", "Pa"), ("command", "1"))]
    + [("tip", None, key, "m") for key in ("desired_x", "desired_y", "actual_x", "actual_y",
                                           "error_x", "error_y")])
"""(group, joint or cylinder, quantity, unit) of each /simulate CSV column after t."""

def _csv(payload: dict, columns) -> str:
    names = ["t [s]"] + [".".join(filter(None, (group, name, key))) + f" [{unit}]"
                         for group, name, key, unit in columns]
    data = np.column_stack([payload["t"]] + [
        payload[group][key] if name is None else payload[group][name][key]
        for group, name, key, _ in columns])
    # orjson prints each float in its shortest exact form, 20x faster than np.savetxt; the rows of
    # a JSON array of arrays are CSV lines once the brackets go.
    rows = orjson.dumps(np.ascontiguousarray(data), option=orjson.OPT_SERIALIZE_NUMPY)
    body = rows[2:-2].replace(b"],[", b"\n").decode() if data.size else ""
    return ",".join(names) + "\n" + body + ("\n" if body else "")


def plan_csv(payload: dict) -> str:
    """The /plan payload as CSV text: t, then joints, cylinders and tip (``PLAN_COLUMNS``)."""
    return _csv(payload, PLAN_COLUMNS)


def simulation_csv(payload: dict) -> str:
    """The /simulate payload as CSV text: t, then joints, cylinders, tip (``SIMULATION_COLUMNS``)."""
    return _csv(payload, SIMULATION_COLUMNS)


def _joint_trajectory(t, positions, velocities, accelerations, effort) -> dict:
    nanoseconds = np.rint(np.asarray(t, dtype=float) * 1e9).astype(np.int64)
    sec, nanosec = np.divmod(nanoseconds, 1_000_000_000)
    rows = [np.column_stack(series).tolist() if series else None
            for series in (positions, velocities, accelerations, effort)]
    points = [{"positions": rows[0][i], "velocities": rows[1][i] if rows[1] else [],
               "accelerations": rows[2][i] if rows[2] else [],
               "effort": rows[3][i] if rows[3] else [],
               "time_from_start": {"sec": s, "nanosec": n}}
              for i, (s, n) in enumerate(zip(sec.tolist(), nanosec.tolist()))]
    return {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
            "joint_names": list(JOINTS), "points": points}


def plan_joint_trajectory(payload: dict) -> dict:
    """The planned joint motion as a JointTrajectory: angles (rad), rates (rad/s) and
    accelerations (rad/s^2) of boom, stick, bucket; no effort."""
    joints = payload["joints"]
    return _joint_trajectory(payload["t"], *([joints[name][key] for name in JOINTS]
                                             for key in ("angle", "velocity", "acceleration")),
                             [])


def simulation_joint_trajectory(payload: dict) -> dict:
    """The simulated joint motion as a JointTrajectory: actual angles (rad) and rates (rad/s),
    effort the joint torque of each cylinder's force (N m); no accelerations."""
    joints = payload["joints"]
    return _joint_trajectory(payload["t"], *([joints[name][key] for name in JOINTS]
                                             for key in ("actual", "actual_velocity")),
                             [], [joints[name]["effort"] for name in JOINTS])
