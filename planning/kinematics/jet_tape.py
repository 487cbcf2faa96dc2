"""Jet functions recorded once and replayed compiled: one call per evaluation, not one per operation.

A function written against the backend operations (``backend.py``: the linkage's lengths, the
tip inverse kinematics) is traced once on ``Traced`` placeholders: every arithmetic operation and
every elementary function is recorded on a ``Tape`` with its constants (the linkage's lengths and
angles folded in as numbers). ``Tape.__call__`` then evaluates the recorded jets on packed inputs
((K, N) arrays, K = 3 or 4: the value and its first K - 1 derivatives, as ``jet.py`` packs them)
in one compiled pass (``run``, numba), where the same function on ``Jet`` values makes a Python
call per operation (about 3 us each, a few hundred microseconds per evaluation of the linkage,
whatever N). The formulas are ``jet.py``'s packed ones (``jet_kernels.py``) term by term; the
values of arccos and arctan2 are libm's here and numpy's (SIMD) there, which may differ in the
last bit, so the two agree to round-off, not always to the bit (``tests/planning/
test_jet_tape.py``). The linkage and the inverse kinematics stay written once: the tape is
derived from them, never edited.

Only what those functions use is recorded: +, -, *, / between placeholders and scalars, negation,
sqrt, sin, cos, arccos (of its argument clipped to [-1, 1]) and atan2. Anything else (an array
operand, a comparison, a branch on a value) raises ``TypeError`` while tracing.
"""

from __future__ import annotations

import numpy as np
from numba import njit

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


class Tape:
    """A function of ``inputs`` jets traced once (``trace``), replayed on packed jets."""

    def __init__(self, recorder: _Recorder, outputs: list[int]) -> None:
        # Registers: each slot's value lives from its operation to its last use; a register
        # is reused after that (outputs are kept to the end), so the pass stays in cache.
        last_use = {}
        for index, (_, _, a, b, _) in enumerate(recorder.operations):
            for slot in (a, b):
                if slot >= 0:
                    last_use[slot] = index
        for slot in outputs:
            last_use[slot] = len(recorder.operations)
        register = {slot: slot for slot in range(recorder.inputs)}
        free, count = [], recorder.inputs
        code, constants = [], []
        for index, (op, out, a, b, constant) in enumerate(recorder.operations):
            if out not in last_use:     # never used: not run
                continue
            if free:
                target = free.pop()
            else:
                target, count = count, count + 1
            code.append((op, target, register.get(a, -1), register.get(b, -1)))
            constants.append(constant)
            register[out] = target
            for slot in {a, b}:         # free what this operation used for the last time
                if slot >= 0 and last_use.get(slot) == index:
                    free.append(register[slot])
        self.inputs = recorder.inputs
        self.registers = count
        self.code = np.array(code, dtype=np.int64).reshape(-1, 4)
        self.constants = np.array(constants, dtype=float)
        self.outputs = np.array([register[slot] for slot in outputs], dtype=np.int64)

    def __call__(self, packed: np.ndarray) -> np.ndarray:
        """The outputs (outputs, K, N) at the packed input jets ``packed`` (inputs, K, N),
        K = 3 or 4."""
        packed = np.ascontiguousarray(packed, dtype=float)
        if packed.shape[0] != self.inputs or packed.shape[1] not in (3, 4):
            raise ValueError(f"a tape of {self.inputs} inputs takes (inputs, 3 or 4, N) jets, "
                             f"got {packed.shape}")
        return run(self.code, self.constants, packed, self.registers, self.outputs)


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
@njit("float64[:, :, ::1](int64[:, ::1], float64[::1], float64[:, :, ::1], int64, int64[::1])",
      cache=True, error_model="numpy")
