"""Jet functions recorded once and replayed compiled: a few calls per evaluation, not one per
operation.

A function written against the backend operations (``backend.py``: the linkage's lengths, the
tip inverse kinematics) is traced once on ``Traced`` placeholders: every arithmetic operation and
every elementary function is recorded on a ``Tape`` with its constants (the linkage's lengths and
angles folded in as numbers). ``Tape.__call__`` then evaluates the recorded jets on packed inputs
((K, N) arrays, K = 3 or 4: the value and its first K - 1 derivatives, as ``jet.py`` packs them)
in a few compiled passes (``run``, numba), where the same function on ``Jet`` values makes a
Python call per operation (about 3 us each: a few hundred microseconds per evaluation of the
linkage, whatever N). Products, quotients and the elementary functions' chain rules are
``jet_kernels.py``'s own compiled functions, sums and scalings as ``Jet`` does them, and the
values of sin, cos, arccos and arctan2 are numpy's, computed between two passes (``_Stage``):
the numbers are the jets' own to the bit (``tests/planning/test_jet_tape.py``).
The linkage and the inverse kinematics stay written once: the tape is derived from them, never
edited.

Only what those functions use is recorded: +, -, *, / between placeholders and scalars, negation,
sqrt, sin, cos, arccos (of its argument clipped to [-1, 1]) and atan2. Anything else (an array
operand, a comparison, a branch on a value) raises ``TypeError`` while tracing.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planning.kinematics import jet_kernels as kernels

# operation codes: (code, output, a, b, constant)
CONSTANT, ADD, SUBTRACT, MULTIPLY, DIVIDE = 0, 1, 2, 3, 4
ADD_CONSTANT, SUBTRACT_CONSTANT, CONSTANT_MINUS, SCALE, NEGATE, CONSTANT_OVER = 5, 6, 7, 8, 9, 10
SQRT, SIN, COS, ARCCOS, ATAN2 = 11, 12, 13, 14, 15


def _is_scalar(value) -> bool:
    return isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value,
                                                                                       bool)


class Traced:
    """A placeholder for a jet while a function is traced: its slot on the tape."""

    __slots__ = ("tape", "slot")
    __array_ufunc__ = None      # numpy defers ``array * traced`` to Traced (then refused)

    def __init__(self, tape: "_Recorder", slot: int) -> None:
        self.tape, self.slot = tape, slot

    def _binary(self, other, code: int, with_constant: int, reversed_code: int | None = None):
        if isinstance(other, Traced):
            return self.tape.record(code, self.slot, other.slot)
        if _is_scalar(other):
            return self.tape.record(with_constant, self.slot, constant=float(other))
        raise TypeError(f"a traced jet cannot meet {type(other).__name__}")

    def __add__(self, other):
        return self._binary(other, ADD, ADD_CONSTANT)

    __radd__ = __add__

    def __sub__(self, other):
        return self._binary(other, SUBTRACT, SUBTRACT_CONSTANT)

    def __rsub__(self, other):
        if not _is_scalar(other):
            raise TypeError(f"a traced jet cannot meet {type(other).__name__}")
        return self.tape.record(CONSTANT_MINUS, self.slot, constant=float(other))

    def __mul__(self, other):
        return self._binary(other, MULTIPLY, SCALE)

    __rmul__ = __mul__

    def __truediv__(self, other):
        if _is_scalar(other):       # as ``Jet``: times the reciprocal
            return self.tape.record(SCALE, self.slot, constant=1.0 / other)
        return self._binary(other, DIVIDE, SCALE)

    def __rtruediv__(self, other):
        if not _is_scalar(other):
            raise TypeError(f"a traced jet cannot meet {type(other).__name__}")
        return self.tape.record(CONSTANT_OVER, self.slot, constant=float(other))

    def __neg__(self):
        return self.tape.record(NEGATE, self.slot)

    def __bool__(self):
        raise TypeError("a traced jet has no truth value: the function branches on a value")

    __lt__ = __le__ = __gt__ = __ge__ = lambda self, other: self.__bool__()


class TracedOps:
    """The backend functions (``backend.py``) on placeholders; on plain numbers, numpy's."""

    @staticmethod
    def _unary(x, code: int, numeric):
        if isinstance(x, Traced):
            return x.tape.record(code, x.slot)
        return float(numeric(x))

    @staticmethod
    def sqrt(x):
        return TracedOps._unary(x, SQRT, np.sqrt)

    @staticmethod
    def sin(x):
        return TracedOps._unary(x, SIN, np.sin)

    @staticmethod
    def cos(x):
        return TracedOps._unary(x, COS, np.cos)

    @staticmethod
    def arccos(x):
        return TracedOps._unary(x, ARCCOS, lambda v: np.arccos(np.clip(v, -1.0, 1.0)))

    @staticmethod
    def atan2(y, x):
        if not isinstance(y, Traced) and not isinstance(x, Traced):
            return float(np.arctan2(y, x))
        tape = y.tape if isinstance(y, Traced) else x.tape
        y, x = (v if isinstance(v, Traced) else tape.constant(v) for v in (y, x))
        return tape.record(ATAN2, y.slot, x.slot)


