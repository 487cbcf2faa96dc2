"""The ``backhoe`` command line: its tables, files and errors against the service's own work."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import orjson
import pydantic
import pytest

from application.answers import make_plan, make_simulation
from application.schemas.plan import PlanRequest
from application.schemas.simulate import SimulateRequest
from application.settings import ApplicationSettings
from backhoe_cli.main import main

BACKHOE = Path(sys.executable).with_name("backhoe")
PAPER_FIGURES = [
    "fig04_paths.png",
    "fig05_digging_rod_displacement.png", "fig06_digging_rod_velocity.png",
    "fig07_digging_rod_acceleration.png", "fig08_digging_rod_tracking_error.png",
    "fig09_digging_tip_error.png",
    "fig10_levelling_rod_displacement.png", "fig11_levelling_rod_velocity.png",
    "fig12_levelling_rod_acceleration.png", "fig13_levelling_rod_tracking_error.png",
    "fig14_levelling_tip_error.png",
    "methods_digging.png", "methods_levelling.png",
]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def settings():
    return ApplicationSettings.from_environment()


def planned(catalog, settings, body: dict) -> dict:
    return make_plan(catalog, settings, PlanRequest.model_validate(body))


def table_row(text: str, label: str) -> list[str]:
    """The cells after ``label`` on the table line that starts with it."""
    for line in text.splitlines():
        if line.startswith(label):
            return line[len(label):].split()
    raise AssertionError(f"no row {label!r} in:\n{text}")


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_plan_table_shows_the_plans_duration_and_peaks(capsys, catalog, settings):
    code, out, _ = run(capsys, "plan", "--scenario", "paper-digging", "--sample-time", "0.01")
    payload = planned(catalog, settings, {"scenario": "paper-digging", "sample_time": 0.01})
    assert code == 0
    s = payload["summary"]
    assert float(table_row(out, "duration (s)")[0]) == pytest.approx(s["duration"], abs=5e-5)
    assert int(table_row(out, "samples")[0]) == s["sample_count"]
    limit, peak = map(float, table_row(out, "stick rod peak acceleration (m/s^2)"))
    assert limit == pytest.approx(s["cylinders"]["stick"]["max_acceleration"], abs=5e-4)
    assert peak == pytest.approx(s["cylinders"]["stick"]["peak_acceleration"], abs=5e-5)
    assert "quintic" in out.splitlines()[1]          # the scenario's method, as the header says


def test_plan_compares_methods_in_one_table(capsys, catalog, settings):
    code, out, _ = run(capsys, "plan", "--scenario", "paper-levelling",
                       "--method", "quintic,toppra", "--sample-time", "0.02")
    assert code == 0
    assert out.splitlines()[1].split()[-2:] == ["quintic", "toppra"]
    durations = [float(cell) for cell in table_row(out, "duration (s)")]
    expected = [planned(catalog, settings, {"scenario": "paper-levelling", "method": m,
                                            "sample_time": 0.02})["summary"]["duration"]
                for m in ("quintic", "toppra")]
    assert durations == pytest.approx(expected, abs=5e-5)
    assert durations[1] < durations[0]               # time-optimal is faster


def test_request_file_with_flags_overriding_it(capsys, tmp_path, catalog, settings):
    body = {"path": {"kind": "joint", "waypoints": [[0.0, -1.5708, -1.0472],
                                                    [0.3491, -1.0472, -0.3491]]},
            "duration": 3.0, "sample_time": 0.1}
    request = tmp_path / "request.json"
    request.write_bytes(orjson.dumps(body))
    code, out, _ = run(capsys, "plan", "--request", str(request), "--duration", "4.5")
    assert code == 0
    assert float(table_row(out, "duration (s)")[0]) == 4.5
    expected = planned(catalog, settings, {**body, "duration": 4.5})["summary"]
    assert int(table_row(out, "samples")[0]) == expected["sample_count"] == 46


def test_csv_has_units_and_the_payloads_samples(capsys, tmp_path, catalog, settings):
    out_file = tmp_path / "plan.csv"
    code, out, _ = run(capsys, "plan", "--scenario", "paper-digging", "--out", str(out_file))
    payload = planned(catalog, settings, {"scenario": "paper-digging"})
    assert code == 0 and f"wrote {out_file}" in out
    header, *rows = out_file.read_text().splitlines()
    columns = header.split(",")
    assert columns[0] == "t [s]"
    assert all(re.fullmatch(r"[\w.]+ \[[^\]]+\]", column) for column in columns)
    assert "cylinders.stick.velocity [m/s]" in columns
    assert len(rows) == payload["summary"]["sample_count"] == payload["t"].size
    data = np.loadtxt(out_file, delimiter=",", skiprows=1)
    np.testing.assert_allclose(data[:, 0], payload["t"], rtol=1e-11, atol=1e-12)
    stick = data[:, columns.index("cylinders.stick.velocity [m/s]")]
    np.testing.assert_allclose(stick, payload["cylinders"]["stick"]["velocity"], rtol=1e-10,
                               atol=1e-12)
    angle = data[:, columns.index("joints.bucket.angle [rad]")]
    np.testing.assert_allclose(angle, payload["joints"]["bucket"]["angle"], rtol=1e-10)


def test_json_out_is_the_payload(capsys, tmp_path, catalog, settings):
    out_file = tmp_path / "plan.json"
    assert run(capsys, "plan", "--scenario", "paper-levelling", "--sample-time", "0.05",
               "--out", str(out_file))[0] == 0
    written = orjson.loads(out_file.read_bytes())
    payload = planned(catalog, settings, {"scenario": "paper-levelling", "sample_time": 0.05})
    assert written["summary"]["duration"] == payload["summary"]["duration"]
    np.testing.assert_array_equal(written["cylinders"]["boom"]["length"],
                                  payload["cylinders"]["boom"]["length"])


def test_joint_trajectory_positions_are_the_planned_angles(capsys, tmp_path, catalog, settings):
    out_file = tmp_path / "trajectory.json"
    code, _, _ = run(capsys, "plan", "--scenario", "paper-digging", "--sample-time", "0.02",
                     "--format", "joint_trajectory", "--out", str(out_file))
    assert code == 0
    trajectory = orjson.loads(out_file.read_bytes())
    payload = planned(catalog, settings, {"scenario": "paper-digging", "sample_time": 0.02})
    assert trajectory["joint_names"] == ["boom", "stick", "bucket"]
    points = trajectory["points"]
    assert len(points) == payload["t"].size
    angles = np.stack([payload["joints"][n]["angle"] for n in ("boom", "stick", "bucket")], 1)
    np.testing.assert_array_equal([p["positions"] for p in points], angles)
    times = [p["time_from_start"]["sec"] + p["time_from_start"]["nanosec"] * 1e-9 for p in points]
    np.testing.assert_allclose(times, payload["t"], atol=1e-9)


def test_too_short_a_duration_names_the_field_and_the_limit(capsys, catalog, settings):
    code, out, err = run(capsys, "plan", "--scenario", "paper-digging", "--duration", "0.5")
    shortest = planned(catalog, settings, {"scenario": "paper-digging"})["summary"]["duration"]
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "duration" in err and "value 0.5" in err
    assert f"limit {shortest:.6g}" in err


@pytest.mark.parametrize("argv, field, limit", [
    (["plan", "--scenario", "paper-digging", "--sample-time", "5"], "sample_time", "limit 1"),
    (["plan", "--scenario", "paper-digging", "--duration", "0"], "duration", "limit 0.001"),
    (["plan", "--scenario", "paper-digging", "--method", "bogus"], "method", "quintic"),
    (["simulate", "--scenario", "paper-digging", "--payload", "9000"], "payload", "limit 5000"),
    (["plan", "--scenario", "nowhere"], "scenario", "paper-digging"),
    (["plan", "--scenario", "paper-digging", "--out", "x.txt"], "--out", ".csv"),
])
def test_invalid_requests_exit_2_with_one_line(capsys, argv, field, limit):
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert field in err and limit in err


def test_a_failing_method_of_a_comparison_is_reported_in_the_table(capsys):
    code, out, _ = run(capsys, "plan", "--scenario", "paper-digging", "--duration", "1.4",
                       "--method", "quintic,toppra")
    assert code == 2                                  # quintic cannot make it in 1.4 s
    assert table_row(out, "duration (s)") == ["failed", "1.4000"]
    assert "quintic failed: infeasible: duration" in out


def test_simulate_table_matches_make_simulation(capsys, tmp_path, catalog, settings):
    out_file = tmp_path / "run.csv"
    code, out, _ = run(capsys, "simulate", "--scenario", "paper-levelling", "--payload", "200",
                       "--soil", "II", "--out", str(out_file))
    assert code == 0
    payload = make_simulation(catalog, settings, SimulateRequest.model_validate(
        {"plan": {"scenario": "paper-levelling"}, "controller": {"kind": "pid"}, "payload": 200,
         "soil": {"category": "II"}}))
    s = payload["summary"]
    for name in ("boom", "stick", "bucket"):
        cells = table_row(out, name + " ")
        assert float(cells[0]) == pytest.approx(s["cylinders"][name]["max_abs_error"] * 1e3,
                                                abs=0.006)
        assert cells[3] == ("yes" if s["cylinders"][name]["valve_saturated"] else "no")
    assert f"x {s['tip_max_abs_error_x'] * 1e3:.2f} mm" in out
    assert "real-time factor" in out
    header, *rows = out_file.read_text().splitlines()
    assert header.startswith("t [s],") and "cylinders.stick.error [m]" in header
    assert len(rows) == payload["t"].size


def test_simulate_joint_trajectory_and_controller_flags(capsys, tmp_path):
    out_file = tmp_path / "sim.json"
    code, out, _ = run(capsys, "simulate", "--scenario", "paper-digging", "--controller", "none",
                       "--format", "joint_trajectory", "--out", str(out_file))
    assert code == 0 and "controller none" in out
    trajectory = orjson.loads(out_file.read_bytes())
    assert trajectory["joint_names"] == ["boom", "stick", "bucket"]
    assert all(len(p["effort"]) == 3 for p in trajectory["points"])


def test_simulate_flags_for_actuator_model_error_and_hold_time(capsys, tmp_path, catalog,
                                                              settings):
    out_file = tmp_path / "sim.json"
    code, _, _ = run(capsys, "simulate", "--scenario", "paper-digging", "--sample-time", "0.02",
                     "--actuator", "force", "--model-error", "1.3", "--hold-time", "0.5",
                     "--out", str(out_file))
    assert code == 0
    written = orjson.loads(out_file.read_bytes())
    body = {"plan": {"scenario": "paper-digging", "sample_time": 0.02}, "actuator": "force",
            "model_error": 1.3, "hold_time": 0.5}
    payload = make_simulation(catalog, settings, SimulateRequest.model_validate(body))
    np.testing.assert_array_equal(written["t"], payload["t"])
    np.testing.assert_array_equal(written["cylinders"]["stick"]["actual"],
                                  payload["cylinders"]["stick"]["actual"])
    duration = planned(catalog, settings, body["plan"])["summary"]["duration"]
    assert written["t"][-1] == pytest.approx(duration + 0.5, abs=0.01)
    nominal = make_simulation(catalog, settings, SimulateRequest.model_validate(
        {"plan": body["plan"], "hold_time": 0.5}))
    assert written["cylinders"]["stick"]["actual"] != nominal["cylinders"]["stick"]["actual"].tolist()


def test_every_problem_of_a_request_file_is_listed(capsys, tmp_path):
    request = tmp_path / "bad.json"
    request.write_bytes(orjson.dumps({"path": {"kind": "joint", "waypoints": [[0, -1.5, -1]]},
                                      "sample_time": 5, "duration": -1, "colour": "red"}))
    code, _, err = run(capsys, "plan", "--request", str(request))
    assert code == 2 and "more" not in err
    with pytest.raises(pydantic.ValidationError) as info:  # pydantic's own list of problems
        PlanRequest.model_validate(orjson.loads(request.read_bytes()))
    assert len(info.value.errors()) == 4
    assert err.splitlines()[0].endswith("4 problems:")
    for field in ("path.waypoints", "sample_time", "duration", "colour"):
        assert any(line.strip().startswith(field + ":") for line in err.splitlines()[1:]), err


def test_a_plan_body_given_to_simulate_gets_a_hint_to_wrap_it(capsys, tmp_path):
    request = tmp_path / "plan.json"
    request.write_bytes(orjson.dumps({"scenario": "paper-digging", "method": "lspb"}))
    code, _, err = run(capsys, "simulate", "--request", str(request))
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert 'wrap it as {"plan": {...}}' in err


def test_the_installed_executable(tmp_path, catalog, settings):
    assert BACKHOE.exists(), BACKHOE
    out_file = tmp_path / "plan.csv"
    done = subprocess.run([str(BACKHOE), "plan", "--scenario", "paper-levelling",
                           "--sample-time", "0.01", "--out", str(out_file)],
                          capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    payload = planned(catalog, settings, {"scenario": "paper-levelling", "sample_time": 0.01})
    assert float(table_row(done.stdout, "duration (s)")[0]) == pytest.approx(
        payload["summary"]["duration"], abs=5e-5)
    assert len(out_file.read_text().splitlines()) == payload["t"].size + 1
    failed = subprocess.run([str(BACKHOE), "plan", "--scenario", "paper-digging",
                             "--duration", "0.5"], capture_output=True, text=True, timeout=120,
                            check=False)
    assert failed.returncode == 2
    assert "Traceback" not in failed.stderr and "duration" in failed.stderr


def test_figures_lists_every_file_without_computing(capsys, tmp_path):
    code, out, _ = run(capsys, "figures", "--out", str(tmp_path), "--list")
    assert code == 0 and out.split() == PAPER_FIGURES
    assert not any(tmp_path.iterdir())


def test_figures_writes_every_paper_figure_as_a_png(capsys, tmp_path):
    from matplotlib.image import imread

    code, out, err = run(capsys, "figures", "--out", str(tmp_path))
    assert code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(PAPER_FIGURES)
    for name in PAPER_FIGURES:
        path = tmp_path / name
        assert str(path) in out
        assert path.read_bytes()[:8] == PNG_SIGNATURE
        assert 10_000 < path.stat().st_size < 400_000
        height, width, channels = imread(path).shape
        assert height >= 250 and width >= 700 and channels in (3, 4)
    steps = [line for line in err.splitlines() if line.startswith("[")]
    assert steps[0].startswith("[1/") and "simulating paper-digging" in err
    assert len(steps) == int(steps[0].split("/")[1].split("]")[0])


def test_figure_titles_give_start_and_end_and_errors_show_the_settling(catalog, settings):
    from backhoe_cli import figures

    body = {"scenario": "paper-digging", "sample_time": 0.01}
    plan = planned(catalog, settings, body)
    simulation = make_simulation(catalog, settings, SimulateRequest.model_validate(
        {"plan": body, "hold_time": 0.5}))
    duration = plan["summary"]["duration"]
    rods = figures.rod_figure(plan, simulation, "displacement", "title")
    for ax, name in zip(rods.axes, ("boom", "stick", "bucket")):
        d = plan["cylinders"][name]["displacement"]
        assert f"{d[0]:.3f} m at the start → {d[-1]:.3f} m at the end" in ax.get_title()
    errors = figures.rod_error_figure(simulation, "title", plan_end=duration)
    t = simulation["t"]
    assert t[-1] == pytest.approx(duration + 0.5, abs=0.01)
    for ax, name in zip(errors.axes, ("boom", "stick", "bucket")):
        assert ax.get_xlim()[1] == pytest.approx(t[-1])
        final = abs(simulation["cylinders"][name]["error"][-1]) * 1e3
        assert f"|e| = {final:.2f} mm after 0.5 s held" in ax.get_title()
    tip = figures.tip_error_figure(simulation, "title", plan_end=duration)
    assert all(ax.get_xlim()[1] == pytest.approx(t[-1]) for ax in tip.axes)


def test_figures_only_a_subset(capsys, tmp_path):
    code, _, _ = run(capsys, "figures", "--out", str(tmp_path), "--only", "fig06,fig14",
                       "--methods", "quintic")
    assert code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "fig06_digging_rod_velocity.png", "fig14_levelling_tip_error.png"]
    assert run(capsys, "figures", "--out", str(tmp_path), "--only", "fig99")[0] == 2


def test_animate_writes_a_gif_with_a_frame_per_step_of_plan_time(capsys, catalog, settings,
                                                                  tmp_path):
    from PIL import Image

    target = tmp_path / "digging.gif"
    code, out, _ = run(capsys, "animate", "--scenario", "paper-digging", "--method", "toppra",
                       "--fps", "20", "--out", str(target))
    assert code == 0 and str(target) in out
    duration = planned(catalog, settings, {"scenario": "paper-digging",
                                           "method": "toppra"})["summary"]["duration"]
    with Image.open(target) as gif:
        frames = gif.n_frames
        gif.seek(0)
        first = np.asarray(gif.convert("RGB"), dtype=float)
        gif.seek(frames - 1)
        last = np.asarray(gif.convert("RGB"), dtype=float)
    assert frames == int(np.floor(duration * 20 - 1e-9)) + 2  # 0, 1/20 s, ..., and the end
    assert f"{frames} frames" in out
    assert np.abs(first - last).mean() > 1.0  # the arm moved


def test_animation_draws_the_cylinders_at_the_plans_lengths(catalog, settings):
    import matplotlib.pyplot as plt

    from backhoe_cli.animation import arm_frames, frame_indices

    plan = planned(catalog, settings, {"scenario": "paper-levelling", "sample_time": 0.01})
    machine = catalog.get(plan["machine"])
    t = np.asarray(plan["t"])
    index = frame_indices(t, 10.0)
    assert index[0] == 0 and index[-1] == t.size - 1
    assert np.all(np.abs(t[index[:-1]] - np.arange(index.size - 1) / 10.0) <= 0.01 / 2 + 1e-12)
    figure, draw, frames = arm_frames(machine, plan, fps=10.0)
    try:
        assert frames == index.size
        for k in (0, frames // 2, frames - 1):
            draw(k)
            bars = {line.get_gid(): line for line in figure.axes[0].lines if line.get_gid()}
            for name in ("boom", "stick", "bucket"):
                x, y = bars[f"{name} cylinder"].get_data()
                assert np.hypot(x[1] - x[0], y[1] - y[0]) == pytest.approx(
                    plan["cylinders"][name]["length"][index[k]], abs=1e-9)
            for name, length in (("rocker", machine.rocker), ("link", machine.link)):
                x, y = bars[name].get_data()
                assert np.hypot(x[1] - x[0], y[1] - y[0]) == pytest.approx(length, abs=1e-9)
    finally:
        plt.close(figure)


def test_the_animations_text_stays_clear_of_the_arm(catalog, settings):
    import matplotlib.pyplot as plt
    from matplotlib.text import Text

    from backhoe_cli.animation import arm_frames

    plan = planned(catalog, settings, {"scenario": "paper-digging", "sample_time": 0.01})
    figure, draw, frames = arm_frames(catalog.get(plan["machine"]), plan, 10.0, "a title")
    try:
        ax = figure.axes[0]
        for k in (0, frames // 2, frames - 1):
            draw(k)
            figure.canvas.draw()
            renderer = figure.canvas.get_renderer()
            texts = [t for t in figure.findobj(Text) if t.get_text().startswith(("a title", "t ="))]
            assert len(texts) == 2  # the title and the clock
            drawn = [a for a in (*ax.lines, *ax.patches) if a.get_gid() or a in ax.patches]
            for text in texts:
                box = text.get_window_extent(renderer)
                for artist in drawn:  # cylinders, rocker, link and the three bodies
                    assert not box.overlaps(artist.get_window_extent(renderer)), (
                        k, text.get_text(), artist)
    finally:
        plt.close(figure)


@pytest.mark.parametrize("argv, words", [
    (["--method", "quintic,toppra", "--out", "x.gif"], ["one method", "limit 1"]),
    (["--out", "x.png"], ["GIF", ".gif"]),
    (["--fps", "0", "--out", "x.gif"], ["--fps", "[1, 100]"]),
    (["--duration", "0.1", "--out", "x.gif"], ["duration", "shortest"]),
])
def test_animate_refuses_bad_requests_in_one_line(capsys, tmp_path, argv, words):
    argv = [str(tmp_path / a) if a.startswith("x.") else a for a in argv]
    code, out, err = run(capsys, "animate", "--scenario", "paper-digging", *argv)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert all(word in err for word in words), err
    assert not list(tmp_path.iterdir())


def test_the_request_files_format_and_direction_limits_are_honoured(capsys, catalog, settings,
                                                                   tmp_path):
    body = {"scenario": "paper-digging", "format": "joint_trajectory", "sample_time": 0.02,
            "limits": {"max_extend_speed": {"stick": 0.1}}}
    request = tmp_path / "request.json"
    request.write_bytes(orjson.dumps(body))
    target = tmp_path / "plan.json"
    code, out, _ = run(capsys, "plan", "--request", str(request), "--out", str(target))
    assert code == 0
    written = orjson.loads(target.read_bytes())
    assert written["joint_names"] == ["boom", "stick", "bucket"]
    payload = planned(catalog, settings, body)
    assert len(written["points"]) == payload["summary"]["sample_count"]
    # The extend limit binds the stick: its row shows it beside the peak the plan reaches.
    limit, peak = table_row(out, "stick rod peak extend speed (m/s)")
    assert float(limit) == 0.1
    assert float(peak) == pytest.approx(payload["summary"]["cylinders"]["stick"]
                                        ["peak_extend_speed"], abs=1e-4)
    assert float(peak) == pytest.approx(0.1, abs=1e-3)
    assert "boom rod peak extend speed" not in out  # no tighter limit there, no row


def test_unparsable_settings_are_one_line_errors(capsys, monkeypatch):
    from backhoe_cli import engine

    engine.context.cache_clear()
    monkeypatch.setenv("BACKHOE_MAX_SAMPLES", "many")
    try:
        code, out, err = run(capsys, "plan", "--scenario", "paper-digging")
    finally:
        engine.context.cache_clear()
    assert code == 2 and "BACKHOE_MAX_SAMPLES" in err and "Traceback" not in err


def test_long_runs_show_progress_on_stderr_only(capsys):
    code, out, err = run(capsys, "plan", "--scenario", "paper-digging", "--method",
                         "quintic,lspb", "--sample-time", "0.02")
    assert code == 0 and "[" not in out.split("\n")[0]
    assert err.splitlines() == ["[1/2] planning with quintic ...", "[2/2] planning with lspb ..."]
    code, out, err = run(capsys, "simulate", "--scenario", "paper-digging", "--sample-time",
                         "0.02")
    lines = err.splitlines()
    assert code == 0 and lines[0].startswith("[1/1] planning with quintic and simulating")
    assert re.fullmatch(r"done in \d+\.\d s", lines[1]) and "[1/1]" not in out


def test_a_request_file_with_a_field_the_schema_lacks_names_the_fields_it_has(capsys, tmp_path):
    request = tmp_path / "plan.json"
    request.write_text('{"scenario": "paper-digging", "limits": {"max_sped": 0.1}}')
    code, _, err = run(capsys, "plan", "--request", str(request))
    assert code == 2 and "Traceback" not in err
    assert "limits.max_sped" in err and "limit [" in err and "'max_extend_speed'" in err
