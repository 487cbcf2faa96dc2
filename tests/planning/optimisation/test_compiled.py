"""The compiled path stacks are the interpreted ones, faster; without a compiler, the same."""

import casadi as ca
import numpy as np
import pytest

from planning.optimisation import compiled as compiled_module
from planning.optimisation.compiled import compiled
from planning.optimisation.stacks import path_stacks
from planning.planners.min_jerk import _path_family

PARAMETERS = np.array([3.6, -1.1, 1.6, -1.1, -1.9199, -3.1416, 0.5, 0.0, 0.0, 0.0])


@pytest.fixture
def stacks(machine):
    return path_stacks(machine, _path_family(machine, "parabola"), PARAMETERS.size)


@pytest.fixture(autouse=True)
def nothing_loaded(monkeypatch):
    """A process that loaded nothing yet (other tests may have loaded the same libraries)."""
    monkeypatch.setattr(compiled_module, "_LOADED", {})


def test_a_compiled_stack_gives_the_interpreted_numbers(stacks, tmp_path, monkeypatch):
    monkeypatch.setenv(compiled_module.CACHE_ENVIRONMENT, str(tmp_path))
    s = np.linspace(0.0, 1.0, 101)[None, :]
    for name in ("rod_stack", "jerk_stack", "path_stack"):
        function = getattr(stacks, name)
        fast = compiled(function)
        assert fast.class_name() == "External"
        expected, found = (np.array(f(s, PARAMETERS)) for f in (function, fast))
        assert np.abs(found - expected).max() <= 1e-12 * np.abs(expected).max()
    assert len(list(tmp_path.glob("*.so"))) == 3
    # a library already built is loaded, not built again (by a process that loaded nothing)
    compiled_module._LOADED.clear()
    again = compiled(stacks.rod_stack)
    assert again.class_name() == "External" and len(list(tmp_path.glob("*.so"))) == 3


def test_without_a_compiler_the_function_is_interpreted(stacks, tmp_path, monkeypatch):
    monkeypatch.setenv(compiled_module.CACHE_ENVIRONMENT, str(tmp_path))
    monkeypatch.setenv("CC", "no-such-compiler-here")
    assert compiled(stacks.rod_stack) is stacks.rod_stack
    assert not list(tmp_path.glob("*.so"))


def test_an_nlp_calls_a_compiled_stack(stacks, tmp_path, monkeypatch):
    # called, not inlined: the expression built on it stays small
    monkeypatch.setenv(compiled_module.CACHE_ENVIRONMENT, str(tmp_path))
    s, p = ca.SX.sym("s"), ca.SX.sym("p", PARAMETERS.size)
    inlined = ca.Function("f", [s, p], [ca.sumsqr(stacks.rod_stack(s, p))])
    called = ca.Function("f", [s, p], [ca.sumsqr(compiled(stacks.rod_stack)(s, p))])
    assert called.n_instructions() < inlined.n_instructions() / 10
    assert float(called(0.3, PARAMETERS)) == pytest.approx(float(inlined(0.3, PARAMETERS)),
                                                           rel=1e-12)
