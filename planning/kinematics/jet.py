"""Forward-mode differentiation for numpy arrays: a value and its first three derivatives.

The linkage equations (``linkage.py``) and the tip inverse kinematics (``tip.py``) are written
once; evaluated on a ``Jet`` seeded with ``Jet.variable(x)`` they return the value with its exact
first, second and (unless ``order=2``) third derivatives with respect to ``x`` (and with
``order=4`` the fourth too: what the exact search of a rod jerk's peak needs, its slope the rod
snap), vectorised over
arrays. CasADi's symbolic AD of the same equations gives the same numbers (the tests compare them)
but is about ten times slower for plan-sized batches, so numerical work uses jets and the
optimisers use CasADi.

A jet of a 1-D array of values (``Jet.variable`` of one, and what it meets: constants and other
such jets of as many values) is packed, its parts the rows of one (K, N) array, and its
arithmetic compiled (``jet_kernels.py``): one call per operation instead of a dozen numpy
operations, the same numbers to the bit. Any other jet (parts of other shapes, or mixed with
arrays) is a jet of four numpy values, by the same formulas below.
"""

from __future__ import annotations

import numpy as np

from planning.kinematics import jet_kernels as kernels


def _scalar(value) -> bool:
    """A Python or numpy float, or an int: what a packed jet combines with by itself."""
    kind = type(value)
    return kind is float or kind is int or (isinstance(value, float))


def _packed_pair(u: "Jet", w) -> tuple[np.ndarray, np.ndarray] | None:
    """Both jets' packed arrays when both are packed over as many values, else None."""
    if type(w) is not Jet:
        return None
    a, b = u._packed, w._packed
    if a is None or b is None or a.shape[1] != b.shape[1]:
        return None
    return a, b