class _Recorder:
    """The operations recorded so far, each with its own output slot."""

    def __init__(self, inputs: int) -> None:
        self.inputs = inputs
        self.operations: list[tuple[int, int, int, int, float]] = []

    @property
    def slots(self) -> int:
        return self.inputs + len(self.operations)

    def record(self, code: int, a: int, b: int = -1, constant: float = 0.0) -> Traced:
        out = self.slots
        self.operations.append((code, out, a, b, constant))
        return Traced(self, out)

    def constant(self, value) -> Traced:
        if not _is_scalar(value):
            raise TypeError(f"a traced jet cannot meet {type(value).__name__}")
        return self.record(CONSTANT, -1, constant=float(value))


TRANSCENDENTAL = (SIN, COS, ARCCOS, ATAN2)
"""Operations whose values come from numpy (``_Stage.values``), as ``jet.py`` takes them."""


class _Stage:
    """The operations run in one compiled call, and the numpy values of the elementary
    functions among them, taken from registers filled by earlier stages."""

    def __init__(self, code, constants, trig, atan_y, atan_x, acos) -> None:
        self.code = np.array(code, dtype=np.int64).reshape(-1, 6)
        self.constants = np.array(constants, dtype=float)
        self.trig, self.atan_y, self.atan_x, self.acos = (np.array(v, dtype=np.int64)
                                                          for v in (trig, atan_y, atan_x, acos))

    def values(self, r: np.ndarray) -> np.ndarray:
        """(rows, N): sin, then cos, of the ``trig`` registers' values, arctan2 of the
        ``atan_y`` over the ``atan_x`` ones, arccos of the ``acos`` ones clipped to [-1, 1]."""
        parts = []
        if self.trig.size:
            angles = r[self.trig, 0]
            parts += [np.sin(angles), np.cos(angles)]
        if self.atan_y.size:
            parts.append(np.arctan2(r[self.atan_y, 0], r[self.atan_x, 0]))
        if self.acos.size:
            parts.append(np.arccos(np.clip(r[self.acos, 0], -1.0, 1.0)))
        if not parts:
            return np.empty((0, r.shape[2]))
        return np.ascontiguousarray(np.concatenate(parts))


class Tape:
    """A function of ``inputs`` jets traced once (``trace``), replayed on packed jets.

    The operations run in stages: an elementary function's value (sin, cos, arccos, arctan2)
    is numpy's, computed between two compiled calls from the registers its argument is in (as
    ``jet.py`` does, so that the numbers are its own to the bit), and each operation runs in
    the first stage after those values are known."""

    def __init__(self, recorder: _Recorder, outputs: list[int]) -> None:
        operations = recorder.operations
        origin = {op[1]: op for op in operations}
        # what the outputs need, and each slot's stage: one more after an elementary function
        live, stack = set(), list(outputs)
        while stack:
            slot = stack.pop()
            if slot in live or slot < recorder.inputs:
                continue
            live.add(slot)
            stack += [v for v in origin[slot][2:4] if v >= 0]
        level = {slot: 0 for slot in range(recorder.inputs)}
        for code, out, a, b, _ in operations:
            before = max([level[v] for v in (a, b) if v >= 0], default=0)
            level[out] = before + (code in TRANSCENDENTAL)
        order = sorted((op for op in operations if op[1] in live),
                       key=lambda op: level[op[1]])        # stable: a valid order still
        # registers: a slot's value lives from its operation to its last use, then its
        # register is reused (outputs are kept to the end), so a pass stays in cache
        last_use = {}
        for index, (_, _, a, b, _) in enumerate(order):
            for slot in (a, b):
                if slot >= 0:
                    last_use[slot] = index
        for slot in outputs:
            last_use[slot] = len(order)
        register = {slot: slot for slot in range(recorder.inputs)}
        free, count = [], recorder.inputs
        stages = {}
        for index, (op, out, a, b, constant) in enumerate(order):
            stage = stages.setdefault(level[out], {"code": [], "constants": [], "trig": {},
                                                   "atan": [], "acos": []})
            first = second = -1
            if op in (SIN, COS):    # sin and cos of one slot share their values
                first = stage["trig"].setdefault(a, len(stage["trig"]))
            elif op == ATAN2:
                stage["atan"].append((register[a], register[b]))
                first = len(stage["atan"]) - 1
            elif op == ARCCOS:
                stage["acos"].append(register[a])
                first = len(stage["acos"]) - 1
            target = free.pop() if free else count
            count = max(count, target + 1)
            stage["code"].append([op, target, register.get(a, -1), register.get(b, -1), first,
                                  second])
            stage["constants"].append(constant)
            register[out] = target
            for slot in {a, b}:     # free what this operation used for the last time
                if slot >= 0 and last_use.get(slot) == index:
                    free.append(register[slot])
        self.stages = []
        for key in sorted(stages):
            stage = stages[key]
            trig = sorted(stage["trig"], key=stage["trig"].get)
            n_trig, n_atan = len(trig), len(stage["atan"])
            for row in stage["code"]:           # rows of ``_Stage.values``
                if row[0] in (SIN, COS):
                    row[5] = n_trig + row[4]        # the cosines after every sine
                elif row[0] == ATAN2:
                    row[4] += 2 * n_trig
                elif row[0] == ARCCOS:
                    row[4] += 2 * n_trig + n_atan
            # an argument's register still holds it when its stage starts (it is freed after
            # its last use only)
            self.stages.append(_Stage(stage["code"], stage["constants"],
                                      [register[slot] for slot in trig],
                                      [y for y, _ in stage["atan"]],
                                      [x for _, x in stage["atan"]], stage["acos"]))
        self.inputs = recorder.inputs
        self.registers = count
        self.outputs = np.array([register[slot] for slot in outputs], dtype=np.int64)

    def __call__(self, packed: np.ndarray) -> np.ndarray:
        """The outputs (outputs, K, N) at the packed input jets ``packed`` (inputs, K, N),
        K = 3 or 4."""
        packed = np.asarray(packed, dtype=float)
        if packed.ndim != 3 or packed.shape[0] != self.inputs or packed.shape[1] not in (3, 4):
            raise ValueError(f"a tape of {self.inputs} inputs takes (inputs, 3 or 4, N) jets, "
                             f"got {packed.shape}")
        r = np.empty((self.registers,) + packed.shape[1:])
        r[:self.inputs] = packed
        for stage in self.stages:
            run(stage.code, stage.constants, r, stage.values(r))
        return r[self.outputs]


