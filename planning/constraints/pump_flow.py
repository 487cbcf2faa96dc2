"""Pump flow: the oil the rods draw together, ``sum_j A_j |v_j| <= Q`` (m^3/s), the piston area
``A_j`` for a rod extending and the annulus area retracting: ``(sum_j A_j |c1_j|)^2 x <= Q^2``.
No rows when no flow limit is set."""

from __future__ import annotations

import numpy as np

from planning.constraints.base import PathPoints, RodMotion, Rows


class PumpFlow:
    name = "pump flow"
    order = 1
    """Its peak scales as 1 / T when a plan is stretched to last T."""

    def __init__(self, limits) -> None:
        self.limit = limits.max_pump_flow
        self.piston, self.annulus = limits.piston_area, limits.annulus_area

    def flow_per_rate(self, rates: np.ndarray) -> np.ndarray:
        """(N,) oil flow (m^3/s) for rod rates (N, 3) (m/s, or m per unit s' along a path)."""
        area = np.where(rates >= 0, self.piston, self.annulus)
        return np.sum(area * np.abs(rates), axis=1)

    def rows(self, points: PathPoints) -> Rows:
        m = points.c1.shape[0]
        if self.limit is None:
            empty = np.zeros((m, 0))
            return Rows(empty, empty, empty, ())
        flow = self.flow_per_rate(points.c1)[:, None]
        return Rows(np.zeros_like(flow), flow**2, np.full_like(flow, self.limit**2),
                    ("pump flow",))

    def ratios(self, motion: RodMotion) -> np.ndarray:
        if self.limit is None:
            return np.zeros((motion.velocity.shape[0], 0))
        return (self.flow_per_rate(motion.velocity) / self.limit)[:, None]

    def peak_ratios(self, peaks) -> np.ndarray:
        """(1,) a plan's peak pump flow over the limit (``CylinderPeaks``); (0,) without one."""
        return np.zeros(0) if self.limit is None else np.array([peaks.pump_flow / self.limit])

    def describe_peak(self, peaks, index: int) -> str:
        return f"pump flow {peaks.pump_flow:.6f} m^3/s against {self.limit} m^3/s"

    def describe(self, motion: RodMotion, sample: int, column: int) -> str:
        flow = self.flow_per_rate(motion.velocity[sample:sample + 1])[0]
        return f"pump flow {flow:.6f} m^3/s against {self.limit} m^3/s"
