"""The optimisers' deadline: compiled where a C compiler is, per thread, the same stops as the
Python callback; without a compiler, the Python callback."""

import threading
import time

import casadi as ca
import pytest

from planning.optimisation import compiled as compiled_module
from planning.optimisation import solver as solver_module
from planning.optimisation.solver import CompiledDeadline, DeadlineCallback, deadline_callback

SIZE = 40


def _problem(callback):
    """A small NLP that takes several Ipopt iterations, with ``callback``'s check."""
    x = ca.SX.sym("x", SIZE)
    nlp = {"x": x, "f": ca.sumsqr(x - 1.0) + ca.sum1(x**4), "g": x[1:] - x[:-1]}
    return ca.nlpsol("deadline_test", "ipopt", nlp, {
        "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-12}, "print_time": False,
        "iteration_callback": callback.function})


def _run(function):
    function(x0=0.0, lbg=-1e-3, ubg=1e-3)
    stats = function.stats()
    return stats["return_status"], stats["iter_count"]


@pytest.fixture
def fresh(monkeypatch, tmp_path):
    """A process that loaded no deadline library yet, building into ``tmp_path``."""
    monkeypatch.setenv(compiled_module.CACHE_ENVIRONMENT, str(tmp_path))
    monkeypatch.setattr(solver_module, "_DEADLINE_LIBRARY", [])
    return tmp_path


def test_the_compiled_deadline_stops_ipopt_once_past(fresh):
    if compiled_module.compiler() is None:
        pytest.skip("no C compiler: the Python callback is used (the next test)")
    callback = deadline_callback(SIZE, SIZE - 1, 0)
    assert isinstance(callback, CompiledDeadline)
    assert len(list(fresh.glob("deadline_check_*.so"))) == 1
    function = _problem(callback)
    callback.deadline = time.perf_counter() + 60.0
    status, iterations = _run(function)
    assert status == "Solve_Succeeded" and iterations > 3
    callback.deadline = time.perf_counter() - 1e-3
    assert _run(function) == ("User_Requested_Stop", 0)


def test_a_deadline_belongs_to_the_thread_that_set_it(fresh):
    """Each thread runs its own checked-out solvers: another thread's deadline, passed or not,
    does not stop this one's solve (the library holds one per thread)."""
    if compiled_module.compiler() is None:
        pytest.skip("no C compiler")
    callback = deadline_callback(SIZE, SIZE - 1, 0)
    function = _problem(callback)
    callback.deadline = time.perf_counter() - 1.0       # passed, in this thread
    seen = []

    def other():
        callback.deadline = time.perf_counter() + 60.0
        seen.append(_run(function)[0])

    thread = threading.Thread(target=other)
    thread.start()
    thread.join()
    assert seen == ["Solve_Succeeded"]
    assert _run(function)[0] == "User_Requested_Stop"


def test_without_a_compiler_the_python_callback_stops_ipopt(fresh, monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-here")
    callback = deadline_callback(SIZE, SIZE - 1, 0)
    assert isinstance(callback, DeadlineCallback)
    function = _problem(callback)
    callback.deadline = time.perf_counter() + 60.0
    assert _run(function)[0] == "Solve_Succeeded"
    callback.deadline = time.perf_counter() - 1e-3
    assert _run(function) == ("User_Requested_Stop", 0)