class Jet:
    """A value ``v`` with derivatives ``d1``, ``d2``, ``d3`` (and ``d4``) with respect to one
    scalar variable.

    ``d3`` is None in a second-order jet, ``d4`` in a second- or third-order one; every result
    is then of the lowest order of its operands. A fourth-order jet is never packed.
    """

    __slots__ = ("_v", "_d1", "_d2", "_d3", "_d4", "_packed")
    __array_ufunc__ = None  # make numpy defer `array * jet` to Jet.__rmul__

    def __init__(self, v, d1, d2, d3=None, d4=None) -> None:
        self._v, self._d1, self._d2, self._d3, self._d4 = v, d1, d2, d3, d4
        self._packed = None

    # The parts: a packed jet's rows, else the values given.
    v = property(lambda self: self._v if self._packed is None else self._packed[0])
    d1 = property(lambda self: self._d1 if self._packed is None else self._packed[1])
    d2 = property(lambda self: self._d2 if self._packed is None else self._packed[2])
    d3 = property(lambda self: self._d3 if self._packed is None else
                  (self._packed[3] if self._packed.shape[0] > 3 else None))
    d4 = property(lambda self: self._d4 if self._packed is None else None)

    @classmethod
    def variable(cls, x, order: int = 3) -> "Jet":
        """The independent variable x: dx/dx = 1, higher derivatives 0. ``order`` 2, 3 or 4."""
        x = np.asarray(x, dtype=float)
        if x.ndim == 1 and order <= 3:
            packed = np.zeros((4 if order >= 3 else 3, x.size))
            packed[0], packed[1] = x, 1.0
            return _packed(packed)
        zeros = np.zeros_like(x)
        return cls(x, np.ones_like(x), zeros, zeros if order >= 3 else None,
                   zeros if order >= 4 else None)

    @staticmethod
    def lift(value) -> "Jet":
        """``value`` as a Jet: constants have zero derivatives."""
        return value if isinstance(value, Jet) else Jet(value, 0.0, 0.0, 0.0, 0.0)

    def _sum(self, other, sign: float):
        """self + sign other on packed arrays, or None when they are not both packed alike."""
        a = self._packed
        if a is None:
            return None
        if _scalar(other):
            packed = a.copy()
            if sign > 0:
                packed[0] += other
            else:
                packed[0] -= other
            return _packed(packed)
        pair = _packed_pair(self, other)
        if pair is None:
            return None
        a, b = pair
        if a.shape[0] != b.shape[0]:        # second order as soon as either is
            k = min(a.shape[0], b.shape[0])
            a, b = a[:k], b[:k]
        return _packed(a + b if sign > 0 else a - b)

    def __add__(self, other):
        packed = self._sum(other, 1.0)
        if packed is not None:
            return packed
        if not isinstance(other, Jet):
            return Jet(self.v + other, self.d1, self.d2, self.d3, self.d4)
        return Jet(self.v + other.v, self.d1 + other.d1, self.d2 + other.d2,
                   _third(self, other, lambda: self.d3 + other.d3),
                   _fourth(self, other, lambda: self.d4 + other.d4))

    __radd__ = __add__

    def __neg__(self):
        if self._packed is not None:
            return _packed(-self._packed)
        return Jet(-self.v, -self.d1, -self.d2, _negated(self.d3), _negated(self.d4))

    def __sub__(self, other):
        packed = self._sum(other, -1.0)
        if packed is not None:
            return packed
        if not isinstance(other, Jet):
            return Jet(self.v - other, self.d1, self.d2, self.d3, self.d4)
        return Jet(self.v - other.v, self.d1 - other.d1, self.d2 - other.d2,
                   _third(self, other, lambda: self.d3 - other.d3),
                   _fourth(self, other, lambda: self.d4 - other.d4))

    def __rsub__(self, other):
        a = self._packed
        if a is not None and _scalar(other):
            packed = -a
            packed[0] = other - a[0]
            return _packed(packed)
        return Jet(other - self.v, -self.d1, -self.d2, _negated(self.d3),
                   _negated(self.d4))

    def __mul__(self, other):
        a = self._packed
        if a is not None:
            if _scalar(other):
                return _packed(a * other)
            pair = _packed_pair(self, other)
            if pair is not None:
                return _packed(kernels.multiply(*pair))
        if not isinstance(other, Jet):
            return Jet(self.v * other, self.d1 * other, self.d2 * other,
                       None if self.d3 is None else self.d3 * other,
                       None if self.d4 is None else self.d4 * other)
        u, w = self, other
        return Jet(u.v * w.v,
                   u.d1 * w.v + u.v * w.d1,
                   u.d2 * w.v + 2.0 * u.d1 * w.d1 + u.v * w.d2,
                   _third(u, w, lambda: u.d3 * w.v + 3.0 * (u.d2 * w.d1 + u.d1 * w.d2)
                          + u.v * w.d3),
                   _fourth(u, w, lambda: u.d4 * w.v + 4.0 * (u.d3 * w.d1 + u.d1 * w.d3)
                           + 6.0 * u.d2 * w.d2 + u.v * w.d4))

    __rmul__ = __mul__

    def __truediv__(self, other):
        if not isinstance(other, Jet):
            return self * (1.0 / other)
        pair = _packed_pair(self, other)
        if pair is not None:
            return _packed(kernels.divide(*pair))
        u, w = self, other
        q = u.v / w.v
        q1 = (u.d1 - q * w.d1) / w.v
        q2 = (u.d2 - 2.0 * q1 * w.d1 - q * w.d2) / w.v
        q3 = _third(u, w, lambda: (u.d3 - 3.0 * (q2 * w.d1 + q1 * w.d2) - q * w.d3) / w.v)
        # (q w)^(4) = u^(4): Leibniz's rule solved for q^(4)
        q4 = None if q3 is None else _fourth(u, w, lambda: (
            u.d4 - 4.0 * (q3 * w.d1 + q1 * w.d3) - 6.0 * q2 * w.d2 - q * w.d4) / w.v)
        return Jet(q, q1, q2, q3, q4)

    def __rtruediv__(self, other):
        if self._packed is not None and _scalar(other):    # the constant as a packed jet
            constant = np.zeros_like(self._packed)
            constant[0] = other
            return _packed(kernels.divide(constant, self._packed))
        return Jet.lift(other) / self

    def apply(self, f, df, ddf, dddf=None, ddddf=None) -> "Jet":
        """f(self) by the chain rule (Faa di Bruno), given f and its derivatives at the value."""
        u1, u2 = self.d1, self.d2
        third = None if self.d3 is None else (dddf * u1 * u1 * u1 + 3.0 * ddf * u1 * u2
                                              + df * self.d3)
        fourth = None
        if third is not None and self.d4 is not None:
            u3 = self.d3
            fourth = (ddddf * u1 * u1 * u1 * u1 + 6.0 * dddf * u1 * u1 * u2
                      + ddf * (3.0 * u2 * u2 + 4.0 * u1 * u3) + df * self.d4)
        return Jet(f, df * u1, ddf * u1 * u1 + df * u2, third, fourth)


