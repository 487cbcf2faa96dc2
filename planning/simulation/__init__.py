"""Simulation of planned motions on the Boreks-class backhoe: plant, controller, results.

``simulate(machine, plan_joints, ...) -> SimulationResult`` runs a ``JointTrajectory`` on a
rigid-body (Pinocchio) plant driven by valve-controlled hydraulic cylinders (or ideal force
actuators), under the paper's digital PID (equation (22)) with feedforward, optionally with a
payload, soil resistance at the teeth and plant mass errors.

One module per concern:

- ``bodies``: the links with cylinders, rocker and link lumped in;
- ``multibody``: the Pinocchio model; ``urdf``: the same as URDF (``planning/models/<id>.urdf``);
- ``linkage_table``: cylinder lengths and levers as a dense table for per-step use;
- ``kernel``: everything compiled (numba): valve and chambers, supply, PID, the chain's forward
  dynamics, the plant step, the closed loop's samples; ``chain``: the dynamics' numbers from the
  Pinocchio model;
- ``hydraulics``: valve, chambers, friction, pump supply, steady states, oil-column frequencies;
- ``soil``: digging resistance at the tooth;
- ``controller``: equation (22), anti-windup, gain sets; ``tuning``: linearised loops, margins
  and how the default gains were found;
- ``reference``: the plan at the controller's samples and the feedforward; ``feedforward``: the
  valve command from the controller's nominal chamber model (compressibility, valve gain at the
  planned pressures, friction);
- ``plant``: the integrator; ``closed_loop``: ``simulate``; ``result``: what it returns.
"""

from planning.simulation.closed_loop import simulate
from planning.simulation.controller import (GAIN_SETS, PAPER_TABLE1, TUNED, Controller,
                                            PidGains)
from planning.simulation.hydraulics import HydraulicParameters
from planning.simulation.result import (CylinderSamples, JointSamples, SimulationResult,
                                        SimulationSummary, TipSamples)
from planning.simulation.soil import SOILS, Soil

__all__ = [
    "simulate", "SimulationResult", "SimulationSummary", "JointSamples", "CylinderSamples",
    "TipSamples", "Controller", "PidGains", "GAIN_SETS", "PAPER_TABLE1", "TUNED",
    "HydraulicParameters", "Soil", "SOILS",
]