def run(code, constants, inputs, registers, outputs):  # pragma: no cover - compiled
    """Every operation of ``code`` on the packed ``inputs`` (inputs, K, N), in order; the
    ``outputs`` registers (outputs, K, N). Each formula as ``jet_kernels.py`` states it."""
    k, n = inputs.shape[1], inputs.shape[2]
    r = np.empty((registers, k, n))
    r[:inputs.shape[0]] = inputs
    for row in range(code.shape[0]):
        op, out, a, b = code[row, 0], code[row, 1], code[row, 2], code[row, 3]
        c = constants[row]
        o = r[out]
        if op == CONSTANT:
            o[:] = 0.0
            o[0] = c
        elif op == ADD:
            for j in range(k):
                for i in range(n):
                    o[j, i] = r[a, j, i] + r[b, j, i]
        elif op == SUBTRACT:
            for j in range(k):
                for i in range(n):
                    o[j, i] = r[a, j, i] - r[b, j, i]
        elif op == ADD_CONSTANT or op == SUBTRACT_CONSTANT:
            for j in range(1, k):
                for i in range(n):
                    o[j, i] = r[a, j, i]
            for i in range(n):
                o[0, i] = r[a, 0, i] + c if op == ADD_CONSTANT else r[a, 0, i] - c
        elif op == CONSTANT_MINUS:
            for j in range(1, k):
                for i in range(n):
                    o[j, i] = -r[a, j, i]
            for i in range(n):
                o[0, i] = c - r[a, 0, i]
        elif op == SCALE:
            for j in range(k):
                for i in range(n):
                    o[j, i] = r[a, j, i] * c
        elif op == NEGATE:
            for j in range(k):
                for i in range(n):
                    o[j, i] = -r[a, j, i]
        elif op == MULTIPLY:
            for i in range(n):
                u0, u1, u2 = r[a, 0, i], r[a, 1, i], r[a, 2, i]
                w0, w1, w2 = r[b, 0, i], r[b, 1, i], r[b, 2, i]
                third = r[a, 3, i] * w0 + 3.0 * (u2 * w1 + u1 * w2) + u0 * r[b, 3, i] \
                    if k > 3 else 0.0
                o[0, i] = u0 * w0
                o[1, i] = u1 * w0 + u0 * w1
                o[2, i] = u2 * w0 + 2.0 * u1 * w1 + u0 * w2
                if k > 3:
                    o[3, i] = third
        elif op == DIVIDE or op == CONSTANT_OVER:
            for i in range(n):
                w0, w1, w2 = r[a, 0, i], r[a, 1, i], r[a, 2, i]
                u0, u1, u2, u3 = c, 0.0, 0.0, 0.0       # CONSTANT_OVER: c / w
                if op == DIVIDE:
                    w0, w1, w2 = r[b, 0, i], r[b, 1, i], r[b, 2, i]
                    u0, u1, u2 = r[a, 0, i], r[a, 1, i], r[a, 2, i]
                    if k > 3:
                        u3 = r[a, 3, i]
                w3 = (r[b, 3, i] if op == DIVIDE else r[a, 3, i]) if k > 3 else 0.0
                q = u0 / w0
                q1 = (u1 - q * w1) / w0
                q2 = (u2 - 2.0 * q1 * w1 - q * w2) / w0
                o[0, i], o[1, i], o[2, i] = q, q1, q2
                if k > 3:
                    o[3, i] = (u3 - 3.0 * (q2 * w1 + q1 * w2) - q * w3) / w0
        else:       # f(x) by the chain rule from f and its derivatives at x's value
            for i in range(n):
                v = r[a, 0, i]
                if op == ATAN2:
                    x0, x1, x2 = r[b, 0, i], r[b, 1, i], r[b, 2, i]
                    y0, y1, y2 = v, r[a, 1, i], r[a, 2, i]
                    rr = x0 * x0 + y0 * y0
                    r1 = 2.0 * (x0 * x1 + y0 * y1)
                    n0 = x0 * y1 - y0 * x1
                    n1 = x0 * y2 - y0 * x2
                    d1 = n0 / rr
                    d2 = (n1 - d1 * r1) / rr
                    third = 0.0
                    if k > 3:
                        r2 = 2.0 * (x1 * x1 + x0 * x2 + y1 * y1 + y0 * y2)
                        n2 = x1 * y2 + x0 * r[a, 3, i] - y1 * x2 - y0 * r[b, 3, i]
                        third = (n2 - 2.0 * d2 * r1 - d1 * r2) / rr
                    o[0, i], o[1, i], o[2, i] = np.arctan2(y0, x0), d1, d2
                    if k > 3:
                        o[3, i] = third
                    continue
                if op == SQRT:
                    f = np.sqrt(v)
                    df = 0.5 / f
                    ddf = -0.5 * df / v
                    dddf = -1.5 * ddf / v
                elif op == SIN:
                    s, co = np.sin(v), np.cos(v)
                    f, df, ddf, dddf = s, co, -s, -co
                elif op == COS:
                    s, co = np.sin(v), np.cos(v)
                    f, df, ddf, dddf = co, -s, -co, s
                else:       # ARCCOS
                    u = min(max(v, -1.0), 1.0)
                    w = 1.0 - u * u
                    df = -1.0 / np.sqrt(w)
                    ddf = df * u / w
                    dddf = df * (1.0 + 2.0 * u * u) / (w * w) if k > 3 else 0.0
                    f = np.arccos(u)
                u1, u2 = r[a, 1, i], r[a, 2, i]
                third = dddf * u1 * u1 * u1 + 3.0 * ddf * u1 * u2 + df * r[a, 3, i] \
                    if k > 3 else 0.0
                o[0, i] = f
                o[1, i] = df * u1
                o[2, i] = ddf * u1 * u1 + df * u2
                if k > 3:
                    o[3, i] = third
    result = np.empty((outputs.size, k, n))
    for j in range(outputs.size):
        result[j] = r[outputs[j]]
    return result
