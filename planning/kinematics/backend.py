"""The few elementary functions the linkage math needs, for numpy arrays or CasADi expressions.

The linkage equations are written once against this interface, so the same code runs vectorised on
numpy arrays (any shape, elementwise) and builds CasADi graphs for automatic differentiation and
the optimisers; on ``Jet`` values (``jet.py``) it yields exact first and second derivatives.
``ops_for(x)`` picks the backend from the argument's type; casadi is imported only
when a CasADi object is passed.
"""

from __future__ import annotations

import numpy as np


class NumpyOps:
    """Elementwise numpy functions."""

    sqrt = staticmethod(np.sqrt)
    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    atan2 = staticmethod(np.arctan2)

    @staticmethod
    def arccos(x):
        # Rounding can push a valid cosine a few ulps past +-1; the model's closure is checked
        # elsewhere, so clipping here only absorbs round-off.
        return np.arccos(np.clip(x, -1.0, 1.0))


class CasadiOps:
    """The same functions on CasADi SX/MX/DM."""

    def __init__(self) -> None:
        import casadi

        self._ca = casadi
        self.sqrt = casadi.sqrt
        self.sin = casadi.sin
        self.cos = casadi.cos
        self.atan2 = casadi.atan2

    def arccos(self, x):
        ca = self._ca
        return ca.acos(ca.fmin(ca.fmax(x, -1.0), 1.0))


_NUMPY = NumpyOps()
_CASADI: CasadiOps | None = None


def ops_for(*values):
    """The backend for the arguments: a tape's if any is traced (``jet_tape.py``), jets if any
    is a ``Jet``, CasADi if any is a CasADi type, numpy otherwise."""
    global _CASADI
    from planning.kinematics.jet import Jet, JetOps
    from planning.kinematics.jet_tape import Traced, TracedOps

    if any(isinstance(x, Traced) for x in values):
        return TracedOps
    if any(isinstance(x, Jet) for x in values):
        return JetOps
    if any(type(x).__module__.startswith("casadi") for x in values):
        if _CASADI is None:
            _CASADI = CasadiOps()
        return _CASADI
    return _NUMPY
