"""The valve feedforward (``feedforward.py``): the steady flow gain in steady state, the planned
force at every interval's end, a plan reproduced by a model equal to the plant, the closed loop's
PID against a replay of ``pid_update``, and the tracking goal on the presets."""


import numpy as np
import pytest

from planning.simulation import feedforward, reference, simulate
from planning.simulation.closed_loop import MAX_PLANT_STEP
from planning.simulation.controller import TUNED, pid_update, spool_command
from planning.simulation.hydraulics import (HydraulicParameters, cylinder_hydraulics,
                                            hold_pressures, steady_valve_opening)
from planning.simulation.multibody import build_model
from planning.simulation.reference import build_reference
from planning.trajectory import JointTrajectory
from tests.planning.simulation.helpers import make_plant

TS = 0.005


@pytest.fixture(scope="module")
def circuit(machine):
    params = HydraulicParameters.from_machine(machine)
    return params, cylinder_hydraulics(machine, params, build_model(machine))


@pytest.mark.parametrize("j", [0, 1, 2])
@pytest.mark.parametrize("speed", [0.2, -0.15])
def test_steady_motion_needs_the_steady_flow_gain(machine, circuit, j, speed):
    """Constant rod speed against a constant force, a circuit without leaks: after the pressures
    settle the feedforward is the steady inverse (``steady_valve_opening``), the chambers at its
    pressures (``p_S - p_A = A_A^2 m / (A_A^3 + A_B^3)`` extending, m the supply's force
    margin)."""
    _params, cylinders = circuit
    params = HydraulicParameters.from_machine(machine, valve_leakage_m3pspa=0.0,
                                              cylinder_leakage_m3pspa=0.0)
    cyl = cylinders[j]
    force = 0.6 * cyl.sizing_force
    count = 300       # 1.5 s, the rod within 0.5 stroke +- 0.15 m
    x = 0.5 * cyl.stroke + speed * TS * (np.arange(count + 1) - count / 2)
    mid = 0.5 * (params.relief_pressure_pa + params.tank_pressure_pa)
    start = ((force + cyl.annulus_area * mid) / cyl.piston_area, mid)
    u, p = feedforward.valve_feedforward(params, cyl, x, np.full(count + 1, force), TS, start)
    assert u[-1] == pytest.approx(steady_valve_opening(cyl, params, speed, force), rel=1e-6)
    aa, ab = cyl.piston_area, cyl.annulus_area
    ps, pt = params.relief_pressure_pa, params.tank_pressure_pa
    if speed > 0:
        margin = aa * ps - ab * pt - force
        expected = (ps - aa**2 * margin / (aa**3 + ab**3), pt + ab**2 * margin / (aa**3 + ab**3))
    else:
        margin = ab * ps - aa * pt + force
        expected = (pt + aa**2 * margin / (aa**3 + ab**3), ps - ab**2 * margin / (aa**3 + ab**3))
    assert p[-1] == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("j", [0, 1, 2])
@pytest.mark.parametrize("speed", [0.0, 0.2, -0.15])
@pytest.mark.parametrize("substeps", [1, 5])
def test_with_the_leaks_steady_motion_needs_the_plants_steady_opening(circuit, j, speed,
                                                                       substeps):
    """The machine file's circuit, leaks included, at a constant rod speed (standing still too)
    and force, started in the circuit's steady state (``hold_pressures``: Newton on the flow
    balances, not the feedforward's stepping): the feedforward keeps its opening and pressures
    at every sample, whatever the number of chamber steps per sample; standing still a shut
    valve would let the seal and edge leaks move the pressures, so it is not shut."""
    params, cylinders = circuit
    cyl = cylinders[j]
    force = 0.6 * cyl.sizing_force
    count = 300
    x = 0.5 * cyl.stroke + speed * (TS / substeps) * (np.arange(count * substeps + 1)
                                                      - count * substeps / 2)
    u0, pa0, pb0 = hold_pressures(params, cyl, speed, force)
    u, p = feedforward.valve_feedforward(params, cyl, x, np.full(count + 1, force), TS,
                                         (pa0, pb0), substeps)
    assert u == pytest.approx(np.full(count, u0), rel=1e-5, abs=1e-9)
    assert p[-1] == pytest.approx((pa0, pb0), rel=1e-6)
    if speed == 0.0:
        assert abs(u0) > 1e-5