def trace(function, inputs: int) -> Tape:
    """``function``'s jets as a ``Tape``: it is called once with ``inputs`` placeholders and
    returns one or a tuple of results (placeholders or numbers)."""
    recorder = _Recorder(inputs)
    results = function(*(Traced(recorder, i) for i in range(inputs)))
    if not isinstance(results, tuple):
        results = (results,)
    outputs = [r.slot if isinstance(r, Traced) else recorder.constant(r).slot for r in results]
    return Tape(recorder, outputs)


def variables(x: np.ndarray, order: int = 3) -> np.ndarray:
    """Packed jets (M, order + 1, N) of M independent variables, the columns of x (N, M): each
    x, 1, 0 (, 0)."""
    packed = np.zeros((x.shape[1], order + 1, x.shape[0]))
    packed[:, 0], packed[:, 1] = x.T, 1.0
    return packed


# compiled when imported (explicit signature, cached on disk), so that no request pays for it
@njit("void(int64[:, ::1], float64[::1], float64[:, :, ::1], float64[:, ::1])", cache=True,
      error_model="numpy")
def run(code, constants, r, values):  # pragma: no cover - compiled
    """The operations of one stage (``code``: operation, output, a, b and its rows of
    ``values``) on the registers ``r`` (registers, K, N), in place: the jets' products,
    quotients and elementary functions by ``jet_kernels.py`` (the elementary functions' values
    numpy's, ``values``), sums and scalings as ``Jet`` does them."""
    k, n = r.shape[1], r.shape[2]
    for row in range(code.shape[0]):
        op, out, a, b = code[row, 0], code[row, 1], code[row, 2], code[row, 3]
        first, second = code[row, 4], code[row, 5]
        c = constants[row]
        o = r[out]
        if op == MULTIPLY:
            o[:] = kernels.multiply(r[a], r[b])
        elif op == DIVIDE:
            o[:] = kernels.divide(r[a], r[b])
        elif op == CONSTANT_OVER:       # the constant as a jet, as ``Jet.__rtruediv__``
            constant = np.zeros((k, n))
            constant[0] = c
            o[:] = kernels.divide(constant, r[a])
        elif op == SQRT:
            o[:] = kernels.sqrt(r[a])
        elif op == SIN:
            o[:] = kernels.sine(r[a], values[first], values[second])
        elif op == COS:
            o[:] = kernels.cosine(r[a], values[first], values[second])
        elif op == ATAN2:
            o[:] = kernels.arctan2(r[a], r[b], values[first])
        elif op == ARCCOS:              # its argument clipped to [-1, 1], as ``np.clip``
            clipped = np.empty(n)
            for i in range(n):
                v = r[a, 0, i]
                clipped[i] = -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)
            o[:] = kernels.arccos(r[a], clipped, values[first])
        elif op == CONSTANT:
            o[:] = 0.0
            o[0] = c
        else:
            for j in range(k):
                for i in range(n):
                    v = r[a, j, i]
                    if op == ADD:
                        o[j, i] = v + r[b, j, i]
                    elif op == SUBTRACT:
                        o[j, i] = v - r[b, j, i]
                    elif op == SCALE:
                        o[j, i] = v * c
                    elif op == NEGATE or op == CONSTANT_MINUS:
                        o[j, i] = -v
                    else:                   # ADD_CONSTANT, SUBTRACT_CONSTANT: the value only
                        o[j, i] = v
            for i in range(n):              # the value of a sum or difference with a constant
                if op == ADD_CONSTANT:
                    o[0, i] = r[a, 0, i] + c
                elif op == SUBTRACT_CONSTANT:
                    o[0, i] = r[a, 0, i] - c
                elif op == CONSTANT_MINUS:
                    o[0, i] = c - r[a, 0, i]
