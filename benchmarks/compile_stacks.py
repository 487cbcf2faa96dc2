"""What compiling the optimisers' derivative stacks costs and gains (``planning/optimisation/
compiled.py``).

    python -m benchmarks.compile_stacks [--points 1000] [--calls 20]

For the presets' path families (line: levelling, parabola: digging; ``min_jerk._path_family``),
each function of ``stacks.path_stacks``: its CasADi instructions, the size of its generated C,
the time ``gcc`` takes to build it at -O1 (the flags ``compiled.FLAGS`` uses) and at -O2, into a
scratch directory (the on-disk cache is not touched), and the median time of one call on
``--points`` values of s, interpreted by CasADi's virtual machine and compiled.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from planning.machine.catalog import MachineCatalog
from planning.optimisation.compiled import FLAGS, compiler
from planning.optimisation.stacks import PathFunctions, path_stacks
from planning.planners.min_jerk import _path_family

PARAMETERS = {      # the presets' p of ``_path_family`` (ends, angles, depth, whole turns)
    "line": [3.5, -1.1, 1.0, -1.1, -2.4435, -2.4435, 0.0, 0.0, 0.0, 0.0],
    "parabola": [3.8, -1.1, 1.8, -1.1, -1.9198621771937625, -np.pi, 0.5, 0.0, 0.0, 0.0],
}


def _build(cc: str, function: ca.Function, flags, scratch: Path) -> tuple[float, int, Path]:
    """(seconds to compile, bytes of C, the library) of ``function`` with ``flags``."""
    generator = ca.CodeGenerator(f"{function.name()}.c", {"with_header": False})
    generator.add(function)
    source = generator.dump()
    c_file = scratch / f"{function.name()}.c"
    c_file.write_text(source)
    library = scratch / f"{function.name()}{'_'.join(flags)}.so"
    start = time.perf_counter()
    subprocess.run([cc, *flags, str(c_file), "-o", str(library), "-lm"], check=True,
                   capture_output=True)
    return time.perf_counter() - start, len(source.encode()), library


def _call_time(function: ca.Function, s: np.ndarray, p: np.ndarray, calls: int) -> float:
    function(s, p)      # untimed: a first call's one-time costs
    times = []
    for _ in range(calls):
        start = time.perf_counter()
        function(s, p)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--points", type=int, default=1000)
    parser.add_argument("--calls", type=int, default=20)
    args = parser.parse_args()
    cc = compiler()
    if cc is None:
        raise SystemExit("no C compiler (CC): nothing is compiled")
    machine = MachineCatalog().get("boreks2201")
    s = np.linspace(0.0, 1.0, args.points)[None, :]
    print(f"{'family':<9} {'function':<12} {'instr.':>7} {'C (kB)':>7} {'-O1 (s)':>8} "
          f"{'-O2 (s)':>8} {'interp. (ms)':>13} {'compiled (ms)':>14} {'speed-up':>9}")
    with tempfile.TemporaryDirectory() as scratch:
        for kind, parameters in PARAMETERS.items():
            p = np.array(parameters)
            functions = path_stacks(machine, _path_family(machine, kind), p.size)
            for name in PathFunctions.__dataclass_fields__:
                function = getattr(functions, name)
                o1, size, library = _build(cc, function, FLAGS, Path(scratch))
                o2 = _build(cc, function, ("-O2",) + FLAGS[1:], Path(scratch))[0]
                loaded = ca.external(function.name(), str(library))
                assert np.allclose(np.array(loaded(s, p)), np.array(function(s, p)),
                                   rtol=1e-12, atol=1e-12)
                interpreted = _call_time(function, s, p, args.calls)
                fast = _call_time(loaded, s, p, args.calls)
                print(f"{kind:<9} {name:<12} {function.n_instructions():>7} {size / 1e3:>7.0f} "
                      f"{o1:>8.2f} {o2:>8.2f} {interpreted * 1e3:>13.3f} {fast * 1e3:>14.3f} "
                      f"{interpreted / fast:>8.1f}x")


if __name__ == "__main__":
    main()
