"""/plan with cylinder-space waypoints, rod boundary rates, and the jerk fields."""


import numpy as np
import pytest

from tests import oracles
from tests.service.test_api import assert_error

JOINTS = [[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491], [0.1, -0.8, -0.2]]


@pytest.fixture(autouse=True, scope="module")
def _workers_ready(ready_client):
    """Wait for the workers' warm-up (``ready_client``) before the first heavy plan here."""


def _lengths(machine, q):
    return oracles.cylinder_lengths(machine, np.array(q)).tolist()


@pytest.mark.parametrize("method", ["quintic", "lspb", "toppra", "min_jerk"])
def test_cylinder_waypoints_plan_as_the_joint_waypoints_they_give(client, machine, method):
    lengths = _lengths(machine, JOINTS)
    by_rods = client.post("/plan", json={"method": method, "sample_time": 0.01, "path": {
        "kind": "cylinders", "waypoints": lengths}})
    assert by_rods.status_code == 200, by_rods.text
    by_joints = client.post("/plan", json={"method": method, "sample_time": 0.01, "path": {
        "kind": "joint", "waypoints": JOINTS}}).json()
    body = by_rods.json()
    for name in ("boom", "stick", "bucket"):
        rods = body["cylinders"][name]["length"]
        j = ["boom", "stick", "bucket"].index(name)
        assert rods[0] == pytest.approx(lengths[0][j], abs=1e-12)
        assert rods[-1] == pytest.approx(lengths[-1][j], abs=1e-8)   # min_jerk: its own 1e-11
        assert np.allclose(body["joints"][name]["angle"], by_joints["joints"][name]["angle"],
                           atol=1e-9)


def test_an_out_of_stroke_length_names_the_cylinder_and_its_stroke(client, machine):
    lengths = _lengths(machine, JOINTS[:2])
    lengths[1][1] = machine.cylinders[1].max_length + 0.01
    error = assert_error(client.post("/plan", json={"path": {"kind": "cylinders",
                                                             "waypoints": lengths}}),
                         422, "unreachable")
    assert "stick" in error["message"] and "waypoint 1" in error["message"]
    # where the client wrote it: waypoint 1, column 1 (was "path.waypoints.stick.1", a field
    # the request has no such shape for; found by the attack on a live server)
    assert error["field"] == "path.waypoints.1.1" and error["value"] == lengths[1][1]
    assert error["limit"] == [machine.cylinders[1].min_length, machine.cylinders[1].max_length]


def test_rod_boundary_rates_are_the_plans_rod_rates(client, machine):
    start = {"boom": 0.05, "stick": 0.1, "bucket": -0.05}
    end = {"boom": 0.0, "stick": -0.05, "bucket": 0.02}
    body = client.post("/plan", json={
        "path": {"kind": "joint", "waypoints": JOINTS[:2]}, "start_rod_velocity": start,
        "start_rod_acceleration": {"stick": 0.2}, "end_rod_velocity": end}).json()
    for name in ("boom", "stick", "bucket"):
        rods = body["cylinders"][name]
        assert rods["velocity"][0] == pytest.approx(start[name], abs=1e-12)
        assert rods["velocity"][-1] == pytest.approx(end[name], abs=1e-12)
        assert rods["acceleration"][0] == pytest.approx(0.2 if name == "stick" else 0.0,
                                                        abs=1e-12)
        # no end rod acceleration given: the joint one is the default zero (the rod's is then
        # the linkage's d2L/dtheta2 theta'^2)
        assert body["joints"][name]["acceleration"][-1] == pytest.approx(0.0, abs=1e-12)


def test_joint_and_rod_rates_for_the_same_end_are_refused(client):
    assert_error(client.post("/plan", json={
        "path": {"kind": "joint", "waypoints": JOINTS[:2]}, "start_velocity": {"boom": 0.1},
        "start_rod_velocity": {"boom": 0.1}}), 422, "invalid_request")


