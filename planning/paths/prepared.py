"""A path prepared for planning: checked once, and owning what the planners derive from it.

A ``PreparedPath`` wraps a checked joint path q(s) (``joint_paths``) and keeps, computed on first
use, what every method derives from the same path: its rod coefficients, its force terms per
planned load, the jerk-limited method's series. It is a value: two prepared paths are equal, and
hash alike, when they are for the same machine and an equal request path (the tip path's fields,
or the joint waypoints, compared by value), so a cache can be keyed by it.

Cartesian paths are kept in one process-wide cache (``prepared_tip_path``) bounded in bytes:
the entries' arrays are measured as they grow, and the least recently used are dropped past
``PREPARED_PATH_BYTES``. A joint path is prepared for its request only and never enters it
(joint waypoints rarely repeat; they would only push the presets out).
"""

from __future__ import annotations

import dataclasses
import threading
from collections import OrderedDict
from typing import Callable, Hashable

import numpy as np

PREPARED_PATH_BYTES = 64 * 2**20
"""Bytes the process-wide cache of prepared Cartesian paths keeps at most (about 80 paths with
their coefficients and one load's force terms)."""
ENTRY_BYTES = 4096
"""Bytes counted for each prepared path besides its arrays (the Python objects themselves)."""


def value_key(value) -> Hashable:
    """A hashable stand-in for ``value`` that is equal exactly when the values are: arrays by
    dtype, shape and bytes, sequences item by item, dataclasses by type and fields."""
    if isinstance(value, np.ndarray):
        return ("array", value.dtype.str, value.shape, value.tobytes())
    if isinstance(value, (list, tuple)):
        return tuple(value_key(v) for v in value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return (type(value).__qualname__,
                tuple((f.name, value_key(getattr(value, f.name)))
                      for f in dataclasses.fields(value)))
    if isinstance(value, float):
        return float(value)     # numpy floats equal to the same Python float
    hash(value)                 # anything else must be a value already
    return value


def nbytes(value, _seen=None) -> int:
    """Bytes of the numpy arrays reachable from ``value`` (through tuples, lists, dicts,
    dataclasses and objects' attributes), each counted once."""
    seen = set() if _seen is None else _seen
    if id(value) in seen:
        return 0
    seen.add(id(value))
    if isinstance(value, np.ndarray):
        return value.nbytes if value.base is None else nbytes(value.base, seen)
    if isinstance(value, dict):
        return sum(nbytes(v, seen) for v in value.values())
    if isinstance(value, (list, tuple)):
        return sum(nbytes(v, seen) for v in value)
    attributes = getattr(value, "__dict__", None)
    if attributes is not None and not isinstance(value, type):
        return sum(nbytes(v, seen) for v in attributes.values())
    return 0


class PreparedPath:
    """A checked joint path (``path``, anything with ``derivatives(s, order)``) for ``machine``,
    the tip path it follows (None in joint space), and its derived values (``derived``).

    Planners pass it where a path goes: ``derivatives``, ``intervals``, ``positions`` and
    ``knots`` are the checked path's."""

    def __init__(self, machine, path, tip_path, key: Hashable) -> None:
        self.machine, self.path, self.tip_path, self.key = machine, path, tip_path, key
        self._derived: dict = {}
        self._lock = threading.Lock()
        self._cache: "ByteBoundedCache | None" = None

    def __eq__(self, other) -> bool:
        return isinstance(other, PreparedPath) and self.key == other.key

    def __hash__(self) -> int:
        return hash(self.key)

    def __repr__(self) -> str:
        return f"PreparedPath({type(self.path).__name__}, {self.nbytes} B derived)"

    def derivatives(self, s, order: int = 3):
        return self.path.derivatives(s, order)

    @property
    def intervals(self) -> int:
        return getattr(self.path, "intervals", 1)

    def __getattr__(self, name):     # positions, knots, ...: the checked path's own
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self.path, name)

    @property
    def nbytes(self) -> int:
        """Bytes it holds: its derived values' and tip path's arrays, and ``ENTRY_BYTES``."""
        with self._lock:
            values = list(self._derived.values())
        return ENTRY_BYTES + nbytes([values, self.tip_path])

    def derived(self, name: Hashable, build: Callable[[], object]):
        """The value ``name`` (e.g. ``"coefficients"``, ``("forces", load)``) built by
        ``build()`` on first use and kept with the path."""
        with self._lock:
            if name in self._derived:
                return self._derived[name]
        value = build()
        with self._lock:
            value = self._derived.setdefault(name, value)
        if self._cache is not None:
            self._cache.resized(self)
        return value


