"""Record the service's answers to ``CASES`` into ``FIXTURE`` (``test_recorded_answers.py``
compares main's answers with them).

The answers were recorded with the code of commit 185ea8b, the commit issue 13 (one path value,
one trajectory object, one valve model) was filed on, before its redesign::

    git worktree add /tmp/rec185 185ea8b
    cd /tmp/rec185 && PYTHONPATH=/tmp/rec185 python /path/to/tests/service/record_answers.py

(PYTHONPATH must name the old tree: a script run from elsewhere imports the installed code.)
Only requests whose maths no later issue changed on purpose are recorded: see the test's
docstring for which answers later issues changed and why.
"""

from __future__ import annotations

import json
from pathlib import Path

FIXTURE = Path(__file__).parent / "data" / "recorded_answers.json"

TWO = [[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]]
THREE = [[0.0, -1.5708, -1.0472], [0.2, -1.3, -0.7], [0.3491, -1.0472, -0.3491]]
LEVELLING = {"kind": "levelling", "start": [3.5, -1.1], "end": [1.0, -1.1],
             "bucket_angle": -2.443460952792061}
DIGGING = {"kind": "digging", "start": [3.6, -1.1], "end": [1.6, -1.1], "depth": 0.5,
           "bucket_angle": [-1.9198621771937625, -3.141592653589793]}
CARTESIAN = {"kind": "cartesian", "waypoints": [[3.2, -0.6, -2.2], [2.6, -1.0, -2.5],
                                                [2.0, -0.8, -2.8]]}
JOINTS = {"boom": [0.0, 0.3, -0.2], "stick": [-1.5708, -1.2, -1.9], "bucket": [-1.0472, -0.5, -1.6]}

CASES: dict[str, tuple[str, dict]] = {
    # /plan: quintics with a duration given (the samples are the motion at those times)
    "quintic_joint_two": ("/plan", {"method": "quintic", "duration": 2.0, "sample_time": 0.2,
                                    "path": {"kind": "joint", "waypoints": TWO}}),
    "quintic_joint_three": ("/plan", {"method": "quintic", "duration": 3.0, "sample_time": 0.2,
                                      "path": {"kind": "joint", "waypoints": THREE}}),
    "quintic_joint_moving": ("/plan", {"method": "quintic", "duration": 2.5, "sample_time": 0.2,
                                       "path": {"kind": "joint", "waypoints": TWO},
                                       "start_velocity": {"boom": 0.05, "bucket": 0.1},
                                       "end_acceleration": {"stick": -0.05}}),
    "quintic_levelling": ("/plan", {"method": "quintic", "duration": 4.0, "sample_time": 0.2,
                                    "path": LEVELLING}),
    "quintic_digging": ("/plan", {"method": "quintic", "duration": 4.0, "sample_time": 0.2,
                                  "path": DIGGING}),
    "quintic_cartesian_spline": ("/plan", {"method": "quintic", "duration": 3.0,
                                           "sample_time": 0.2, "path": CARTESIAN}),
    # /kinematics: every conversion, the pins too
    "kinematics_joints": ("/kinematics", {"joints": JOINTS, "points": True}),
    "kinematics_cylinders": ("/kinematics", {"cylinders": {"boom": [1.2, 1.35, 1.5],
                                                           "stick": [1.3, 1.6, 1.9],
                                                           "bucket": [1.1, 1.4, 1.7]}}),
    "kinematics_tip": ("/kinematics", {"tip": {"x": [3.0, 2.5, 1.8], "y": [-1.0, -0.6, -1.1],
                                               "bucket_angle": [-2.4, -2.0, -2.9]}}),
}

KEPT = {"/plan": ("t", "joints", "cylinders", "tip", "summary.duration"),
        "/kinematics": ("joints", "cylinders", "tip", "points")}
"""The parts of each answer recorded: the motion and the geometry (a summary's peaks and
diagnostics are reports whose definition later issues changed)."""


def kept(endpoint: str, answer: dict) -> dict:
    """The ``KEPT`` parts of an answer, by dotted path."""
    out = {}
    for name in KEPT[endpoint]:
        value = answer
        for key in name.split("."):
            value = value[key]
        out[name] = value
    return out


def main() -> None:
    from fastapi.testclient import TestClient

    import planning
    from service.app import create_app

    print("recording with", Path(planning.__file__).parent.parent)
    answers = {}
    with TestClient(create_app()) as client:
        for name, (endpoint, body) in CASES.items():
            response = client.post(endpoint, json=body)
            if response.status_code != 200:
                print(name, response.status_code, response.text[:300])
                continue
            answers[name] = kept(endpoint, response.json())
    FIXTURE.parent.mkdir(exist_ok=True)
    FIXTURE.write_text(json.dumps(answers, separators=(",", ":")) + "\n")
    print(f"{len(answers)} answers -> {FIXTURE} ({FIXTURE.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