def test_rates_off_a_cartesian_path_are_a_422_naming_the_field(client):
    error = assert_error(client.post("/plan", json={
        "scenario": "paper-levelling", "method": "quintic",
        "start_velocity": {"boom": 0.1, "stick": 0.0, "bucket": 0.0}}), 422, "invalid_request",
        "start_velocity")
    assert "along the path" in error["message"]


@pytest.mark.parametrize("method, field", [("min_jerk", "start_rod_velocity"),
                                           ("lspb", "end_rod_acceleration")])
def test_a_refused_rod_rate_is_named_as_the_client_gave_it(client, machine, method, field):
    """A rod rate that must be zero is refused as the rod field, with the rod value sent and
    the limit 0 (it used to be named as the joint rate it converts to, with that value)."""
    error = assert_error(client.post("/plan", json={
        "scenario": "paper-levelling", "method": method, field: {"stick": 0.01}}),
        422, "invalid_request", f"{field}.stick")
    assert error["value"] == 0.01 and error["limit"] == 0.0


def test_rod_rates_off_a_cartesian_path_are_refused_in_rod_space(client, machine):
    """The closest rate along the path (the 422's limit) is given as rod rates: the tests'
    own linkage turns it back into a joint rate along the path's tangent."""
    sent = {"boom": 0.02, "stick": 0.0, "bucket": 0.0}
    error = assert_error(client.post("/plan", json={
        "scenario": "paper-levelling", "method": "quintic", "start_rod_velocity": sent}),
        422, "invalid_request", "start_rod_velocity")
    assert error["value"] == [0.02, 0.0, 0.0] and "along the path" in error["message"]
    joints = client.post("/plan", json={"scenario": "paper-levelling",
                                        "sample_time": 0.001}).json()["joints"]
    q0 = np.array([joints[name]["angle"][0] for name in ("boom", "stick", "bucket")])
    tangent = np.array([joints[name]["velocity"][1] for name in ("boom", "stick", "bucket")])
    step = 1e-6
    rates = np.array([(oracles.cylinder_lengths(machine, (q0 + step * e)[None])[0]
                       - oracles.cylinder_lengths(machine, (q0 - step * e)[None])[0])[j]
                      / (2 * step) for j, e in enumerate(np.eye(3))])      # dL_j/dtheta_j
    closest = np.array(error["limit"]) / rates
    sent_joint = np.array([0.02, 0.0, 0.0]) / rates
    along = tangent * (tangent @ sent_joint) / (tangent @ tangent)
    assert np.allclose(closest, along, rtol=1e-3, atol=1e-9)


@pytest.mark.parametrize("method", ["quintic", "lspb", "toppra", "min_jerk"])
def test_jerk_fields_are_refused_by_methods_that_cannot_honour_them(client, method):
    path = {"kind": "joint", "waypoints": JOINTS[:2]}
    assert_error(client.post("/plan", json={"method": method, "path": path,
                                            "limits": {"max_jerk": {"boom": 1.0}}}),
                 422, "invalid_request", "limits.max_jerk")
    assert_error(client.post("/plan", json={"method": method, "path": path,
                                            "start_jerk": {"boom": 1.0}}),
                 422, "invalid_request", "start_jerk")


def test_machines_state_each_cylinders_jerk_limit(client, machine):
    cylinders = client.get("/machines/boreks2201").json()["cylinders"]
    assert [cylinders[name]["max_jerk"] for name in ("boom", "stick", "bucket")] == \
        [c.max_jerk for c in machine.cylinders] == [5.0, 10.0, 25.0]


def _replan(client, method: str, share: int, rates: tuple[str, ...]):
    """A levelling plan, and a replan from its sample ``len(t) // share`` (in that sample's
    ``rates``) onto a new, longer line along the ground: (first, k, second) answers."""
    first = client.post("/plan", json={"scenario": "paper-levelling", "method": method}).json()
    k = len(first["t"]) // share
    state = {f"start_{rate}": {name: first["joints"][name][rate][k]
                               for name in ("boom", "stick", "bucket")} for rate in rates}
    x, y, psi = (first["tip"][key][k] for key in ("x", "y", "bucket_angle"))
    response = client.post("/plan", json={"method": method, **state, "path": {
        "kind": "levelling", "start": [x, y], "end": [0.8, y], "bucket_angle": psi}})
    assert response.status_code == 200, response.text
    second = response.json()
    for name in ("boom", "stick", "bucket"):
        for rate in ("angle", *rates):
            assert second["joints"][name][rate][0] == pytest.approx(
                first["joints"][name][rate][k], abs=1e-9)
    return first, k, second