def _packed(packed: np.ndarray) -> Jet:
    """The jet whose parts are the rows of ``packed`` ((3 or 4, N), C order)."""
    jet = _new(Jet)
    jet._packed = packed
    return jet


_new = object.__new__


def _third(a: Jet, b: Jet, compute):
    """The third derivative of a binary result: None as soon as either operand is second order."""
    return None if a.d3 is None or b.d3 is None else compute()


def _fourth(a: Jet, b: Jet, compute):
    """The fourth derivative of a binary result: None unless both operands are fourth order."""
    return None if a.d4 is None or b.d4 is None else compute()


def _negated(derivative):
    """-``derivative``, or None for a derivative the jet does not carry."""
    return None if derivative is None else -derivative


class JetOps:
    """The backend functions of ``backend.py`` on jets (constants are lifted)."""

    @staticmethod
    def sqrt(x) -> Jet:
        x = Jet.lift(x)
        if x._packed is not None:
            return _packed(kernels.sqrt(x._packed))
        root = np.sqrt(x.v)
        d1 = 0.5 / root
        d2 = -0.5 * d1 / x.v
        d3 = None if x.d3 is None else -1.5 * d2 / x.v
        return x.apply(root, d1, d2, d3, None if x.d4 is None else -2.5 * d3 / x.v)

    @staticmethod
    def sin(x) -> Jet:
        x = Jet.lift(x)
        if x._packed is not None:
            v = x._packed[0]
            return _packed(kernels.sine(x._packed, np.sin(v), np.cos(v)))
        s, c = np.sin(x.v), np.cos(x.v)
        return x.apply(s, c, -s, -c, s)

    @staticmethod
    def cos(x) -> Jet:
        x = Jet.lift(x)
        if x._packed is not None:
            v = x._packed[0]
            return _packed(kernels.cosine(x._packed, np.sin(v), np.cos(v)))
        s, c = np.sin(x.v), np.cos(x.v)
        return x.apply(c, -s, -c, s, c)

    @staticmethod
    def arccos(x) -> Jet:
        x = Jet.lift(x)
        u = np.clip(x.v, -1.0, 1.0)
        if x._packed is not None:
            return _packed(kernels.arccos(x._packed, u, np.arccos(u)))
        w = 1.0 - u * u
        d1 = -1.0 / np.sqrt(w)
        d3 = None if x.d3 is None else d1 * (1.0 + 2.0 * u * u) / (w * w)
        d4 = None if x.d4 is None else d1 * u * (9.0 + 6.0 * u * u) / (w * w * w)
        return x.apply(np.arccos(u), d1, d1 * u / w, d3, d4)

    @staticmethod
    def atan2(y, x) -> Jet:
        """atan2(y, x): with r = x^2 + y^2 and n = x y' - y x', the derivative is n / r (each
        higher one from r theta' = n differentiated by Leibniz's rule)."""
        y, x = Jet.lift(y), Jet.lift(x)
        pair = _packed_pair(y, x)
        if pair is not None:
            return _packed(kernels.arctan2(*pair, np.arctan2(pair[0][0], pair[1][0])))
        r = x.v * x.v + y.v * y.v
        r1 = 2.0 * (x.v * x.d1 + y.v * y.d1)
        n = x.v * y.d1 - y.v * x.d1
        n1 = x.v * y.d2 - y.v * x.d2
        d1 = n / r
        d2 = (n1 - d1 * r1) / r
        d3 = None
        if x.d3 is not None and y.d3 is not None:
            r2 = 2.0 * (x.d1 * x.d1 + x.v * x.d2 + y.d1 * y.d1 + y.v * y.d2)
            n2 = x.d1 * y.d2 + x.v * y.d3 - y.d1 * x.d2 - y.v * x.d3
            d3 = (n2 - 2.0 * d2 * r1 - d1 * r2) / r
        d4 = None
        if d3 is not None and x.d4 is not None and y.d4 is not None:
            r3 = 2.0 * (3.0 * (x.d1 * x.d2 + y.d1 * y.d2) + x.v * x.d3 + y.v * y.d3)
            n3 = 2.0 * (x.d1 * y.d3 - y.d1 * x.d3) + x.v * y.d4 - y.v * x.d4
            d4 = (n3 - 3.0 * (d3 * r1 + d2 * r2) - d1 * r3) / r
        return Jet(np.arctan2(y.v, x.v), d1, d2, d3, d4)
