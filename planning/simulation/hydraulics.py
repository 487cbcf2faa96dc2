"""Valve-controlled hydraulic cylinders: parameters, the four-way valve's orifice law, chamber
flows, the inverse flow gain the controller uses, hold equilibria and oil-column frequencies.

Model, per cylinder (pressures in Pa gauge, flows in m^3/s, positive into a chamber):

- chambers: piston side A (area ``A_A = Cylinder.piston_area``), rod side B (``A_B =
  Cylinder.annulus_area``); volumes ``V_A = V0 + A_A x`` and ``V_B = V0 + A_B (stroke - x)`` with
  ``x`` the rod displacement (m) and ``V0`` a dead volume (hoses, valve passages, cylinder ends);
- oil compressibility: ``dp_A/dt = beta / V_A (Q_A - A_A v)``, ``dp_B/dt = beta / V_B (Q_B + A_B
  v)``, ``v`` the rod velocity (m/s, positive extending), ``beta`` the effective bulk modulus;
- a critically lapped four-way valve, spool command ``u`` in [-1, 1]: for ``u > 0`` supply to A and
  B to tank, for ``u < 0`` the reverse, each metering edge ``Q = K_v |u| g(dp)`` with the orifice
  law ``g(dp) = sign(dp) sqrt(|dp|)`` (turbulent, ``K_v`` in m^3/(s Pa^0.5)) rounded to a cubic
  below ``valve_laminar_pressure_pa`` (laminar; C1 at the join, finite slope at 0);
- pressure-flow damping: every metering edge also leaks laminarly (``valve_leakage_m3pspa``, the
  null flow-pressure coefficient of the valve), so a closed valve holds chambers near
  ``(p_S + p_T) / 2``; the piston seal leaks from A to B (``cylinder_leakage_m3pspa``);
- supply at constant pressure ``p_S = relief_pressure_pa`` (a pump always at its main relief,
  unlimited flow), tank at ``tank_pressure_pa``; port reliefs on both chambers open above
  ``port_relief_pressure_pa`` (flow ``port_relief_gain_m3pspa`` per Pa above), anti-cavitation
  check valves feed from tank below the tank pressure (``makeup_gain_m3pspa``);
- the net hydraulic force ``F = A_A p_A - A_B p_B`` (N, positive extending) minus friction
  ``F_c tanh(v / v_s) + b v``: smooth Coulomb ``F_c = coulomb_friction_pa * A_A`` and viscous
  ``b = viscous_friction_pa_s_per_m * A_A``, seal friction scaling with the bore.

Valve sizing (``cylinder_hydraulics``): ``K_v`` is chosen per cylinder so that a fully open valve
extends the rod at ``valve_rated_speed_mps`` (0.5 m/s, the rod speed limit) against a typical
load: the gravity force on that cylinder with every joint at the middle of its range and an empty
bucket (nominal model). Steady extension at speed ``v`` against force ``F`` needs
``(K_v u)^2 = (A_A^3 + A_B^3) v^2 / (A_A p_S - A_B p_T - F)`` (both edges turbulent); retraction
the same with ``A_B p_S - A_A p_T + F``. ``valve_command`` inverts this law; its slope
``du/dv`` is what the PID's correction goes through (``reference.py``), while the feedforward
comes from the chamber model of ``feedforward.py`` (which reduces to it in steady motion).

All parameters come from the ``[hydraulics]`` table of the machine file (``machine.extras``); each
key carries its unit (``_pa``, ``_m3``, ``_m3pspa`` = m^3/(s Pa), ``_mps``, ``_pa_s_per_m``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from functools import lru_cache

import numpy as np
import pinocchio as pin
from scipy.optimize import brentq

from planning.errors import InvalidModel, InvalidProblem
from planning.kinematics.cylinders import cylinder_derivatives
from planning.machine.model import Machine
# the valve and chamber model, compiled with the plant's step (kernel.py says why there)
from planning.simulation.kernel import chamber_flow, chamber_step, orifice, supply_step  # noqa: F401
from planning.simulation.linkage_table import LinkageTable
from planning.simulation.multibody import loaded_model


CAVITATION_FLOOR_PA = -101325.0
"""Pa gauge: absolute zero pressure, which no chamber of the plant may go below (oil cavitates
well before; the make-up valves must keep the chambers above it)."""


@dataclass(frozen=True)
class HydraulicParameters:
    """The circuit's parameters, SI; the field names are the machine file's keys."""

    relief_pressure_pa: float            # main relief = supply pressure p_S
    tank_pressure_pa: float              # return line p_T
    port_relief_pressure_pa: float       # cylinder-port reliefs crack here
    port_relief_gain_m3pspa: float       # their flow per Pa above cracking
    makeup_gain_m3pspa: float            # anti-cavitation check valves, per Pa below p_T
    bulk_modulus_pa: float               # effective oil bulk modulus beta (hoses, air included)
    dead_volume_m3: float                # per chamber, at the stroke end
    valve_rated_speed_mps: float         # rod speed a fully open valve gives at the typical load
    valve_laminar_pressure_pa: float     # below this drop the orifice law is laminar
    valve_leakage_m3pspa: float          # laminar leakage of each metering edge
    cylinder_leakage_m3pspa: float       # across the piston seal, A -> B
    coulomb_friction_pa: float           # seal Coulomb friction as a pressure on A_A
    viscous_friction_pa_s_per_m: float   # viscous friction per unit of A_A
    friction_smoothing_speed_mps: float  # v_s of tanh(v / v_s)

    @classmethod
    def from_machine(cls, machine: Machine, **overrides) -> "HydraulicParameters":
        """Read from ``machine.extras`` (the ``[hydraulics]`` table); keyword overrides win."""
        values = {}
        for f in fields(cls):
            if f.name in overrides:
                values[f.name] = float(overrides.pop(f.name))
            elif f.name in machine.extras:
                values[f.name] = float(machine.extras[f.name])
            else:
                raise InvalidModel(f"machine '{machine.id}': missing hydraulics.{f.name} in its "
                                   "data file", field=f"hydraulics.{f.name}")
        if overrides:
            raise InvalidProblem(f"unknown hydraulic parameters {sorted(overrides)}",
                                 field="hydraulics", value=sorted(overrides))
        params = cls(**values)
        for f in fields(cls):
            value = getattr(params, f.name)
            if not math.isfinite(value) or value < 0:
                raise InvalidProblem(f"hydraulics.{f.name} = {value} must be finite and not "
                                     "negative", field=f"hydraulics.{f.name}", value=value)
        for name in ("bulk_modulus_pa", "dead_volume_m3", "valve_rated_speed_mps",
                     "valve_laminar_pressure_pa", "friction_smoothing_speed_mps"):
            if getattr(params, name) <= 0:
                raise InvalidProblem(f"hydraulics.{name} must be positive",
                                     field=f"hydraulics.{name}", value=getattr(params, name))
        if not params.tank_pressure_pa < params.relief_pressure_pa:
            raise InvalidProblem("hydraulics.tank_pressure_pa must be below the relief pressure",
                                 field="hydraulics.tank_pressure_pa",
                                 value=params.tank_pressure_pa, limit=params.relief_pressure_pa)
        return params


@dataclass(frozen=True)
class CylinderHydraulics:
    """One cylinder's derived constants: areas (m^2), stroke (m), dead volumes (m^3), valve
    coefficient ``valve_gain`` K_v (m^3/(s Pa^0.5)), friction ``coulomb`` (N) and ``viscous``
    (N s/m), and the load ``sizing_force`` (N) its valve was sized against."""

    name: str
    piston_area: float
    annulus_area: float
    stroke: float
    dead_volume_piston: float
    dead_volume_rod: float
    valve_gain: float
    coulomb: float
    viscous: float
    sizing_force: float


def circuit_constants(params: HydraulicParameters) -> tuple[float, ...]:
    """(p_S, p_T, laminar drop, edge leakage, seal leakage, port relief crack, relief gain,
    make-up gain, bulk modulus): the scalars of ``chamber_flow``, in that order."""
    return (params.relief_pressure_pa, params.tank_pressure_pa, params.valve_laminar_pressure_pa,
            params.valve_leakage_m3pspa, params.cylinder_leakage_m3pspa,
            params.port_relief_pressure_pa, params.port_relief_gain_m3pspa,
            params.makeup_gain_m3pspa, params.bulk_modulus_pa)


@dataclass(frozen=True)
class PumpSupply:
    """A flow-limited supply: a fixed-displacement pump delivering ``flow_m3ps`` (m^3/s) into a
    supply line of ``volume_m3`` (m^3, pump to valve), its pressure a state, the main relief
    opening above the circuit's ``relief_pressure_pa`` with ``relief_gain_m3pspa`` (m^3/(s Pa)).
    The valves draw from it through their supply edges (and edge leaks) at its pressure; with
    little demand it sits at the main relief, dumping the rest."""

    flow_m3ps: float
    volume_m3: float
    relief_gain_m3pspa: float

    def __post_init__(self) -> None:
        for name in ("flow_m3ps", "volume_m3", "relief_gain_m3pspa"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidProblem(f"supply {name} = {value} must be finite and positive",
                                     field=f"supply.{name}", value=value, limit=0.0)

    @classmethod
    def from_machine(cls, machine: Machine) -> "PumpSupply":
        """The machine file's pump: ``pump_flow_m3ps``, ``supply_volume_m3``,
        ``main_relief_gain_m3pspa`` of its ``[hydraulics]`` table."""
        values = []
        for key in ("pump_flow_m3ps", "supply_volume_m3", "main_relief_gain_m3pspa"):
            if key not in machine.extras:
                raise InvalidModel(f"machine '{machine.id}': missing hydraulics.{key} for the "
                                   "pump supply", field=f"hydraulics.{key}")
            values.append(float(machine.extras[key]))
        return cls(*values)

    def constants(self, params: HydraulicParameters) -> tuple[float, float, float, float]:
        """(pump flow m^3/s, beta / V_S Pa/m^3, main relief crack Pa, its gain m^3/(s Pa)): the
        scalars of ``supply_step``."""
        return (self.flow_m3ps, params.bulk_modulus_pa / self.volume_m3,
                params.relief_pressure_pa, self.relief_gain_m3pspa)


def supply_leakage(params: HydraulicParameters) -> float:
    """The most oil (m^3/s) one valve and its cylinder take from the supply beyond the rod's
    displacement flow, in steady motion at the main relief's pressure: by ``chamber_flow``, the
    supply draws A v + c_l (p_in - p_T) + c_l (p_S - p_out) + c_i (p_in - p_out) (both metering
    edges' leakage and the piston seal's), at most (2 c_l + c_i)(p_S - p_T) with the chambers
    between tank and supply pressure."""
    return ((2.0 * params.valve_leakage_m3pspa + params.cylinder_leakage_m3pspa)
            * (params.relief_pressure_pa - params.tank_pressure_pa))


def usable_pump_flow(machine: Machine) -> float:
    """The flow (m^3/s) the rods may draw from the machine's pump (``pump_flow_m3ps``) with its
    supply held at the main relief: the delivery less the most every valve and cylinder leak
    from the supply there (``supply_leakage``). A plan that draws the whole delivery leaves the
    leaks to the supply line: its pressure sinks (a deficit of 2 % of the flow sinks the 1 l
    line by about 1 MPa/s) and every valve passes less than the feedforward plans."""
    params = HydraulicParameters.from_machine(machine)
    return float(machine.extras["pump_flow_m3ps"]) - len(machine.cylinders) * supply_leakage(
        params)


def chamber_flows(params: HydraulicParameters, cyl: CylinderHydraulics, u: float,
                  p_piston: float, p_rod: float) -> tuple[float, float]:
    """Net flows (m^3/s) into the piston and rod chambers for spool command ``u`` and chamber
    pressures (Pa)."""
    c = circuit_constants(params)
    opening = cyl.valve_gain * abs(u)
    return (chamber_flow(p_piston, p_rod, u >= 0.0, opening, c)[0],
            chamber_flow(p_rod, p_piston, u < 0.0, opening, c)[0])


def open_valve_speed_squared(cyl: CylinderHydraulics, params: HydraulicParameters, force,
                             extending: bool, supply_pressure: float | None = None):
    """Squared rod speed (m^2/s^2) that the fully open valve gives in steady motion against the
    net hydraulic ``force`` (N, positive extending; scalar or array), by the turbulent orifice
    law of both metering edges with no leakage:

        extending:  v^2 = K_v^2 (A_A p_S - A_B p_T - F) / (A_A^3 + A_B^3)
        retracting: v^2 = K_v^2 (A_B p_S - A_A p_T + F) / (A_A^3 + A_B^3)

    Linear in ``F`` (so a bound ``v^2 <= this`` is linear in a path's (s_dot^2, s_ddot) when the
    force is). Negative where the supply cannot move the rod that way at all. ``supply_pressure``
    (Pa gauge) defaults to the main relief (the constant-pressure supply); a flow-limited pump
    gives less. This is the valve model of ``chamber_flow`` in steady turbulent flow: the one
    definition of the valve's capacity (planners' constraints use it)."""
    aa, ab = cyl.piston_area, cyl.annulus_area
    ps = params.relief_pressure_pa if supply_pressure is None else supply_pressure
    pt = params.tank_pressure_pa
    margin = (aa * ps - ab * pt - force) if extending else (ab * ps - aa * pt + force)
    return cyl.valve_gain ** 2 * margin / (aa**3 + ab**3)


def outlet_limited_speed(piston_area, annulus_area, params: HydraulicParameters, force,
                         pressure: float, extending):
    """The steady rod speed (m/s) above which the outlet chamber (B extending, A retracting)
    rises past ``pressure`` (Pa gauge) against the net hydraulic ``force`` (N, positive
    extending); ``inf`` where it stays below at any speed, 0 where it is above even at rest.
    Arrays broadcast (areas m^2), ``extending`` too (bool, or one per rod: both directions in
    one evaluation).

    A load that pushes against the motion (the boom lowered with a full bucket) loads the
    outlet chamber with its force plus what the supply pushes on the inlet side. In steady
    motion at speed w (the chamber model of ``chamber_flow`` with no compression, both metering
    edges at the same opening o = K_v |u|, the outlet O and inlet I):

        o sqrt(p_O - p_T) - c_l (p_S + p_T - 2 p_O) + c_i (p_O - p_I) = A_O w
        o sqrt(p_S - p_I) + c_l (p_S + p_T - 2 p_I) + c_i (p_O - p_I) = A_I w

    (c_l each edge's laminar leakage, c_i the seal's) with p_I from the force balance. Both are
    linear in (o, w): at ``p_O = pressure`` they give the speed in closed form. Without leakage
    the pressures split by the areas' cubes whatever the speed (``p_O`` then depends on the
    force alone); the leakage carries part of the outlet flow at low speed, so a slow rod
    keeps the outlet chamber lower."""
    # no positive (o, w) puts the outlet there: the orifices' area split alone (a fast rod, the
    # leakage negligible) says whether it stays below at every speed or is above even at rest;
    # an inlet at the supply pressure cannot take more (p_O stays below at any speed), one at
    # the tank pressure holds no more of the force (the make-up valves feed it: p_O is above).
    # Compiled, element by element, with the planner's rows that take it
    # (``planning.constraints.compiled_rows``, imported here: it imports nothing of this).
    from planning.constraints.compiled_rows import outlet_speeds

    aa, ab, force, extending = np.broadcast_arrays(
        np.asarray(piston_area, float), np.asarray(annulus_area, float),
        np.asarray(force, dtype=float), np.asarray(extending, dtype=bool))
    aa, ab, flat_force, extending = (np.ascontiguousarray(v).ravel()
                                     for v in (aa, ab, force, extending))
    return outlet_speeds(aa, ab, flat_force, float(pressure), extending,
                         params.relief_pressure_pa,
                         params.tank_pressure_pa, params.valve_leakage_m3pspa,
                         params.cylinder_leakage_m3pspa).reshape(force.shape)


def inlet_speed_squared(cyl: CylinderHydraulics, params: HydraulicParameters, extending: bool,
                        supply_pressure: float | None = None) -> float:
    """Squared rod speed (m^2/s^2) at which the fully open valve's supply edge drops the inlet
    chamber to tank pressure: ``K_v^2 (p_S - p_T) / A_in^2``, ``A_in`` the piston area extending,
    the annulus retracting. Above it (an overrunning load pulling the rod) the inlet chamber
    would fall below the tank: the anti-cavitation valves feed it and the valve no longer
    controls the speed; a plan stays below it."""
    ps = params.relief_pressure_pa if supply_pressure is None else supply_pressure
    area = cyl.piston_area if extending else cyl.annulus_area
    return cyl.valve_gain ** 2 * (ps - params.tank_pressure_pa) / area**2


def steady_valve_opening(cyl: CylinderHydraulics, params: HydraulicParameters, speed: float,
                         force: float) -> float:
    """Unsaturated spool command for steady rod ``speed`` (m/s) against ``force`` (N, the net
    hydraulic force needed, positive extending): ``speed / open_valve_speed``, the orifice law
    being linear in the opening. ``inf`` (with the sign of ``speed``) if the supply cannot move
    the rod that way at all."""
    if speed == 0.0:
        return 0.0
    capacity = open_valve_speed_squared(cyl, params, force, speed > 0)
    if capacity <= 0.0:
        return math.copysign(math.inf, speed)
    return speed / math.sqrt(capacity)


def valve_command(cyl: CylinderHydraulics, params: HydraulicParameters, speed: float,
                  force: float) -> tuple[float, bool]:
    """(u in [-1, 1], saturated?) for a commanded rod ``speed`` (m/s) at the expected ``force``
    (N): the inverse of the valve's flow gain, clipped."""
    u = steady_valve_opening(cyl, params, speed, force)
    if u > 1.0:
        return 1.0, True
    if u < -1.0:
        return -1.0, True
    return u, False