def test_a_replan_through_the_api_is_continuous(client):
    """The service plans with the default load (dynamic limits on): a replan from a sample of a
    levelling plan starts in that sample's state."""
    _replan(client, "quintic", 2, ("velocity", "acceleration"))


@pytest.mark.parametrize("scenario", ["paper-digging", "paper-levelling"])
def test_jerk_limited_presets_report_their_rod_jerk_within_its_limit(client, scenario):
    response = client.post("/plan", json={"scenario": scenario, "method": "jerk_limited"})
    assert response.status_code == 200, response.text
    summary = response.json()["summary"]
    assert summary["method"] == "jerk_limited"
    for peak in summary["cylinders"].values():
        assert 0 < peak["peak_jerk"] <= peak["max_jerk"] * (1 + 1e-9)
        assert peak["peak_acceleration"] <= peak["max_acceleration"] * (1 + 1e-9)
    toppra = client.post("/plan", json={"scenario": scenario, "method": "toppra"}).json()
    assert summary["duration"] >= toppra["summary"]["duration"] * (1 - 1e-3)


def test_a_jerk_limited_replan_without_a_start_jerk_plans(client):
    """start_jerk not sent: free at the start (the default 0 was imposed, off the curved joint
    path of a tooth line: 422 "start_jerk does not lie along the path", a field never sent)."""
    _first, _k, second = _replan(client, "jerk_limited", 3, ("velocity", "acceleration"))
    assert second["summary"]["diagnostics"]["solver"][0]["start_jerk_held"] is False


def test_a_jerk_limited_replan_through_the_api_is_continuous_in_jerk(client):
    _first, _k, second = _replan(client, "jerk_limited", 3, ("velocity", "acceleration", "jerk"))
    for peak in second["summary"]["cylinders"].values():
        assert peak["peak_jerk"] <= peak["max_jerk"] * (1 + 1e-9)


def test_toppra_holds_a_stated_zero_start_acceleration_from_a_moving_start(client):
    """From a moving start TOPP-RA chooses the start acceleration when none is given (the law
    steps to the limits' s''), and holds one stated, zero included, for ``START_HOLD``: over the
    first sample interval, inside the hold, q(h) - q(0) - q'(0) h = q'' h^2 / 2 from the returned
    angles and the requested start velocity (no planner code involved) is zero; without the
    field it is the law's acceleration."""
    h = 1e-4
    velocity = {"boom": 0.15958658844202905, "stick": 0.22602227379505357,
                "bucket": 0.28887030400847413}
    body = {"method": "toppra", "sample_time": h, "start_velocity": velocity,
            "path": {"kind": "joint", "waypoints": [[0.1, -1.4, -0.8], [0.3491, -1.0472, -0.3491]]}}

    def start_acceleration(extra):
        answer = client.post("/plan", json={**body, **extra})
        assert answer.status_code == 200, answer.text
        q = np.array([answer.json()["joints"][n]["angle"][:2] for n in ("boom", "stick", "bucket")])
        v = np.array([velocity[n] for n in ("boom", "stick", "bucket")])
        return 2 * (q[:, 1] - q[:, 0] - v * h) / h**2

    free = start_acceleration({})
    held = start_acceleration({"start_acceleration": {"boom": 0, "stick": 0, "bucket": 0}})
    assert np.abs(free).max() > 0.5
    assert np.abs(held).max() < 1e-3 * np.abs(free).max()