@pytest.mark.parametrize("j", [0, 1, 2])
def test_the_model_delivers_the_planned_force_at_every_interval_end(machine, circuit, j):
    """A force ramp at rest then a start, a reversal and a stop, one chamber step per sample:
    unless clipped, the model's A_A p_A - A_B p_B equals the planned force at each interval end
    (the impulse of a force linear between the samples is then the plan's trapezoid, nothing to
    correct); without leaks, holding a rod still while the load rises takes flow (oil
    compressed), which the steady gain would not give."""
    params, cylinders = circuit
    cyl = cylinders[j]
    t = TS * np.arange(301)
    x = 0.4 * cyl.stroke + 0.05 * np.where(t > 0.5, np.sin(2 * np.pi * (t - 0.5) / 1.0), 0.0)
    force = cyl.sizing_force * (0.5 + 0.3 * np.minimum(t / 0.5, 1.0))
    mid = 0.5 * (params.relief_pressure_pa + params.tank_pressure_pa)
    start = ((force[0] + cyl.annulus_area * mid) / cyl.piston_area, mid)
    u, p = feedforward.valve_feedforward(params, cyl, x, force, TS, start)
    assert np.all(np.abs(u) < 1.0)
    delivered = cyl.piston_area * p[:, 0] - cyl.annulus_area * p[:, 1]
    assert delivered == pytest.approx(force, rel=1e-9, abs=1e-6)
    tight = HydraulicParameters.from_machine(machine, valve_leakage_m3pspa=0.0,
                                             cylinder_leakage_m3pspa=0.0)
    u, _p = feedforward.valve_feedforward(tight, cyl, x, force, TS, start)
    rest = slice(0, 100)          # the rod still, the force rising
    assert np.all(u[rest] > 0) and steady_valve_opening(cyl, tight, 0.0, force[50]) == 0.0


@pytest.mark.parametrize("j", [0, 1, 2])
def test_over_several_steps_a_sample_the_model_keeps_the_plans_impulse(circuit, j):
    """The same motion and forces, five chamber steps per sample: the force at each interval's
    end is the plan's less the impulse the model's force has had over the plan's so far (N s,
    the trapezoid on the model's steps of the pressures it returns, as the plant's velocity
    Verlet applies a force), per Ts; and that impulse error stays under a tenth of what
    matching the end forces alone lets it grow to (the pressures' path between the samples is
    not the plan's, and its error adds up sample after sample)."""
    params, cylinders = circuit
    cyl = cylinders[j]
    substeps = 5
    t = (TS / substeps) * np.arange(300 * substeps + 1)
    x = 0.4 * cyl.stroke + 0.05 * np.where(t > 0.5, np.sin(2 * np.pi * (t - 0.5) / 1.0), 0.0)
    force = cyl.sizing_force * (0.5 + 0.3 * np.minimum(t / 0.5, 1.0))
    mid = 0.5 * (params.relief_pressure_pa + params.tank_pressure_pa)
    start = ((force[0] + cyl.annulus_area * mid) / cyl.piston_area, mid)
    # the plan's impulse over each interval: the trapezoid on the model's steps (N s)
    ends = np.arange(0, t.size, substeps)
    step = 0.5 * (TS / substeps) * (force[1:] + force[:-1])
    planned = step.reshape(-1, substeps).sum(axis=1)
    u, p = feedforward.valve_feedforward(params, cyl, x, force[ends], TS, start, substeps,
                                         planned)
    assert np.all(np.abs(u) < 1.0)
    model = cyl.piston_area * p[:, 0] - cyl.annulus_area * p[:, 1]

    def excess(pressures):     # (N s) the model's impulse over the plan's, at every step
        miss = cyl.piston_area * pressures[:, 0] - cyl.annulus_area * pressures[:, 1] - force
        return np.concatenate([[0.0], np.cumsum(0.5 * (TS / substeps) * (miss[1:] + miss[:-1]))])

    target = force[ends[1:]] - excess(p)[ends[:-1]] / TS
    assert model[ends[1:]] == pytest.approx(target, rel=1e-9, abs=1e-6)
    _u, alone = feedforward.valve_feedforward(params, cyl, x, force[ends], TS, start, substeps,
                                              planned, impulse_gain=0.0)
    assert np.abs(excess(p)).max() < 0.1 * np.abs(excess(alone)).max()


def _steady_inverse_only(monkeypatch):
    """The feedforward before this one: the plan's mean rod velocity through the steady valve
    inverse at the planned force (compressibility and pressure state left out)."""
    build = reference.build_reference

    def steady(*args, **kwargs):
        ref = build(*args, **kwargs)
        return reference.Reference(**{**ref.__dict__, "valve_velocity": ref.hold_velocity})

    monkeypatch.setattr("planning.simulation.closed_loop.build_reference", steady)


def test_a_model_equal_to_the_plant_reproduces_the_plan(machine, digging, monkeypatch):
    """On the nominal plant (nominal masses, no payload, the machine file's circuit) the
    controller's model is the plant's hydraulics: feedforward alone tracks every rod to a
    micrometre or two, against millimetres for the steady inverse."""
    exact = simulate(machine, digging.joints, controller="none", hold_time=0.5)
    with monkeypatch.context() as patch:
        _steady_inverse_only(patch)
        steady = simulate(machine, digging.joints, controller="none", hold_time=0.5)
    assert exact.summary.max_abs_error.max() < 2e-6
    assert steady.summary.max_abs_error.max() > 1e-3


