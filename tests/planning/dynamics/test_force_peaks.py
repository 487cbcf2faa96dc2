"""The summary's force peaks are those of the motion returned (found by an attack on main: a
summary below its own samples by up to 4e-4), against an independent reference.

Reference: Pinocchio's RNEA on the URDF (``urdf_model``) at the returned motion
(``PlanResult.motion.at``), mapped to rod forces by dL/dθ from plain vector geometry of the pins
(``tests/oracles.py``, central differences), plus the simulator's seal friction from the machine
file, on a grid of 20,001 times and then nested grids around the largest value.
"""

import numpy as np
import pinocchio as pin
import pytest

from planning.dynamics.load import Load
from planning.paths.tip_paths import LinePath, ParabolaPath
from planning.planners import plan
from planning.planners.problem import CartesianPath, PlanProblem, RodLimits
from planning.simulation.hydraulics import machine_cylinders
from tests.oracles import cylinder_lengths
from tests.planning.dynamics.urdf_model import urdf_model

PATHS = {
    "levelling": CartesianPath((LinePath((3.5, -1.1), (1.0, -1.1), (-2.4435, -2.4435)),),
                               "levelling"),
    "digging": CartesianPath((ParabolaPath((3.8, -1.1), (1.8, -1.1), 0.3,
                                           (-1.9198621771937625, -np.pi)),), "digging"),
}


def _forces(machine, model, motion, t):
    q, qd, qdd = motion.at(np.atleast_1d(t))[:3]
    data = model.createData()
    tau = np.array([pin.rnea(model, data, a, b, c) for a, b, c in zip(q, qd, qdd)])
    lever = np.zeros_like(q)
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = 1e-6
        lever[:, j] = (cylinder_lengths(machine, q + dq)[:, j]
                       - cylinder_lengths(machine, q - dq)[:, j]) / 2e-6
    cylinders = machine_cylinders(machine)
    v = lever * qd
    friction = np.array([[c.coulomb * np.tanh(v[k, j] / machine.extras[
        "friction_smoothing_speed_mps"]) + c.viscous * v[k, j] for j, c in enumerate(cylinders)]
        for k in range(len(q))])
    return tau / lever + friction


def _peak(machine, model, motion, column):
    t = np.linspace(0.0, motion.duration, 20_001)
    for _ in range(4):
        values = np.abs(_forces(machine, model, motion, t)[:, column])
        k = int(np.argmax(values))
        t = np.linspace(t[max(k - 1, 0)], t[min(k + 1, t.size - 1)], 201)
    return float(values[k])


@pytest.mark.parametrize("method", ["quintic", "lspb", "toppra"])
@pytest.mark.parametrize("path", sorted(PATHS))
def test_force_peaks_are_the_motions_and_never_below_a_sample(machine, method, path):
    payload = 200.0
    result = plan(PlanProblem(machine, PATHS[path], RodLimits.of(machine), load=Load(payload)),
                  method)
    peaks = result.force_peaks
    assert np.all(peaks.peak_force >= np.abs(result.forces).max(axis=0))
    model = urdf_model(machine, payload)
    for column in range(3):
        assert peaks.peak_force[column] == pytest.approx(
            _peak(machine, model, result.motion, column), rel=1e-6)


def test_force_peaks_do_not_depend_on_the_sampling(machine):
    """The attack's F39: a short quintic whose samples (0.5 s apart: its two ends) bracket no
    maximum; its summary's peak forces moved with the sampling (6e-9 below the fine samples'
    here, 1.9e-6 on the attack's 450 kg move). Now the same to 1e-10 whatever the samples, and
    within 1e-7 of the RNEA reference (whose seal friction, smoothed by tanh, is the planner's
    to ~3e-9)."""
    from planning.planners.problem import JointPath

    waypoints = np.array([[-0.21816892573394475, -1.6145940938891274, -0.9594989476560375],
                          [-0.20816892573394474, -1.6045940938891274, -0.9494989476560375]])
    peaks = {}
    for sample_time in (0.5, 0.05, 0.001):
        result = plan(PlanProblem(machine, JointPath(waypoints), RodLimits.of(machine),
                                  load=Load(0.0), sample_time=sample_time), "quintic")
        peaks[sample_time] = result.force_peaks.peak_force
    for sample_time in (0.5, 0.05):
        np.testing.assert_allclose(peaks[sample_time], peaks[0.001], rtol=1e-10)
    model = urdf_model(machine, 0.0)
    for column in range(3):
        assert peaks[0.5][column] == pytest.approx(_peak(machine, model, result.motion, column),
                                                   rel=1e-7)


