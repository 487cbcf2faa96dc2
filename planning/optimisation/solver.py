"""Built Ipopt solvers: a thread-safe cache keyed by problem structure, deadlines, outcomes.

Building a solver (symbolic problem, derivative functions, Ipopt set-up) costs far more than a
solve, so each problem structure is built once and reused: everything that varies between calls
(waypoints, boundary state, limits, duration, weights) enters through bounds and parameters. A
built solver is not safe to call from two threads at once, so the cache keeps a small pool per
structure: a thread checks an instance out, and builds another only if all are busy.

The time budget is a deadline checked by Ipopt's iteration callback; past it Ipopt stops with
``User_Requested_Stop``, reported as ``BudgetExceeded``.
"""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Hashable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import casadi as ca
import numpy as np

from planning.errors import BudgetExceeded
from planning.optimisation.nlp import (PASS_OPTIONS, WARM_START_OPTIONS, NlpSpec,
                                       ipopt_solvers)
from planning.optimisation.stacks import BUILD_LOCK

SUCCESS = frozenset({"Solve_Succeeded", "Solved_To_Acceptable_Level"})
OUT_OF_TIME = frozenset({"User_Requested_Stop", "Maximum_WallTime_Exceeded",
                         "Maximum_CpuTime_Exceeded"})
CACHE_SIZE = 32
"""Most problem structures kept built (least recently used dropped first)."""
CACHE_UNITS = 30_000
"""Most size units (decision variables + constraint rows, summed over every built instance) the
cache keeps built; least recently used structures are dropped past it. A unit costs about 18 kB
of resident memory once built with its warm-start variant (14 kB without it: the resident
growth of building the joint problems of 3, 4 and 5 waypoints, 145 against 111 MB), so the
cache holds about 0.55 GB at most, as it did with 40,000 units before the warm variant. A
structure with a planned load's frozen rows also builds the first-pass variant: about 21 kB a
unit (the same joint problems with all three variants, 181 MB). (Dropped
solvers' memory is not always returned to the OS: the service also replaces a worker process
whose memory passes a limit, see its settings.)"""


class DeadlineCallback(ca.Callback):
    """Ipopt iteration callback asking Ipopt to stop once ``deadline`` (perf_counter, s) passed."""

    def __init__(self, nx: int, ng: int, np_: int) -> None:
        ca.Callback.__init__(self)
        self._sizes = {"x": nx, "lam_x": nx, "g": ng, "lam_g": ng, "f": 1, "lam_p": np_}
        self.deadline = math.inf
        self.construct("deadline", {})

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "stop"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self._sizes[ca.nlpsol_out(i)], 1)

    def eval(self, _arguments):
        return [1.0 if time.perf_counter() > self.deadline else 0.0]

    @property
    def function(self) -> ca.Function:
        """The iteration callback itself."""
        return self


DEADLINE_SOURCE = r"""
#include <time.h>
typedef long long int casadi_int;
static __thread double deadline = 1e300;
static casadi_int sparsity[7][3] = {{0, 1, 1}, {1, 1, 1}, {0, 1, 1}, {0, 1, 1}, {0, 1, 1},
                                    {0, 1, 1}, {1, 1, 1}};
void deadline_set(double at) { deadline = at; }
void deadline_sizes(casadi_int nx, casadi_int ng, casadi_int np) {
    sparsity[0][0] = sparsity[3][0] = nx; sparsity[2][0] = sparsity[4][0] = ng;
    sparsity[5][0] = np;
}
int deadline_check(const double** arg, double** res, casadi_int* iw, double* w, int mem) {
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    if (res[0]) res[0][0] = now.tv_sec + 1e-9 * now.tv_nsec > deadline ? 1.0 : 0.0;
    return 0;
}
casadi_int deadline_check_n_in(void) { return 6; }
casadi_int deadline_check_n_out(void) { return 1; }
const casadi_int* deadline_check_sparsity_in(casadi_int i) { return sparsity[i]; }
const casadi_int* deadline_check_sparsity_out(casadi_int i) { return sparsity[6]; }
"""
"""The deadline check in C (``CompiledDeadline``): inputs dense, of nlpsol's outputs' sizes
(x, f, g, lam_x, lam_g, lam_p; set before each ``casadi.external`` reads them), the deadline
per thread (each thread runs its own checked-out solvers)."""