@pytest.mark.parametrize("method", ["quintic", "lspb", "jerk_limited"])
def test_a_moving_start_on_a_tip_line_without_an_acceleration_keeps_its_path_speed(client,
                                                                                  machine,
                                                                                  method):
    """From a moving state on a levelling line with no start acceleration given, the plan starts
    at s'' = 0 (the joint acceleration a curved joint path needs at that speed, not 0, which no
    motion along the line has while it moves): the tooth tip, placed from the returned angles by
    the tests' own pin geometry, starts along y = -1.1 at the requested velocity with no
    acceleration. It was refused as an acceleration off the path the client never sent."""
    h = 5e-4
    velocity = {"boom": 0.33656742289879327, "stick": -1.1122694444299361,
                "bucket": 0.7757020215311431}
    body = {"method": method, "sample_time": h, "limits": {"dynamics": False},
            "start_velocity": velocity,
            "path": {"kind": "levelling", "start": [2.8351572609971174, -1.1], "end": [1.0, -1.1],
                     "bucket_angle": -2.4435}}
    answer = client.post("/plan", json=body)
    assert answer.status_code == 200, answer.text
    q = np.array([answer.json()["joints"][n]["angle"][:3] for n in ("boom", "stick", "bucket")]).T
    tip = oracles.world_pins(machine, q)["tip"]
    assert np.abs(tip[:, 1] + 1.1).max() < 1e-6
    speed = (tip[1, 0] - tip[0, 0]) / h
    acceleration = (tip[2, 0] - 2 * tip[1, 0] + tip[0, 0]) / h**2
    qd = np.array([velocity[n] for n in ("boom", "stick", "bucket")])
    eps = 1e-7      # the tip's own start speed, by differences of the geometry at q0 +- eps qd
    ahead, behind = (oracles.world_pins(machine, q[:1] + sign * eps * qd)["tip"][0, 0]
                     for sign in (1, -1))
    assert speed == pytest.approx((ahead - behind) / (2 * eps), rel=2e-3)
    assert abs(acceleration) < 0.05, acceleration   # |jerk| h, the joint-zero start gives ~1


BRAKING_LIMITS = {"dynamics": False,
                  "max_extend_speed": {"stick": 0.3443271937288598, "bucket": 0.1735809155925216},
                  "max_retract_speed": {"boom": 0.3188622834436372},
                  "max_acceleration": {"stick": 0.7136767183457463}}
BRAKING_LINE = [[0.07232008476004959, -1.7833955323597925, -0.7686954872582943],
                [0.652465873170391, -1.2622959338482178, 0.06810116413739298]]


def _rod_rates_by_differences(machine, body: dict) -> tuple[np.ndarray, np.ndarray]:
    """Rod velocities and accelerations (m/s, m/s^2) of an answer's joint angles, by central
    differences of the oracles' cylinder lengths (no derivative the service returns)."""
    q = np.array([body["joints"][name]["angle"] for name in ("boom", "stick", "bucket")]).T
    lengths, t = oracles.cylinder_lengths(machine, q), np.array(body["t"])
    h = np.diff(t)[0]
    inner = lengths[1:-2]                   # away from the last step, which may be shorter
    velocity = (lengths[2:-1] - lengths[:-3]) / (2 * h)
    acceleration = (lengths[2:-1] - 2 * inner + lengths[:-3]) / h**2
    return velocity, acceleration