def path_key(machine, kind: str, value) -> Hashable:
    """The key of a prepared path: the machine (by identity: it is held by the path, so its id
    is not reused while the key lives), the path's kind and its value (``value_key``)."""
    return (id(machine), kind, value_key(value))


def derived(path, name: Hashable, build: Callable[[], object]):
    """``path.derived(name, build)`` for a prepared path; ``build()`` for any other path (a
    bare path keeps nothing)."""
    if isinstance(path, PreparedPath):
        return path.derived(name, build)
    return build()


JET_POINTS = 1001
"""Evenly spaced points in s at which a path's jets are evaluated once (``grid_jets``)."""


def grid_jets(machine, path) -> tuple[np.ndarray, ...]:
    """(s, q, q_s, q_ss, dL/dtheta, d2L/dtheta2) at ``JET_POINTS`` evenly spaced values of s,
    (N,) and (N, 3) each (rad, rad per unit s..., m/rad, m/rad^2): what a path's rod
    coefficients and force terms are made of, kept with a prepared path."""
    from planning.kinematics.cylinders import cylinder_derivatives

    def build():
        s = np.linspace(0.0, 1.0, JET_POINTS)
        q, qs, qss, _ = path.derivatives(s, order=2)
        _, first, second = cylinder_derivatives(machine, q)
        return s, q, qs, qss, first, second

    return derived(path, "jets", build)


class ByteBoundedCache:
    """Prepared paths by value, least recently used first out, their derived arrays at most
    ``max_bytes`` together (an entry larger than that alone is not kept)."""

    def __init__(self, max_bytes: int) -> None:
        self.max_bytes = max_bytes
        self._entries: OrderedDict[Hashable, tuple[PreparedPath, int]] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()
        self.hits = self.misses = self.evictions = 0

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, path: PreparedPath) -> bool:
        return path.key in self._entries

    @property
    def bytes(self) -> int:
        """Bytes of the kept entries' derived arrays, as last measured."""
        return self._bytes

    def get(self, key: Hashable, build: Callable[[], PreparedPath]) -> PreparedPath:
        """The kept prepared path whose ``key`` is ``key``, or ``build()`` (which checks the path
        and may raise: nothing is kept then), kept."""
        with self._lock:
            entry = self._entries.get(key)
            if entry is not None:
                self._entries.move_to_end(key)
                self.hits += 1
                return entry[0]
            self.misses += 1
        built = build()
        with self._lock:
            entry = self._entries.get(built.key)
            if entry is not None:       # another thread built it meanwhile
                return entry[0]
            built._cache = self
            self._entries[built.key] = (built, 0)
        self.resized(built)
        return built

    def resized(self, path: PreparedPath) -> None:
        """Re-measure ``path`` (its derived values grew) and drop the least recently used past
        the budget."""
        size = path.nbytes
        with self._lock:
            entry = self._entries.get(path.key)
            if entry is None or entry[0] is not path:
                return
            if size > self.max_bytes:           # alone past the budget: not kept
                del self._entries[path.key]
                path._cache = None
                self._bytes -= entry[1]
                self.evictions += 1
                return
            self._bytes += size - entry[1]
            self._entries[path.key] = (path, size)
            while self._entries and self._bytes > self.max_bytes:
                _, (oldest, old_size) = self._entries.popitem(last=False)
                oldest._cache = None
                self._bytes -= old_size
                self.evictions += 1

    def clear(self) -> None:
        with self._lock:
            for path, _ in self._entries.values():
                path._cache = None
            self._entries.clear()
            self._bytes = 0