_DEADLINE_LOCK = threading.Lock()
_DEADLINE_LIBRARY: list = []


class CompiledDeadline:
    """``DeadlineCallback``'s check compiled (``compiled.compiled_library``): the same stop, without
    a call into Python every iteration (about 0.1 ms each: 2-4 ms of a preset's plan). Its
    ``function`` is the iteration callback; ``deadline`` (perf_counter, s) is set per thread."""

    def __init__(self, library, nx: int, ng: int, np_: int) -> None:
        self._library = library
        library.deadline_sizes(nx, ng, np_)
        self.function = ca.external("deadline_check", library.path)

    @property
    def deadline(self) -> float:
        return math.nan     # held by the library, per thread

    @deadline.setter
    def deadline(self, at: float) -> None:
        self._library.deadline_set(at)

    @staticmethod
    def library():
        """The loaded library (ctypes), or None where it cannot be used: no compiler, or
        ``time.perf_counter`` not CLOCK_MONOTONIC, the clock the check reads."""
        with _DEADLINE_LOCK:
            if not _DEADLINE_LIBRARY:
                _DEADLINE_LIBRARY.append(_load_deadline_library())
            return _DEADLINE_LIBRARY[0]


def _load_deadline_library():
    import ctypes
    from planning.optimisation.compiled import compiled_library

    if "CLOCK_MONOTONIC" not in time.get_clock_info("perf_counter").implementation:
        return None
    path = compiled_library("deadline_check", DEADLINE_SOURCE)
    if path is None:
        return None
    library = ctypes.CDLL(str(path))
    library.deadline_set.argtypes = [ctypes.c_double]
    library.deadline_sizes.argtypes = [ctypes.c_longlong] * 3
    library.path = str(path)
    return library


def deadline_callback(nx: int, ng: int, np_: int):
    """The iteration callback of a solver with ``nx`` variables, ``ng`` rows and ``np_``
    parameters: its ``function`` for nlpsol's ``iteration_callback``, its ``deadline``
    (perf_counter, s) to set before a solve. Compiled where it can be, else ``DeadlineCallback``
    (the same stops)."""
    library = CompiledDeadline.library()
    if library is not None:
        with _DEADLINE_LOCK:
            return CompiledDeadline(library, nx, ng, np_)
    return DeadlineCallback(nx, ng, np_)


@dataclass(frozen=True)
class Bounds:
    """Numeric bounds of one solve: on the decision vector and on the constraint rows."""

    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray


@dataclass(frozen=True)
class Multipliers:
    """Ipopt's multipliers of the bounds on x and of the rows at a solution: with it, the
    primal-dual point a solve can start from (``BuiltSolver.solve``)."""

    lam_x: np.ndarray
    lam_g: np.ndarray


@dataclass(frozen=True)
class SolveOutcome:
    """One Ipopt run: final iterate ``x``, objective, Ipopt's return status and effort, and the
    multipliers there."""

    x: np.ndarray
    objective: float
    status: str
    iterations: int
    wall_time: float     # s
    multipliers: Multipliers | None = None

    @property
    def success(self) -> bool:
        return self.status in SUCCESS