@pytest.mark.parametrize("at", [0.628, 0.816])
def test_lspb_replans_from_its_own_brake_onto_the_rest_of_its_path(client, machine, at):
    """From a state of its own plan while it brakes at the stick's acceleration limit, LSPB onto
    the rest of the same line takes at most the time that plan had left (its remaining brake is
    a trapezoid that holds every limit: a witness), and holds the limits on the samples by
    finite differences of the oracles' geometry (F16: it answered "cannot brake to rest")."""
    source = {"path": {"kind": "joint", "waypoints": BRAKING_LINE}, "method": "lspb",
              "sample_time": 0.002, "limits": BRAKING_LIMITS}
    first = client.post("/plan", json=source).json()
    k = int(round(at / 0.002))
    names = ("boom", "stick", "bucket")
    state = {rate: {n: first["joints"][n][rate][k] for n in names}
             for rate in ("velocity", "acceleration")}
    replan = client.post("/plan", json={
        **source, "path": {"kind": "joint", "waypoints": [
            [first["joints"][n]["angle"][k] for n in names], BRAKING_LINE[1]]},
        "start_velocity": state["velocity"], "start_acceleration": state["acceleration"]})
    assert replan.status_code == 200, replan.text
    body = replan.json()
    left = first["summary"]["duration"] - first["t"][k]
    assert body["summary"]["duration"] <= left * (1 + 1e-6), (body["summary"]["duration"], left)
    velocity, acceleration = _rod_rates_by_differences(machine, body)
    extend = np.array([machine.max_speeds[0], *(BRAKING_LIMITS["max_extend_speed"][n]
                                                for n in names[1:])])
    retract = np.array([BRAKING_LIMITS["max_retract_speed"]["boom"], *machine.max_speeds[1:]])
    limit = np.where(velocity >= 0, extend, retract)
    assert np.all(np.abs(velocity) <= limit * (1 + 1e-4)), np.abs(velocity / limit).max()
    assert np.abs(acceleration[:, 1]).max() <= BRAKING_LIMITS["max_acceleration"]["stick"] * (
        1 + 1e-3)


def test_an_lspb_start_too_fast_to_brake_names_the_fastest_rate(client):
    """A start rate no trapezoid can brake from by the path's end (the last 0.12 s of a plan,
    1.6 times as fast) is a 422 naming start_velocity with the path rate and the fastest one
    that plans with the same start acceleration: just under it plans, just over it does not."""
    source = {"path": {"kind": "joint", "waypoints": BRAKING_LINE}, "method": "lspb",
              "sample_time": 0.002, "limits": BRAKING_LIMITS}
    first = client.post("/plan", json=source).json()
    names, k = ("boom", "stick", "bucket"), int(round(1.048 / 0.002))
    start = [first["joints"][n]["angle"][k] for n in names]
    tangent = np.subtract(BRAKING_LINE[1], start)
    speed = 1.6 * first["joints"]["stick"]["velocity"][k] / tangent[1]

    def from_rate(rate):
        return client.post("/plan", json={
            **source, "path": {"kind": "joint", "waypoints": [start, BRAKING_LINE[1]]},
            "start_velocity": dict(zip(names, (rate * tangent).tolist())),
            "start_acceleration": {n: first["joints"][n]["acceleration"][k] for n in names}})

    refused = from_rate(speed)
    assert refused.status_code == 422, refused.text
    error = refused.json()["error"]
    assert error["field"] == "start_velocity" and error["value"] == pytest.approx(speed)
    assert 0 < error["limit"] < speed
    assert from_rate(error["limit"] * (1 - 1e-4)).status_code == 200
    assert from_rate(error["limit"] * (1 + 1e-3)).status_code == 422


@pytest.mark.parametrize("method", ["toppra", "lspb"])
def test_a_rod_start_too_fast_along_the_path_names_the_fastest_rod_rates(client, method):
    """The fastest start a method can plan, named in the rod rates the client gave: the same
    direction, scaled; a start just under it plans, one just over it is refused."""
    path = {"kind": "joint", "waypoints": JOINTS[:2]}
    joints = client.post("/plan", json={"path": path, "sample_time": 0.001}).json()["cylinders"]
    along = np.array([joints[name]["velocity"][1] for name in ("boom", "stick", "bucket")])
    sent = (along / np.abs(along).max() * 0.6).tolist()

    def start(rates):
        return client.post("/plan", json={"path": path, "method": method, "start_rod_velocity":
                                           dict(zip(("boom", "stick", "bucket"), rates))})

    error = assert_error(start(sent), 422, "infeasible", "start_rod_velocity")
    assert error["value"] == pytest.approx(sent, rel=1e-12)
    fastest = np.array(error["limit"])
    scale = fastest / np.array(sent)
    assert np.allclose(scale, scale[0], rtol=1e-9) and 0.0 < scale[0] < 1.0
    assert start((fastest * (1 - 1e-3)).tolist()).status_code == 200
    assert start((fastest * (1 + 1e-2)).tolist()).status_code == 422
