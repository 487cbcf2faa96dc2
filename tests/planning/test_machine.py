"""Loading and validating machine data files."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from planning.errors import InvalidModel, UnknownMachine
from planning.kinematics.cylinders import cylinder_lengths
from planning.machine.catalog import EMBEDDED_MODELS_DIR, MachineCatalog
from planning.machine.loading import load_machine

SOURCE = (EMBEDDED_MODELS_DIR / "boreks2201.toml").read_text()


def write_variant(tmp_path: Path, pattern: str, replacement: str) -> Path:
    text, count = re.subn(pattern, replacement, SOURCE, count=1, flags=re.M)
    assert count == 1, pattern
    path = tmp_path / "variant.toml"
    path.write_text(text)
    return path


def test_the_model_states_it_is_estimated(machine):
    assert machine.estimated
    assert "ESTIMATES" in SOURCE


def test_paper_constants_are_derived_from_the_pins(machine):
    k = machine.linkage_constants
    a1 = machine.pins["base"]["A1"]
    assert k.O1A1 == pytest.approx(math.hypot(*a1))
    assert k.O2O3 == pytest.approx(machine.pins["stick"]["O3"][0])
    assert k.C2C3 == machine.rocker and k.C2C4 == machine.link


def test_joint_limits_are_where_the_cylinders_reach_their_stroke_ends(machine):
    at_limits = cylinder_lengths(machine, machine.joint_limits.T)   # row 0: lower ends
    for j, cylinder in enumerate(machine.cylinders):
        assert sorted(at_limits[:, j]) == pytest.approx(
            [cylinder.min_length, cylinder.max_length], abs=1e-12)
    # and they agree with the data sheet's rounded ranges
    assert np.degrees(np.abs(machine.joint_limits - machine.nominal_joint_ranges)).max() < 0.05


def test_every_cylinder_stays_inside_its_stroke_over_the_joint_range(machine):
    grid = np.linspace(machine.joint_limits[:, 0], machine.joint_limits[:, 1], 5001)
    lengths = cylinder_lengths(machine, grid)
    assert np.all(lengths >= machine.min_lengths - 1e-12)
    assert np.all(lengths <= machine.max_lengths + 1e-12)


def test_catalog_lists_and_refuses_unknown_ids(catalog):
    assert "boreks2201" in catalog.ids()
    with pytest.raises(UnknownMachine) as info:
        catalog.get("no-such-machine")
    assert info.value.field == "machine" and "boreks2201" in info.value.message


def test_catalog_loads_each_machine_once(catalog):
    assert catalog.get("boreks2201") is catalog.get("boreks2201")


@pytest.mark.parametrize("pattern, replacement, words", [
    (r"^rocker_m = 0.41", "rocker_m = 0.10", "bucket linkage does not close"),
    (r"^max_length_m = 1.7001", "max_length_m = 1.6500", "boom cylinder"),
    (r"^O3 = \[1.85, 0.0\]", "O3 = [1.85, 0.05]", "pin O3"),
    (r"^range_deg = \[-150.0, 40.0\]", "range_deg = [-150.0, 45.0]", "bucket joint range"),
    (r"^bore_m = 0.110", "bore_m = -0.110", "cylinders.boom.bore_m"),
    (r"^assembly_sign = 1", "assembly_sign = 0", "assembly_sign"),
    (r"^tip = \[0.90, 0.0\].*\n", "", "pins.bucket.tip"),
])
def test_invalid_files_are_refused_with_the_fault_named(tmp_path, pattern, replacement, words):
    with pytest.raises(InvalidModel) as info:
        load_machine(write_variant(tmp_path, pattern, replacement))
    assert words in info.value.message


def test_models_dir_from_environment_adds_and_replaces_machines(tmp_path, monkeypatch):
    (tmp_path / "other.toml").write_text(SOURCE.replace('id = "boreks2201"', 'id = "other"'))
    monkeypatch.setenv("BACKHOE_MODELS_DIR", str(tmp_path))
    assert MachineCatalog().ids() == ["boreks2201", "other"]
    assert MachineCatalog().get("other").id == "other"
    embedded = MachineCatalog().get("boreks2201")
    (tmp_path / "boreks2201.toml").write_text(SOURCE.replace('name = "', 'name = "Replaced ', 1))
    replaced = MachineCatalog().get("boreks2201")
    assert replaced.name == "Replaced " + embedded.name
    assert MachineCatalog().files()["boreks2201"] == tmp_path / "boreks2201.toml"
