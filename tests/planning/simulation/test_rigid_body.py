"""The rigid-body plant: lumped masses, the Pinocchio model against the project's kinematics, and
the committed URDF against the programmatic model."""

import numpy as np
import pinocchio as pin
import pytest

from planning.errors import InvalidProblem
from planning.kinematics.tip import tip_pose
from planning.simulation.bodies import lumped_bodies
from planning.simulation.multibody import TIP_FRAME, build_model
from planning.simulation.plant import build_plant, soil_torques
from planning.simulation.hydraulics import HydraulicParameters, cylinder_hydraulics
from planning.simulation.linkage_table import linkage_table
from planning.simulation.soil import SOILS, tooth_force
from planning.simulation.urdf import load_model, main, urdf_path, urdf_text
from tests.oracles import rotate
from tests.planning.test_linkage import random_joints


def test_lumping_keeps_every_moving_mass_and_its_first_moment(machine):
    bodies = lumped_bodies(machine)
    pins = machine.pins
    boom, stick, bucket = (c.mass for c in machine.cylinders)
    linkage = machine.extras["rocker_and_link_mass_kg"]
    moving = (sum(b.mass for b in machine.bodies) + boom / 2 + stick + bucket + linkage)
    assert sum(b.mass for b in bodies) == pytest.approx(moving, rel=1e-12)
    # first moment of the boom: its own mass at its centre plus halves at A2 and B1
    own = machine.bodies[0]
    moment = (own.mass * np.array(own.com) + boom / 2 * np.array(pins["boom"]["A2"])
              + stick / 2 * np.array(pins["boom"]["B1"]))
    assert np.array(bodies[0].com) * bodies[0].mass == pytest.approx(moment, rel=1e-12)
    # parallel axis: the boom's z inertia about its new centre
    c = np.array(bodies[0].com)
    izz = own.inertia + own.mass * np.sum((np.array(own.com) - c) ** 2) + sum(
        m * np.sum((np.array(p) - c) ** 2) for m, p in ((boom / 2, pins["boom"]["A2"]),
                                                         (stick / 2, pins["boom"]["B1"])))
    assert bodies[0].inertia_zz == pytest.approx(izz, rel=1e-12)


def test_payload_and_mass_scale_change_only_the_plant(machine):
    nominal = lumped_bodies(machine)
    heavy = lumped_bodies(machine, payload_kg=450.0, mass_scale=(1.1, 1.0, 1.0))
    assert heavy[0].mass == pytest.approx(1.1 * nominal[0].mass)
    assert heavy[1].mass == nominal[1].mass
    assert heavy[2].mass == pytest.approx(nominal[2].mass + 450.0)
    with pytest.raises(InvalidProblem):
        lumped_bodies(machine, payload_kg=-1.0)
    with pytest.raises(InvalidProblem):
        lumped_bodies(machine, mass_scale=(1.0, 0.0, 1.0))


def test_model_frames_follow_the_project_conventions(machine):
    model = build_model(machine)
    data = model.createData()
    tip = model.getFrameId(TIP_FRAME)
    for q in random_joints(machine, 50, seed=11):
        pin.framesForwardKinematics(model, data, q)
        assert data.oMf[tip].translation[:2] == pytest.approx(tip_pose(machine, q)[:2],
                                                              abs=1e-12)
    # gravity pulls along -y: the potential energy rises with the boom
    low = pin.computePotentialEnergy(model, data, np.array([-0.5, -1.5, -1.0]))
    high = pin.computePotentialEnergy(model, data, np.array([0.5, -1.5, -1.0]))
    assert high - low > 0


def test_gravity_torque_matches_the_weight_of_the_bodies(machine):
    """Gravity at the boom joint is the moment of every lumped weight about O1 (vector sums)."""
    bodies = lumped_bodies(machine)
    model = build_model(machine)
    q = random_joints(machine, 20, seed=12)
    for row in q:
        angles = np.cumsum(row)
        origins = [np.zeros(2), rotate(angles[0], machine.pins["boom"]["O2"])]
        origins.append(origins[1] + rotate(angles[1], machine.pins["stick"]["O3"]))
        centres = [o + rotate(a, b.com) for o, a, b in zip(origins, angles, bodies)]
        moment = sum(b.mass * 9.81 * c[0] for b, c in zip(bodies, centres))
        g = pin.computeGeneralizedGravity(model, model.createData(), row)
        assert g[0] == pytest.approx(moment, rel=1e-12)


def test_committed_urdf_loads_and_matches_the_programmatic_model(machine):
    path = urdf_path(machine)
    assert path.read_text() == urdf_text(machine), \
        "planning/models/boreks2201.urdf is stale: run python -m planning.simulation.urdf"
    assert main(["--check"]) == 0
    from_file = pin.buildModelFromUrdf(str(path))
    from_file.gravity = pin.Motion(np.array([0.0, -9.81, 0.0]), np.zeros(3))
    from_text = load_model(path.read_text())
    model = build_model(machine)
    for other in (from_file, from_text):
        assert other.nq == 3 and [n for n in other.names][1:] == ["boom", "stick", "bucket"]
        a, b = model.createData(), other.createData()
        for q in random_joints(machine, 200, seed=13):
            assert np.abs(pin.crba(model, a, q) - pin.crba(other, b, q)).max() < 1e-9
            assert np.abs(pin.computeGeneralizedGravity(model, a, q)
                          - pin.computeGeneralizedGravity(other, b, q)).max() < 1e-9
        assert other.lowerPositionLimit == pytest.approx(machine.joint_limits[:, 0])
        assert other.upperPositionLimit == pytest.approx(machine.joint_limits[:, 1])


def test_soil_torques_are_the_transposed_tip_jacobian_of_the_tooth_force(machine):
    model = build_model(machine)
    params = HydraulicParameters.from_machine(machine)
    plant = build_plant(machine, model, linkage_table(machine), params,
                        cylinder_hydraulics(machine, params, model), SOILS["III"],
                        machine.extras["bucket_width_m"])
    data = model.createData()
    frame = model.getFrameId(TIP_FRAME)
    rng = np.random.default_rng(14)
    checked = 0
    for q in random_joints(machine, 400, seed=15):
        if tip_pose(machine, q)[1] > -machine.o1_height - 0.05:
            continue
        w = rng.normal(size=3)
        jacobian = pin.computeFrameJacobian(model, data, q, frame,
                                            pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:2]
        velocity = jacobian @ w
        force = tooth_force(plant.soil_resistance_per_depth, plant.soil_normal_ratio,
                            plant.ground_y, tip_pose(machine, q)[1], *velocity)
        assert np.dot(force, velocity) < 0   # it resists the motion
        expected = jacobian.T @ np.array(force)
        assert soil_torques(plant, q, w) == pytest.approx(expected, rel=1e-9, abs=1e-6)
        checked += 1
    assert checked > 50
