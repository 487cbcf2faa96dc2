"""``simulate`` end to end: what the result holds, holding still, PID against feedforward alone
on a digging and a levelling plan, loads that make tracking worse, and refused inputs."""

import numpy as np
import pinocchio as pin
import pytest

from planning.errors import BudgetExceeded, InvalidProblem, Unreachable
from planning.kinematics.cylinders import cylinder_derivatives, cylinder_lengths
from planning.kinematics.tip import tip_pose
from planning.simulation import SimulationResult, simulate
from planning.simulation.bodies import lumped_bodies
from planning.simulation.controller import Controller, PidGains
from planning.simulation.hydraulics import HydraulicParameters
from planning.simulation.multibody import build_model
from planning.simulation.urdf import load_model, urdf_path
from planning.trajectory import JointTrajectory


def test_result_is_sampled_at_the_controller_rate_and_tips_are_simulated(machine, short_move):
    result = simulate(machine, short_move.joints, hold_time=0.2)
    assert isinstance(result, SimulationResult)
    t = result.t
    assert t[0] == short_move.joints.t[0] and np.allclose(np.diff(t), 0.005)
    assert t[-1] >= short_move.duration + 0.2 - 1e-9
    k = t.size
    c = result.cylinders
    for array in (result.joints.desired, result.joints.actual, c.desired, c.actual, c.error,
                  c.force, c.pressure_piston, c.pressure_rod, c.command):
        assert array.shape == (k, 3) and np.all(np.isfinite(array))
        assert not array.flags.writeable
    # rod displacements, desired minus actual; tips by FK of the simulated joints
    assert np.allclose(c.actual, cylinder_lengths(machine, result.joints.actual)
                       - machine.min_lengths, atol=1e-12)
    assert np.allclose(c.error, c.desired - c.actual)
    tip = tip_pose(machine, result.joints.actual)
    assert np.array_equal(result.tip.actual_x, tip[:, 0])
    assert np.allclose(result.tip.error_y, result.tip.desired_y - result.tip.actual_y)
    assert np.abs(result.tip.error_x).max() > 0       # not a copy of the plan
    first = np.searchsorted(t, short_move.joints.t)   # the plan's samples fall on the grid
    assert np.allclose(result.joints.desired[first[:-1]], short_move.joints.q[:-1], atol=1e-12)
    s = result.summary
    assert s.max_abs_error == pytest.approx(np.abs(c.error).max(axis=0))
    assert s.tip_max_abs_error_y == pytest.approx(np.abs(result.tip.error_y).max())
    assert s.peak_force == pytest.approx(np.abs(c.force).max(axis=0))
    assert np.all(np.abs(c.command) <= 1.0)
    assert s.real_time_factor > 0 and s.plant_steps == 5 * (k - 1) and s.plant_step_s == 1e-3
    assert s.oil_column_coupled_hz.shape == (3,) and np.all(s.oil_column_hz > 1.0)


def test_holding_still_the_pressures_carry_the_weight(machine, short_move):
    """After a move and 4 s of holding, the cylinders' net forces through dL/dtheta balance the
    gravity torque of the loaded machine (Pinocchio on the URDF, payload added there)."""
    result = simulate(machine, short_move.joints, hold_time=4.0, payload_kg=200.0)
    tail = slice(-100, None)     # the last 0.5 s
    q = result.joints.actual[tail]
    lever = cylinder_derivatives(machine, q)[1]
    urdf = load_model(urdf_path(machine).read_text())
    loaded = build_model(machine, lumped_bodies(machine, 200.0))
    data = loaded.createData()
    gravity = np.array([pin.computeGeneralizedGravity(loaded, data, row) for row in q])
    areas = np.array([[c.piston_area, c.annulus_area] for c in machine.cylinders])
    force = (areas[:, 0] * result.cylinders.pressure_piston[tail]
             - areas[:, 1] * result.cylinders.pressure_rod[tail])
    torque = force * lever
    assert np.abs(torque.mean(axis=0) - gravity.mean(axis=0)).max() \
        < 0.005 * np.abs(gravity).max()
    assert np.abs(result.cylinders.velocity_actual[tail]).max() < 5e-3
    # the URDF's empty machine weighs less: the balance is the payload's, not a copy
    empty = pin.computeGeneralizedGravity(urdf, urdf.createData(), q[-1])
    assert np.all(np.abs(empty) < np.abs(gravity[-1]))


