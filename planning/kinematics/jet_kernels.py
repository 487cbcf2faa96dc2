"""The arithmetic of packed jets (``jet.py``), compiled (numba): a jet of N values packed as a
(K, N) array, its rows the value and its first K - 1 derivatives (K = 3 or 4).

A numpy jet operation is a dozen array operations of a microsecond each, whatever N (the linkage
has a few dozen of them per call, on a few dozen points): one call of these does them all. Each
formula is the one ``jet.py`` states, term by term in the same order, so that the results are the
same to the bit (no fused multiply-add: numba keeps IEEE arithmetic unless told otherwise). The
transcendental values (sin, cos, arccos, arctan2) stay numpy's (vectorised, and not always
libm's to the last bit): they come in as arguments, and only the chain rule is done here.

In its own file for numba's cache (keyed on the source file); compiled when imported (explicit
signatures), so that no request pays for it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_PACKED = "float64[:, ::1]"
_VALUES = "float64[::1]"


def _kernel(signature: str):
    """Compiled for ``signature`` now, cached on disk; a division by zero gives inf or nan, as
    numpy's does, not an exception."""
    return njit(signature, cache=True, error_model="numpy")


@_kernel(f"{_PACKED}({_PACKED}, {_PACKED})")
def multiply(u, w):
    """u w, by Leibniz's rule; K the smaller of the two."""
    k, n = min(u.shape[0], w.shape[0]), u.shape[1]
    out = np.empty((k, n))
    for i in range(n):
        u0, u1, u2 = u[0, i], u[1, i], u[2, i]
        w0, w1, w2 = w[0, i], w[1, i], w[2, i]
        out[0, i] = u0 * w0
        out[1, i] = u1 * w0 + u0 * w1
        out[2, i] = u2 * w0 + 2.0 * u1 * w1 + u0 * w2
        if k > 3:
            out[3, i] = u[3, i] * w0 + 3.0 * (u2 * w1 + u1 * w2) + u0 * w[3, i]
    return out


@_kernel(f"{_PACKED}({_PACKED}, {_PACKED})")
def divide(u, w):
    """u / w; K the smaller of the two."""
    k, n = min(u.shape[0], w.shape[0]), u.shape[1]
    out = np.empty((k, n))
    for i in range(n):
        w0, w1, w2 = w[0, i], w[1, i], w[2, i]
        q = u[0, i] / w0
        q1 = (u[1, i] - q * w1) / w0
        q2 = (u[2, i] - 2.0 * q1 * w1 - q * w2) / w0
        out[0, i], out[1, i], out[2, i] = q, q1, q2
        if k > 3:
            out[3, i] = (u[3, i] - 3.0 * (q2 * w1 + q1 * w2) - q * w[3, i]) / w0
    return out


@njit(inline="always", error_model="numpy")
def _chain(out, x, i, f, df, ddf, dddf):
    """f(x) at point i from f and its derivatives there (Faa di Bruno), as ``Jet.apply``."""
    u1, u2 = x[1, i], x[2, i]
    out[0, i] = f
    out[1, i] = df * u1
    out[2, i] = ddf * u1 * u1 + df * u2
    if x.shape[0] > 3:
        out[3, i] = dddf * u1 * u1 * u1 + 3.0 * ddf * u1 * u2 + df * x[3, i]


@_kernel(f"{_PACKED}({_PACKED}, {_VALUES}, {_VALUES}, {_VALUES}, {_VALUES})")
def apply(x, f, df, ddf, dddf):
    """f(x) from f and its derivatives at x's values (``Jet.apply``)."""
    out = np.empty(x.shape)
    for i in range(x.shape[1]):
        _chain(out, x, i, f[i], df[i], ddf[i], dddf[i])
    return out


@_kernel(f"{_PACKED}({_PACKED})")
def sqrt(x):
    """sqrt(x) (``JetOps.sqrt``; IEEE square roots, numpy's own)."""
    out = np.empty(x.shape)
    for i in range(x.shape[1]):
        v = x[0, i]
        root = np.sqrt(v)
        d1 = 0.5 / root
        d2 = -0.5 * d1 / v
        _chain(out, x, i, root, d1, d2, -1.5 * d2 / v)
    return out


@_kernel(f"{_PACKED}({_PACKED}, {_VALUES}, {_VALUES})")
def sine(x, s, c):
    """sin(x) from numpy's sin and cos of its values, ``s`` and ``c``."""
    out = np.empty(x.shape)
    for i in range(x.shape[1]):
        _chain(out, x, i, s[i], c[i], -s[i], -c[i])
    return out


@_kernel(f"{_PACKED}({_PACKED}, {_VALUES}, {_VALUES})")
def cosine(x, s, c):
    """cos(x) from numpy's sin and cos of its values, ``s`` and ``c``."""
    out = np.empty(x.shape)
    for i in range(x.shape[1]):
        _chain(out, x, i, c[i], -s[i], -c[i], s[i])
    return out


@_kernel(f"{_PACKED}({_PACKED}, {_VALUES}, {_VALUES})")
def arccos(x, u, angle):
    """arccos(x) from its clipped values ``u`` and numpy's arccos of them, ``angle``."""
    out = np.empty(x.shape)
    for i in range(x.shape[1]):
        v = u[i]
        w = 1.0 - v * v
        d1 = -1.0 / np.sqrt(w)
        d3 = d1 * (1.0 + 2.0 * v * v) / (w * w) if x.shape[0] > 3 else 0.0
        _chain(out, x, i, angle[i], d1, d1 * v / w, d3)
    return out


@_kernel(f"{_PACKED}({_PACKED}, {_PACKED}, {_VALUES})")
def arctan2(y, x, angle):
    """atan2(y, x) from numpy's arctan2 of their values, ``angle`` (``JetOps.atan2``); K the
    smaller of the two."""
    k, n = min(y.shape[0], x.shape[0]), y.shape[1]
    out = np.empty((k, n))
    for i in range(n):
        x0, x1, x2 = x[0, i], x[1, i], x[2, i]
        y0, y1, y2 = y[0, i], y[1, i], y[2, i]
        r = x0 * x0 + y0 * y0
        r1 = 2.0 * (x0 * x1 + y0 * y1)
        n0 = x0 * y1 - y0 * x1
        n1 = x0 * y2 - y0 * x2
        d1 = n0 / r
        d2 = (n1 - d1 * r1) / r
        out[0, i], out[1, i], out[2, i] = angle[i], d1, d2
        if k > 3:
            r2 = 2.0 * (x1 * x1 + x0 * x2 + y1 * y1 + y0 * y2)
            n2 = x1 * y2 + x0 * y[3, i] - y1 * x2 - y0 * x[3, i]
            out[3, i] = (n2 - 2.0 * d2 * r1 - d1 * r2) / r
    return out