def typical_loads(machine: Machine, model: pin.Model) -> np.ndarray:
    """(3,) gravity force on each cylinder (N) with every joint at the middle of its range."""
    q = machine.joint_limits.mean(axis=1)
    _length, lever, _second = cylinder_derivatives(machine, q)
    gravity = pin.computeGeneralizedGravity(model, model.createData(), q)
    return gravity / lever[0]


def cylinder_hydraulics(machine: Machine, params: HydraulicParameters,
                        nominal_model: pin.Model) -> tuple[CylinderHydraulics, ...]:
    """Per-cylinder constants, the valves sized at ``typical_loads`` of the nominal model."""
    loads = typical_loads(machine, nominal_model)
    out = []
    for cyl, load in zip(machine.cylinders, loads):
        aa, ab = cyl.piston_area, cyl.annulus_area
        margin = aa * params.relief_pressure_pa - ab * params.tank_pressure_pa - load
        if margin <= 0:
            raise InvalidModel(f"the {cyl.name} cylinder cannot lift its own typical load "
                               f"{load:.0f} N at {params.relief_pressure_pa:.3g} Pa",
                               field=f"cylinders.{cyl.name}", value=float(load))
        gain = params.valve_rated_speed_mps * math.sqrt((aa**3 + ab**3) / margin)
        out.append(CylinderHydraulics(
            cyl.name, aa, ab, cyl.stroke, params.dead_volume_m3, params.dead_volume_m3, gain,
            params.coulomb_friction_pa * aa, params.viscous_friction_pa_s_per_m * aa,
            float(load)))
    return tuple(out)


