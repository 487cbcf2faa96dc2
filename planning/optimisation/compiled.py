"""CasADi functions compiled to machine code with the machine's C compiler, cached on disk.

The optimisers evaluate the path's derivative stacks (``stacks.path_stacks``: the inverse
kinematics and the linkage differentiated four times, 700-3,100 instructions a point) at every
knot and interval middle, in every function Ipopt calls, every iteration. CasADi's virtual
machine interprets them; compiled, they run several times faster, and the NLP's functions call
them (``never_inline`` call nodes) instead of inlining thousands of instructions per point.
CasADi's own JIT compiles the whole NLP, far more C, in every process (the README's min_jerk
speed section); here only the small stacks are compiled (5-72 kB of C, 0.1-0.5 s each at -O1;
compiled, 1.2-9x faster than interpreted on 1,000 points: ``benchmarks.compile_stacks``), once
per machine and path family, and the shared library is kept on disk, named by a hash of its C code,
so later processes (the service's workers, the tests) load it at once.

Without a C compiler (``CC``, default ``gcc``), or when compiling fails, ``compiled`` returns the
function as it is: the same numbers, interpreted.
"""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path

import casadi as ca

FLAGS = ("-O1", "-shared", "-fPIC")
"""-O1: a rod stack compiles in about 0.4 s, at -O2 in 0.7 s (``benchmarks.compile_stacks``,
load average 3)."""
CACHE_ENVIRONMENT = "BACKHOE_COMPILED_DIR"
"""Environment variable naming the cache directory (default ``~/.cache/backhoe-planner``)."""

_LOCK = threading.Lock()
_LOADED: dict[str, ca.Function] = {}


def cache_directory() -> Path:
    """Where compiled functions are kept."""
    given = os.environ.get(CACHE_ENVIRONMENT)
    if given:
        return Path(given)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "backhoe-planner"


def compiler() -> str | None:
    """The C compiler's path, or None when there is none."""
    return shutil.which(os.environ.get("CC", "gcc"))


def compiled(function: ca.Function) -> ca.Function:
    """``function`` compiled (the same inputs and outputs), or ``function`` itself when it cannot
    be. Safe to call from several threads and processes (a library is written to a temporary
    name and renamed into place)."""
    if compiler() is None:
        return function
    generator = ca.CodeGenerator(f"{function.name()}.c", {"with_header": False})
    generator.add(function)
    source = generator.dump()
    name = _library_name(function.name(), source)
    with _LOCK:
        if name in _LOADED:
            return _LOADED[name]
        library = compiled_library(function.name(), source)
        try:
            if library is None:
                raise RuntimeError("no library was built")
            loaded = ca.external(function.name(), str(library), {"enable_fd": True})
        except Exception as error:
            logging.getLogger(__name__).warning("%s runs interpreted: %s", name, error)
            return function
        _LOADED[name] = loaded
        return loaded


def _library_name(stem: str, source: str) -> str:
    digest = hashlib.sha256((source + " ".join(FLAGS) + ca.__version__).encode()).hexdigest()
    return f"{stem}_{digest[:20]}"


def compiled_library(stem: str, source: str) -> Path | None:
    """The shared library of the C ``source``, built once into the cache directory (named by
    ``stem`` and a hash of the source); None without a compiler or when the build fails."""
    cc = compiler()
    if cc is None:
        return None
    library = cache_directory() / f"{_library_name(stem, source)}.so"
    try:    # any failure (no home directory, a compiler error...) only costs the speed
        if not library.exists():
            _build(cc, source, library)
    except Exception as error:
        logging.getLogger(__name__).warning("%s not built: %s", library.name, error)
        return None
    return library


def _build(cc: str, source: str, library: Path) -> None:
    library.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=library.parent) as scratch:
        c_file = Path(scratch) / "function.c"
        c_file.write_text(source)
        built = Path(scratch) / library.name
        subprocess.run([cc, *FLAGS, str(c_file), "-o", str(built), "-lm"], check=True,
                       capture_output=True, timeout=60)
        os.replace(built, library)