def test_a_valve_that_cannot_move_the_rod_has_an_unbounded_ratio(machine):
    """A plan made without dynamic limits whose boom needs 11 x its relief force: the open
    valve cannot move that rod at all there (its speed by the simulator's valve law, found here
    at the samples, is 0), so the ratio of rod speed to it grows without bound as the force
    nears that edge and the summary's peak is infinite (it was a finite F / F_zero that the
    motion next to the edge exceeded 2x, F33; before that 1.8e308), the force ratio over 1."""
    from planning.planners.problem import JointPath
    from planning.simulation.hydraulics import HydraulicParameters, open_valve_speed_squared
    from planning.simulation.soil import SOILS

    problem = PlanProblem(machine, JointPath(np.array([
        [-0.6532595844568877, -1.6439409963706022, 0.5382849458048393],
        [0.6965430211231729, -1.1691300462890144, -0.831052635944534]])), RodLimits.of(machine),
        load=Load(450.0, SOILS["II"]), dynamic_limits=False)
    result = plan(problem, "toppra")
    params = HydraulicParameters.from_machine(machine)
    boom = machine_cylinders(machine)[0]
    velocity, force = result.cylinders.velocity[:, 0], result.forces[:, 0]
    blocked = [k for k in range(velocity.size) if velocity[k] != 0.0
               and open_valve_speed_squared(boom, params, force[k], velocity[k] >= 0) <= 0.0]
    assert blocked
    assert result.force_peaks.peak_valve_ratio[0] == np.inf
    assert result.force_peaks.peak_force_ratio[0] > 1.0


def test_an_unbounded_valve_ratio_is_null_in_the_answer(client):
    """The attack's F33 request (a kinematic plan whose boom valve cannot move the rod against
    580 kg somewhere): `peak_valve_ratio` is null for that cylinder, finite for the others."""
    body = {"path": {"kind": "levelling", "start": [4.243621189851894, -2.552616192365385],
                     "end": [4.180487968736119, -1.462834092594271],
                     "bucket_angle": -0.7207955784620985},
            "method": "quintic", "sample_time": 0.02,
            "limits": {"dynamics": False, "max_retract_speed": {"stick": 0.11911218901072795}},
            "load": {"payload": 579.6334075527977}}
    response = client.post("/plan", json=body)
    assert response.status_code == 200, response.text
    summary = response.json()["summary"]["cylinders"]
    assert summary["boom"]["peak_valve_ratio"] is None
    assert summary["boom"]["peak_force_ratio"] > 1.0
    for name in ("stick", "bucket"):
        assert np.isfinite(summary[name]["peak_valve_ratio"])


def _valve_ratios(machine, model, motion, t):
    """|v| / the open valve's speed at the reference force (the machine's valve law), (N, 3)."""
    from planning.simulation.hydraulics import HydraulicParameters, open_valve_speed_squared

    params = HydraulicParameters.from_machine(machine)
    q, qd = motion.at(np.atleast_1d(t))[:2]
    force = _forces(machine, model, motion, t)
    lever = np.column_stack([(cylinder_lengths(machine, q + 1e-6 * e)[:, j]
                              - cylinder_lengths(machine, q - 1e-6 * e)[:, j]) / 2e-6
                             for j, e in enumerate(np.eye(3))])
    v = lever * qd
    open_speed = np.column_stack([np.sqrt(np.maximum(open_valve_speed_squared(
        cylinder, params, force[:, j], True) * (v[:, j] >= 0) + open_valve_speed_squared(
        cylinder, params, force[:, j], False) * (v[:, j] < 0), 0.0))
        for j, cylinder in enumerate(machine_cylinders(machine))])
    return np.abs(v) / open_speed


@pytest.mark.parametrize("dynamics", [False, True])
def test_a_valve_peak_at_an_acceleration_switch_between_samples_is_found(machine, dynamics):
    """TOPP-RA switches s'' between its grid points: the rod force, and the valve ratio with it,
    jumps there, and its peak is the value on one side of the switch, between two samples (the
    attack found the summary 2.5 % below the motion, dynamics off, and 7.7e-7 with them on).
    Reference: the valve ratio from the independent forces on 400,001 times, then 2,001 times
    around each of the 40 highest."""
    problem = PlanProblem(machine, CartesianPath((ParabolaPath(
        (0.09189248839438824, -3.1917855205019983), (0.2705776416371326, -2.7406052705022255),
        -0.13928530964306526, (-3.924736252193589, -2.7716470456818323)),), "digging"),
        RodLimits.of(machine, max_extend_speed=[0.07531258743597911, None, 0.3695146205862135]),
        load=Load(0.0), dynamic_limits=dynamics, sample_time=0.005)
    result = plan(problem, "toppra")
    model = urdf_model(machine, 0.0)
    t = np.linspace(0.0, result.motion.duration, 400_001)
    ratios = _valve_ratios(machine, model, result.motion, t)
    for column in range(3):
        best = ratios[:, column].max()
        for k in np.argsort(-ratios[:, column])[:40]:
            around = np.linspace(t[max(k - 1, 0)], t[min(k + 1, t.size - 1)], 2_001)
            best = max(best, _valve_ratios(machine, model, result.motion, around)[:, column].max())
        assert result.force_peaks.peak_valve_ratio[column] >= best * (1.0 - 1e-9)
        assert result.force_peaks.peak_valve_ratio[column] <= best * (1.0 + 1e-6)