@lru_cache(maxsize=8)
def machine_cylinders(machine: Machine) -> tuple[CylinderHydraulics, ...]:
    """The cylinders of the machine file's circuit, valves sized on the nominal model: what
    ``simulate`` gives its plant and controller without ``hydraulics`` overrides (machines are
    frozen and hashed by identity)."""
    return cylinder_hydraulics(machine, HydraulicParameters.from_machine(machine),
                               loaded_model(machine))


def hydraulic_stiffness(params: HydraulicParameters, cyl: CylinderHydraulics,
                        displacement: float) -> float:
    """Oil-column spring rate at the rod (N/m): ``beta (A_A^2 / V_A + A_B^2 / V_B)``."""
    va = cyl.dead_volume_piston + cyl.piston_area * displacement
    vb = cyl.dead_volume_rod + cyl.annulus_area * (cyl.stroke - displacement)
    return params.bulk_modulus_pa * (cyl.piston_area**2 / va + cyl.annulus_area**2 / vb)


@dataclass(frozen=True)
class OilColumn:
    """Oil-column resonances at one pose.

    ``per_cylinder_hz`` (3,): each cylinder's oil spring against the inertia it sees with the
    other joints locked, ``sqrt(k_j dL_j^2 / M_jj) / 2 pi``. ``coupled_hz`` (3,): the modes of the
    whole chain on its three oil springs, ``det(K - w^2 M) = 0`` with ``K = diag(k_j dL_j^2)``,
    ascending. ``damping_ratio`` (3,): each cylinder's approximate ratio with a closed valve, from
    the valve and seal leakage and the viscous friction (``zeta ~ (b / m + beta C (1/V_A +
    1/V_B)) / 2 w`` with ``C`` the leakage per chamber, Coulomb friction left out), the least
    damped state of the loop; ``tuning.linear_loop`` gives exact ones per operating point.
    """

    per_cylinder_hz: np.ndarray
    coupled_hz: np.ndarray
    damping_ratio: np.ndarray


