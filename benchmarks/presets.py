"""The paper's two operations on the estimated Boreks 2201: duration and peak rod speeds.

    python -m benchmarks.presets

For each preset of `GET /scenarios` and each time law, through `/plan` (in process), under the rod
limits alone as the paper plans (`limits.dynamics: false`; `benchmarks.load_planning` plans for
the load): the planned (shortest) duration, the peak rod speed of each cylinder and the peak rod acceleration, next to
the paper's peak rod speeds (Section 7: 0.32 m/s digging, 0.33 m/s levelling, 0.5 m/s allowed).
"""

from __future__ import annotations

from fastapi.testclient import TestClient

from service.app import create_app
from service.settings import Settings

PAPER_PEAK_SPEED = {"paper-digging": 0.32, "paper-levelling": 0.33}
METHODS = ("quintic", "lspb")


def main() -> None:
    client = TestClient(create_app(Settings.from_environment(log_level="warning")))
    scenarios = [entry["name"] for entry in client.get("/scenarios").json()]
    print(f"{'scenario':16s} {'method':8s} {'T (s)':>7s} {'peak rod speed boom/stick/bucket (m/s)':>40s}"
          f" {'peak rod acc. (m/s^2)':>22s} {'paper peak (m/s)':>17s}")
    for name in scenarios:
        for method in METHODS:
            response = client.post("/plan", json={"scenario": name, "method": method,
                                                  "limits": {"dynamics": False}})
            response.raise_for_status()
            summary = response.json()["summary"]
            peaks = summary["cylinders"]
            speeds = "/".join(f"{peaks[c]['peak_speed']:.3f}" for c in ("boom", "stick", "bucket"))
            accelerations = "/".join(f"{peaks[c]['peak_acceleration']:.2f}"
                                     for c in ("boom", "stick", "bucket"))
            print(f"{name:16s} {method:8s} {summary['duration']:7.3f} {speeds:>40s} "
                  f"{accelerations:>22s} {PAPER_PEAK_SPEED.get(name, float('nan')):17.2f}")


if __name__ == "__main__":
    main()
