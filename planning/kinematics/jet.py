"""Second-order forward-mode differentiation for numpy arrays: value, d/dx and d2/dx2 together.

The linkage equations are written once (``linkage.py``); evaluated on a ``Jet`` seeded with
``Jet.variable(x)`` they return the value with its exact first and second derivatives with respect
to ``x``, vectorised over arrays. CasADi's symbolic AD of the same equations gives the same numbers
(the tests compare them) but is about ten times slower for plan-sized batches, so numerical work
uses jets and the optimisers use CasADi.
"""

from __future__ import annotations

import numpy as np


class Jet:
    """A value with its first and second derivative with respect to one scalar variable."""

    __slots__ = ("v", "d1", "d2")
    __array_ufunc__ = None  # make numpy defer `array * jet` to Jet.__rmul__

    def __init__(self, v, d1, d2) -> None:
        self.v, self.d1, self.d2 = v, d1, d2

    @classmethod
    def variable(cls, x) -> "Jet":
        """The independent variable x: dx/dx = 1, d2x/dx2 = 0."""
        x = np.asarray(x, dtype=float)
        return cls(x, np.ones_like(x), np.zeros_like(x))

    @staticmethod
    def _lift(other) -> "Jet":
        return other if isinstance(other, Jet) else Jet(other, 0.0, 0.0)

    def __add__(self, other):
        if not isinstance(other, Jet):
            return Jet(self.v + other, self.d1, self.d2)
        return Jet(self.v + other.v, self.d1 + other.d1, self.d2 + other.d2)

    __radd__ = __add__

    def __neg__(self):
        return Jet(-self.v, -self.d1, -self.d2)

    def __sub__(self, other):
        if not isinstance(other, Jet):
            return Jet(self.v - other, self.d1, self.d2)
        return Jet(self.v - other.v, self.d1 - other.d1, self.d2 - other.d2)

    def __rsub__(self, other):
        return Jet(other - self.v, -self.d1, -self.d2)

    def __mul__(self, other):
        if not isinstance(other, Jet):
            return Jet(self.v * other, self.d1 * other, self.d2 * other)
        o = other
        return Jet(self.v * o.v, self.d1 * o.v + self.v * o.d1,
                   self.d2 * o.v + 2.0 * self.d1 * o.d1 + self.v * o.d2)

    __rmul__ = __mul__

    def __truediv__(self, other):
        if not isinstance(other, Jet):
            return Jet(self.v / other, self.d1 / other, self.d2 / other)
        o = other
        v = self.v / o.v
        d1 = (self.d1 - v * o.d1) / o.v
        return Jet(v, d1, (self.d2 - 2.0 * d1 * o.d1 - v * o.d2) / o.v)

    def __rtruediv__(self, other):
        return self._lift(other) / self

    def apply(self, f, df, ddf) -> "Jet":
        """f(self) by the chain rule, given f, f' and f'' evaluated at the value."""
        return Jet(f, df * self.d1, ddf * self.d1**2 + df * self.d2)


class JetOps:
    """The backend functions of ``backend.py`` on jets."""

    @staticmethod
    def sqrt(x: Jet) -> Jet:
        root = np.sqrt(x.v)
        return x.apply(root, 0.5 / root, -0.25 / (root * x.v))

    @staticmethod
    def sin(x: Jet) -> Jet:
        s, c = np.sin(x.v), np.cos(x.v)
        return x.apply(s, c, -s)

    @staticmethod
    def cos(x: Jet) -> Jet:
        s, c = np.sin(x.v), np.cos(x.v)
        return x.apply(c, -s, -c)

    @staticmethod
    def arccos(x: Jet) -> Jet:
        u = np.clip(x.v, -1.0, 1.0)
        w = 1.0 - u * u
        df = -1.0 / np.sqrt(w)
        return x.apply(np.arccos(u), df, df * u / w)

    @staticmethod
    def atan2(y, x) -> Jet:
        y, x = Jet._lift(y), Jet._lift(x)
        norm = x.v * x.v + y.v * y.v
        numerator = x.v * y.d1 - y.v * x.d1
        d1 = numerator / norm
        d2 = ((x.v * y.d2 - y.v * x.d2) * norm
              - numerator * 2.0 * (x.v * x.d1 + y.v * y.d1)) / (norm * norm)
        return Jet(np.arctan2(y.v, x.v), d1, d2)