class BuiltSolver:
    """An Ipopt function for one structure with its deadline callback. One thread at a time."""

    def __init__(self, name: str, spec: NlpSpec, passes: bool = False) -> None:
        """``passes``: the problem has frozen rows, solved in passes (``frozen_rows``): also
        build the variant for a first pass (``PASS_OPTIONS``)."""
        start = time.perf_counter()
        self._callback = deadline_callback(spec.x.shape[0], spec.rows, spec.p.shape[0])
        variants = ({}, WARM_START_OPTIONS) + ((PASS_OPTIONS,) if passes else ())
        self._function, self._warm_function, *rest = ipopt_solvers(
            name, spec, self._callback.function, variants)
        self._pass_function = rest[0] if rest else None
        self.build_time = time.perf_counter() - start
        self.size = spec.x.shape[0] + spec.rows
        """Size units (decision variables + constraint rows): what the cache bounds."""

    _warm_function = None
    """The Ipopt function that starts from a primal-dual point (``WARM_START_OPTIONS``); None:
    every solve is cold."""
    _pass_function = None
    """The Ipopt function of a solve whose solution only gives the points at which the next
    solve's rows are taken (``PASS_OPTIONS``: a looser tolerance); None: such solves run at the
    full tolerance."""

    def solve(self, x0, bounds: Bounds, p, deadline: float,
              multipliers: Multipliers | None = None, rough: bool = False) -> SolveOutcome:
        """Run Ipopt from ``x0`` (and ``multipliers``, from a solution of the same or a nearby
        problem: a warm start); ``BudgetExceeded`` if ``deadline`` passes first."""
        if time.perf_counter() >= deadline:
            raise BudgetExceeded("the optimisation time budget ran out before the solve started",
                                 field="budget_s")
        self._callback.deadline = deadline
        start = time.perf_counter()
        warm = multipliers is not None and self._warm_function is not None
        function = self._warm_function if warm else self._function
        if rough and not warm and self._pass_function is not None:
            function = self._pass_function
        extra = {"lam_x0": multipliers.lam_x, "lam_g0": multipliers.lam_g} if warm else {}
        result = function(x0=x0, p=p, lbx=bounds.lbx, ubx=bounds.ubx, lbg=bounds.lbg,
                          ubg=bounds.ubg, **extra)
        wall = time.perf_counter() - start
        stats = function.stats()
        outcome = SolveOutcome(np.array(result["x"]).ravel(), float(result["f"]),
                               str(stats["return_status"]), int(stats["iter_count"]), wall,
                               Multipliers(np.array(result["lam_x"]).ravel(),
                                           np.array(result["lam_g"]).ravel()))
        if outcome.status in OUT_OF_TIME:
            raise BudgetExceeded(
                f"the optimiser ran out of its time budget after {outcome.iterations} "
                f"iterations ({wall * 1e3:.1f} ms in this solve, status {outcome.status})",
                field="budget_s")
        return outcome


class SolverPool:
    """Instances of one structure's solver; ``checkout`` lends one to the calling thread."""

    def __init__(self, build: Callable[[], BuiltSolver],
                 on_built: Callable[[], None] = lambda: None) -> None:
        self._build = build
        self._on_built = on_built
        self._free: list[BuiltSolver] = []
        self._lock = threading.Lock()
        self.size = 0
        """Size units of every instance built for this pool."""

    @contextmanager
    def checkout(self) -> Iterator[tuple[BuiltSolver, float]]:
        """(solver, seconds spent building it now: 0 when an instance was free)."""
        with self._lock:
            solver = self._free.pop() if self._free else None
        built = 0.0
        if solver is None:
            with BUILD_LOCK:
                solver = self._build()
            built = solver.build_time
            with self._lock:
                self.size += solver.size
            self._on_built()
        try:
            yield solver, built
        finally:
            with self._lock:
                self._free.append(solver)


class SolverCache:
    """Least-recently-used pools keyed by problem structure. Safe to use from several threads."""

    def __init__(self, size: int = CACHE_SIZE, units: int = CACHE_UNITS) -> None:
        self._size = size
        self._units = units
        self._pools: OrderedDict[Hashable, SolverPool] = OrderedDict()
        self._lock = threading.Lock()

    def pool(self, key: Hashable, build: Callable[[], BuiltSolver]) -> SolverPool:
        """The pool for ``key``, created with ``build`` when new."""
        with self._lock:
            pool = self._pools.get(key)
            if pool is None:
                pool = self._pools[key] = SolverPool(build, self._trim)
            self._pools.move_to_end(key)
        self._trim()
        return pool

    @property
    def units(self) -> int:
        """Size units built and kept (see ``CACHE_UNITS``)."""
        with self._lock:
            return sum(pool.size for pool in self._pools.values())

    def _trim(self) -> None:
        """Drop least recently used structures past ``size`` structures or ``units`` units (the
        most recent one stays, whatever its size: a checked-out solver is in use)."""
        with self._lock:
            total = sum(pool.size for pool in self._pools.values())
            while len(self._pools) > 1 and (len(self._pools) > self._size
                                            or total > self._units):
                _key, dropped = self._pools.popitem(last=False)
                total -= dropped.size

    def clear(self) -> None:
        with self._lock:
            self._pools.clear()


SOLVERS = SolverCache()
"""The process-wide cache used by the entry points."""