@pytest.mark.parametrize("controller", ["none", "tuned"])
def test_the_start_pose_held_still_stays_still(machine, digging, controller):
    """The plan's first pose held at rest for 2 s (no motion at all: the reference is zero
    error): the feedforward holds it against the leaks to well under a micrometre per rod
    (without the nominal leaks in its model it drifted about 1 mm per rod, 10-14 mm at the
    tooth, on feedforward alone)."""
    t = np.arange(0.0, 2.0 + 1e-9, 0.01)
    rest = np.zeros((t.size, 3))
    still = JointTrajectory(t, np.repeat(digging.joints.q[:1], t.size, axis=0), rest, rest,
                            rest)
    run = simulate(machine, still, controller=controller)
    assert run.summary.max_abs_error.max() < 1e-7
    assert np.abs(run.cylinders.velocity_actual).max() < 1e-6


def test_hydraulic_overrides_perturb_the_plant_not_the_controllers_model(machine, short_move,
                                                                         monkeypatch):
    """A sensitivity study changes the plant; the controller still plans with the machine file."""
    from planning.simulation import closed_loop

    seen = []
    original = closed_loop.build_reference

    def spy(machine, known, *args, **kwargs):
        seen.append(known.params)
        return original(machine, known, *args, **kwargs)

    monkeypatch.setattr(closed_loop, "build_reference", spy)
    softer = 0.5 * HydraulicParameters.from_machine(machine).bulk_modulus_pa
    nominal = simulate(machine, short_move.joints, controller="none")
    perturbed = simulate(machine, short_move.joints, controller="none",
                         hydraulics={"bulk_modulus_pa": softer})
    assert seen[0] == seen[1] == HydraulicParameters.from_machine(machine)
    # feedforward only: the commands are the controller's model's alone, so they must not move
    np.testing.assert_array_equal(nominal.cylinders.command, perturbed.cylinders.command)
    # the plant did change: a softer oil column tracks the same commands differently
    assert np.abs(nominal.cylinders.error - perturbed.cylinders.error).max() > 1e-6


def test_the_closed_loop_runs_equation_22(machine, short_move):
    """The loop runs ``pid_update`` and ``spool_command``: replayed on the simulated errors with
    the feedforward of ``build_reference`` (the controller planning for no payload), they give
    the simulated commands."""
    result = simulate(machine, short_move.joints, hold_time=0.3, payload_kg=300.0,
                      planned_payload_kg=0.0)
    plant, _nominal, _params, _cylinders = make_plant(machine)
    ref = build_reference(machine, plant, short_move.joints, TS, 0.3, with_mass=False)
    error = result.cylinders.error
    g = TUNED
    for j in range(3):
        integral = derivative = last = blocked = 0.0
        for k in range(error.shape[0]):
            c, integral, derivative = pid_update(g.kp[j], g.ki[j], g.kd[j], g.n[j], TS, integral,
                                                 derivative, last, error[k, j], blocked,
                                                 machine.max_speeds[j], k == 0)
            last = error[k, j]
            u, blocked = spool_command(ref.valve_velocity[k, j] + c, ref.valve_slope[k, j, 0],
                                       ref.valve_slope[k, j, 1])
            assert u == pytest.approx(result.cylinders.command[k, j], abs=1e-9)
    assert result.summary.plant_step_s == MAX_PLANT_STEP


@pytest.fixture(scope="module")
def presets(machine):
    from application.convert import plan_problem
    from application.schemas.plan import PlanRequest
    from application.settings import ApplicationSettings
    from planning.planners import plan as run_planner

    out = {}
    for name in ("paper-digging", "paper-levelling"):
        request = PlanRequest.model_validate({"scenario": name})
        out[name] = run_planner(plan_problem(request, machine,
                                             ApplicationSettings.from_environment()),
                                request.method).joints
    return out


@pytest.mark.parametrize("name", ["paper-digging", "paper-levelling"])
def test_the_default_pid_tracks_the_presets_to_5_mm_at_the_tooth(machine, presets, name):
    """The project's tracking goal on the two presets (a deterministic simulation, so a bound):
    the tooth within 5 mm in x and y, every rod well under 1 mm, no valve saturated."""
    s = simulate(machine, presets[name]).summary
    assert s.tip_max_abs_error_x <= 5e-3 and s.tip_max_abs_error_y <= 5e-3
    assert s.max_abs_error.max() < 0.6e-3
    assert not s.saturated