@pytest.mark.parametrize("plan_name", ["digging", "levelling"])
def test_pid_at_least_halves_the_peak_rod_error_of_feedforward_alone(machine, plan_name,
                                                                     request):
    """On a plant the controller's model does not know (leaks three times the machine file's,
    masses 20 % over the nominal): on the nominal plant the feedforward alone tracks to a few
    hundredths of a millimetre, and the PID has nothing to halve."""
    plan = request.getfixturevalue(plan_name)
    params = HydraulicParameters.from_machine(machine)
    unknown = dict(hold_time=0.5, model_error=1.2, hydraulics={
        "valve_leakage_m3pspa": 3.0 * params.valve_leakage_m3pspa,
        "cylinder_leakage_m3pspa": 3.0 * params.cylinder_leakage_m3pspa})
    alone = simulate(machine, plan.joints, controller="none", **unknown)
    pid = simulate(machine, plan.joints, controller="pid", **unknown)
    assert pid.summary.max_abs_error.max() <= 0.5 * alone.summary.max_abs_error.max()
    assert pid.summary.rms_error.max() <= 0.5 * alone.summary.rms_error.max()
    for result in (alone, pid):
        assert not result.summary.saturated


def test_payload_soil_and_mass_errors_raise_the_tracking_error(machine, digging):
    """A payload, soil or mass error the controller's model does not know (it plans for an
    empty bucket and no soil here)."""
    base = simulate(machine, digging.joints)
    assert base.summary.soil is None
    unplanned = dict(planned_payload_kg=0.0, planned_soil=None)
    for kwargs in (dict(payload_kg=450.0, **unplanned), dict(soil="II", **unplanned),
                   dict(model_error=1.3)):
        worse = simulate(machine, digging.joints, **kwargs)
        assert worse.summary.max_abs_error.max() > 1.5 * base.summary.max_abs_error.max(), kwargs
        assert worse.summary.tip_max_abs_error_y > base.summary.tip_max_abs_error_y
    heavier = simulate(machine, digging.joints, soil="IV", **unplanned)
    lighter = simulate(machine, digging.joints, soil="I", **unplanned)
    assert heavier.summary.max_abs_error.max() > lighter.summary.max_abs_error.max()
    assert heavier.summary.peak_pressure.max() > lighter.summary.peak_pressure.max()


def test_ideal_force_actuator_with_the_exact_model_tracks_by_feedforward(machine, levelling):
    """No friction, nominal masses: inverse dynamics alone reproduces the plan (to the
    zero-order hold); a 30 % mass error does not."""
    exact = simulate(machine, levelling.joints, controller="none", actuator="force",
                     friction=False)
    assert exact.summary.max_abs_error.max() < 5e-5
    assert max(exact.summary.tip_max_abs_error_x, exact.summary.tip_max_abs_error_y) < 1e-4
    wrong = simulate(machine, levelling.joints, controller="none", actuator="force",
                     friction=False, model_error=1.3)
    assert wrong.summary.max_abs_error.max() > 10 * exact.summary.max_abs_error.max()
    assert not exact.summary.valve_saturated.any()


def test_unstable_gains_are_reported_as_divergence(machine, short_move):
    """A position gain far past the velocity loop's bandwidth: the loop goes unstable and the run
    stops with a clear error once a joint leaves its range (a saturating valve would instead
    limit-cycle, so the ideal force actuator is used)."""
    wild = PidGains("wild", (2000.0,) * 3, (0.0,) * 3, (0.0,) * 3, (100.0,) * 3)
    with pytest.raises(InvalidProblem, match="diverged"):
        simulate(machine, short_move.joints, controller=wild, actuator="force", hold_time=2.0)


def test_bad_inputs_are_refused(machine, short_move):
    plan = short_move.joints
    with pytest.raises(InvalidProblem, match="payload"):
        simulate(machine, plan, payload_kg=-1.0)
    with pytest.raises(InvalidProblem, match="unknown soil"):
        simulate(machine, plan, soil="peat")
    with pytest.raises(InvalidProblem, match="unknown actuator"):
        simulate(machine, plan, actuator="electric")
    with pytest.raises(InvalidProblem, match="plant step"):
        simulate(machine, plan, plant_step=2e-3)
    with pytest.raises(InvalidProblem, match="disagrees"):
        simulate(machine, plan, controller=Controller("none", None, 0.01), sample_time=0.005)
    with pytest.raises(InvalidProblem, match="model_error"):
        simulate(machine, plan, model_error=(1.0, 1.0))
    with pytest.raises(InvalidProblem):
        simulate(machine, plan, model_error=-0.5)
    outside = JointTrajectory(plan.t, plan.q + np.array([0.0, 2.0, 0.0]), plan.qd, plan.qdd,
                              plan.qddd)
    with pytest.raises(Unreachable):
        simulate(machine, outside)
    # the compiled loop runs 34 s of machine time in tens of ms: a budget of 0.1 ms is
    # certainly spent before the last of its 100-sample chunks
    with pytest.raises(BudgetExceeded) as info:
        simulate(machine, plan, hold_time=30.0, time_budget_s=1e-4)
    assert info.value.field == "time_budget_s" and info.value.value > 1e-4