def oil_column(machine: Machine, model: pin.Model, params: HydraulicParameters,
               cylinders: tuple[CylinderHydraulics, ...], q,
               table: LinkageTable | None = None) -> OilColumn:
    """Oil-column frequencies (Hz) and closed-valve damping ratios at joint angles ``q`` (rad);
    the lengths and levers from the exact chain, or from the linkage ``table`` if given."""
    q = np.asarray(q, dtype=float)
    length, lever = (cylinder_derivatives(machine, q)[:2] if table is None
                     else table.levers(q[None]))
    mass = pin.crba(model, model.createData(), q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    x = length[0] - machine.min_lengths
    k = np.array([hydraulic_stiffness(params, c, xj) for c, xj in zip(cylinders, x)])
    k_joint = k * lever[0] ** 2
    per = np.sqrt(k_joint / np.diag(mass)) / (2 * np.pi)
    eig = np.linalg.eigvals(np.linalg.solve(mass, np.diag(k_joint)))
    coupled = np.sort(np.sqrt(np.abs(eig.real))) / (2 * np.pi)
    zeta = []
    for c, xj, mj, f in zip(cylinders, x, np.diag(mass) / lever[0] ** 2, per):
        va = c.dead_volume_piston + c.piston_area * xj
        vb = c.dead_volume_rod + c.annulus_area * (c.stroke - xj)
        leak = 2 * params.valve_leakage_m3pspa + params.cylinder_leakage_m3pspa
        rate = c.viscous / mj + params.bulk_modulus_pa * leak * (1 / va + 1 / vb)
        zeta.append(rate / (2 * 2 * np.pi * f))
    return OilColumn(per, coupled, np.array(zeta))


def _hold_by_newton(params: HydraulicParameters, cyl: CylinderHydraulics, speed: float,
                    force: float) -> tuple[float, float, float] | None:
    """Newton on (u, p_A), p_B from the force balance, from the leak-free valve inverse; None
    if it leaves the valve's range or does not converge in 40 steps."""
    c = circuit_constants(params)
    aa, ab, kv, ci = cyl.piston_area, cyl.annulus_area, cyl.valve_gain, c[4]
    u = steady_valve_opening(cyl, params, speed, force)
    if not abs(u) <= 1.0:
        return None
    if speed == 0.0:
        pb = 0.5 * (c[0] + c[1])
    else:
        drop = (ab * speed / (kv * u)) ** 2
        pb = c[1] + drop if speed > 0 else c[0] - drop
    pa = (force + ab * pb) / aa

    def residuals(u, pa):
        pb = (aa * pa - force) / ab
        qa, dqa = chamber_flow(pa, pb, u >= 0.0, kv * abs(u), c)
        qb, dqb = chamber_flow(pb, pa, u < 0.0, kv * abs(u), c)
        # d/dp_A with dp_B/dp_A = A_A / A_B; the seal leak couples the chambers
        return qa - aa * speed, qb + ab * speed, dqa + ci * aa / ab, dqb * aa / ab + ci

    for _ in range(40):
        ra, rb, ra_p, rb_p = residuals(u, pa)
        du = 1e-7 * max(1.0, abs(u)) * (1.0 if u >= 0.0 else -1.0)
        ra2, rb2, _, _ = residuals(u + du, pa)
        ra_u, rb_u = (ra2 - ra) / du, (rb2 - rb) / du
        det = ra_u * rb_p - ra_p * rb_u
        if not (math.isfinite(det) and det != 0.0):
            return None
        step_u = (ra * rb_p - rb * ra_p) / det
        step_p = (ra_u * rb - rb_u * ra) / det
        u, pa = u - step_u, pa - step_p
        if not (abs(u) <= 1.0 and math.isfinite(pa)):
            return None
        if abs(step_p) < 1e-4 and abs(step_u) < 1e-13:
            return float(u), float(pa), float((aa * pa - force) / ab)
    return None


def hold_pressures(params: HydraulicParameters, cyl: CylinderHydraulics, speed: float,
                   force: float, label: str = "") -> tuple[float, float, float]:
    """(u, p_A, p_B): the valve opening and chamber pressures (Pa) in steady state at rod
    ``speed`` (m/s) while delivering net hydraulic ``force`` (N), leaks included.

    Newton on (u, p_A) with p_B from the force balance, started from the leak-free valve
    inverse. Where that fails, bracketing: for each ``u`` the chamber pressures follow from the
    flow balances ``Q_A = A_A v`` and ``Q_B = -A_B v`` (each flow falls monotonically with its
    pressure) and the force they give rises with ``u``. ``InvalidProblem`` if the circuit cannot
    give that force at that speed.
    """
    quick = _hold_by_newton(params, cyl, speed, force)
    if quick is not None:
        return quick
    c = circuit_constants(params)
    low, high = -params.relief_pressure_pa, 4.0 * params.port_relief_pressure_pa

    def pressures(u):
        # The seal leak couples the chambers; it is tiny, so alternating the two scalar balances
        # (Gauss-Seidel) settles them to well below a pascal in two passes.
        opening = cyl.valve_gain * abs(u)
        pa = pb = 0.5 * (c[0] + c[1])
        for _ in range(2):
            pa = brentq(lambda p: chamber_flow(p, pb, u >= 0.0, opening, c)[0]
                        - cyl.piston_area * speed, low, high, xtol=1e-3)
            pb = brentq(lambda p: chamber_flow(p, pa, u < 0.0, opening, c)[0]
                        + cyl.annulus_area * speed, low, high, xtol=1e-3)
        return pa, pb

    def residual(u):
        pa, pb = pressures(u)
        return cyl.piston_area * pa - cyl.annulus_area * pb - force

    if not residual(-1.0) <= 0.0 <= residual(1.0):
        need = force / cyl.piston_area if force > 0 else -force / cyl.annulus_area
        why = (f"that needs about {need / 1e6:.2f} MPa against a supply of "
               f"{params.relief_pressure_pa / 1e6:.2f} MPa" if need > params.relief_pressure_pa
               else "the fully open valve passes too little flow for that speed at that load")
        raise InvalidProblem(
            f"the {label or cyl.name} cylinder cannot deliver {force:.0f} N at {speed:.4f} m/s: "
            f"{why}", field=f"cylinders.{cyl.name}", value=float(force),
            limit=float(cyl.piston_area * params.relief_pressure_pa))
    u = brentq(residual, -1.0, 1.0, xtol=1e-11)
    pa, pb = pressures(u)
    return float(u), float(pa), float(pb)
