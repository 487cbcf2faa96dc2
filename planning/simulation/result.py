"""What a simulation returns: time-major samples at the controller's sample times and a summary.

Arrays have shape (K,) for time and tip coordinates, (K, 3) for joint and cylinder quantities
(columns boom, stick, bucket). Cylinder positions are rod displacements (m): pin-to-pin length
minus the fully retracted length, as in the paper. Errors are desired minus actual. Simulated tips
are the forward kinematics (``planning.kinematics.tip.tip_pose``) of the simulated joint angles.
Everything is read-only.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from planning.simulation.controller import PidGains


def _freeze(obj) -> None:
    for f in fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, np.ndarray):
            value = value.copy()
            value.setflags(write=False)
            object.__setattr__(obj, f.name, value)


@dataclass(frozen=True)
class JointSamples:
    """Joint angles (rad): ``desired`` from the plan, ``actual`` simulated; (K, 3) each."""

    desired: np.ndarray
    actual: np.ndarray

    def __post_init__(self) -> None:
        _freeze(self)


@dataclass(frozen=True)
class CylinderSamples:
    """Per cylinder, (K, 3) each: rod displacement ``desired``, ``actual`` and ``error`` (m);
    rod velocity ``velocity_desired``, ``velocity_actual`` (m/s); net hydraulic ``force``
    ``A_A p_A - A_B p_B`` (N, positive extending, friction not included; the commanded force for
    the ideal force actuator); chamber pressures ``pressure_piston``, ``pressure_rod`` (Pa gauge;
    for the force actuator the pressure the force would need on one side, the other side 0);
    the valve ``command`` held from each sample to the next (-1..1; the force actuator's is the
    commanded force over the push limit ``A_A p_relief``, not clipped)."""

    desired: np.ndarray
    actual: np.ndarray
    error: np.ndarray
    velocity_desired: np.ndarray
    velocity_actual: np.ndarray
    force: np.ndarray
    pressure_piston: np.ndarray
    pressure_rod: np.ndarray
    command: np.ndarray

    def __post_init__(self) -> None:
        _freeze(self)


@dataclass(frozen=True)
class TipSamples:
    """Tooth tip in the world frame (m), (K,) each: planned (FK of the plan's joints), simulated
    (FK of the simulated joints) and their difference (desired minus actual)."""

    desired_x: np.ndarray
    desired_y: np.ndarray
    actual_x: np.ndarray
    actual_y: np.ndarray
    error_x: np.ndarray
    error_y: np.ndarray

    def __post_init__(self) -> None:
        _freeze(self)


@dataclass(frozen=True)
class SimulationSummary:
    """Figures of one run. Per-cylinder entries are (3,) arrays ordered boom, stick, bucket.

    - ``max_abs_error``, ``rms_error``: rod displacement tracking error (m);
    - ``tip_max_abs_error_x`` / ``_y``, ``tip_rms_error_x`` / ``_y``: tooth tip error (m);
    - ``peak_force`` (N, largest |net hydraulic force|), ``peak_pressure`` (Pa, the larger chamber's
      peak), both over the samples;
    - ``valve_saturated``: the unclipped valve command passed +-1 at some sample;
      ``valve_saturated_fraction``: the fraction of samples where it did;
    - ``relief_opened``: a port relief opened at some plant step (force actuator: the force needed
      more than the relief pressure on its area);
    - ``oil_column_hz`` (each cylinder, others locked), ``oil_column_coupled_hz`` (the chain's
      three modes) and ``oil_column_damping`` (closed-valve damping ratios) at the start pose;
    - ``simulated_time_s``, ``wall_time_s``, ``real_time_factor`` (simulated over wall time),
      ``plant_steps`` and the effective ``plant_step_s``.
    """

    controller: str
    gains: PidGains | None
    actuator: str
    sample_time_s: float
    plant_step_s: float
    payload_kg: float
    soil: str | None
    max_abs_error: np.ndarray
    rms_error: np.ndarray
    tip_max_abs_error_x: float
    tip_max_abs_error_y: float
    tip_rms_error_x: float
    tip_rms_error_y: float
    peak_force: np.ndarray
    peak_pressure: np.ndarray
    valve_saturated: np.ndarray
    valve_saturated_fraction: np.ndarray
    relief_opened: np.ndarray
    oil_column_hz: np.ndarray
    oil_column_coupled_hz: np.ndarray
    oil_column_damping: np.ndarray
    simulated_time_s: float
    wall_time_s: float
    real_time_factor: float
    plant_steps: int

    def __post_init__(self) -> None:
        _freeze(self)

    @property
    def saturated(self) -> bool:
        """True if any valve saturated or any relief opened."""
        return bool(self.valve_saturated.any() or self.relief_opened.any())


@dataclass(frozen=True)
class SimulationResult:
    """A simulated run: sample times ``t`` (K,) (s, the controller's), joints, cylinders, tip and
    the summary; the ``supply_pressure`` (K,) (Pa gauge) at the samples, and for the pump supply
    ``supply_volumes`` (m^3 over the run): pumped, through the main relief, drawn by the
    valves."""

    t: np.ndarray
    joints: JointSamples
    cylinders: CylinderSamples
    tip: TipSamples
    summary: SimulationSummary
    supply_pressure: np.ndarray | None = None
    supply_volumes: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        _freeze(self)
