"""The per-cylinder digital PID of the paper's equation (22), with feedforward and anti-windup.

    C(z) = kp + ki Ts / (z - 1) + kd / (1 + N Ts / (z - 1))                          (22)

one controller per cylinder, acting on the rod displacement error ``e = x_desired - x`` (m); its
output is a rod velocity correction (m/s) added to the feedforward expressed as a rod velocity
(``reference.py``; for the valves the command of ``feedforward.py``), so ``kp`` is in 1/s, ``ki``
in 1/s^2, ``kd`` dimensionless and ``N`` in 1/s. As difference equations
at sample k (forward-Euler integrator and filter, as (22) is written):

    I_k = I_{k-1} + ki Ts e_{k-1}
    D_k = (1 - N Ts) D_{k-1} + kd (e_k - e_{k-1})
    c_k = kp e_k + I_k + D_k

Equation (22) is implemented as printed: its derivative term has DC gain 0, high-frequency gain
``kd`` and low-frequency slope ``kd / N`` (a derivative gain of kd / N s). MATLAB's discrete PID
block (the paper tuned its gains with Simulink Control Design) writes ``kd N / (1 + N Ts / (z-1))``
instead. With Table 1's small kd the reading hardly matters here: on the linearised loops of
``tuning.py`` the MATLAB form moves the worst-case closed-loop spectral radius by under 0.001 and
the peak sensitivity by under 5 % (Table 1) and 1 % (the tuned gains).
The filter pole ``1 - N Ts`` must lie inside the unit circle (``N Ts < 2``).

Anti-windup by conditional integration: the integrator does not take a step that would drive a
saturated valve further into saturation, and it is clamped to the rod speed limit.

The command is held (zero-order hold) for one sample ``Ts``; the plant integrates in between.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType

from planning.errors import InvalidProblem
from planning.machine.model import JOINTS
# the PID and the spool command the loop runs, compiled with it (kernel.py says why there)
from planning.simulation.kernel import pid_update, spool_command  # noqa: F401

DEFAULT_SAMPLE_TIME = 0.005
"""s: the paper's Ts."""


@dataclass(frozen=True)
class PidGains:
    """Gains of (22) per cylinder, each a 3-tuple ordered boom, stick, bucket: ``kp`` (1/s),
    ``ki`` (1/s^2), ``kd`` (-), ``n`` (the derivative filter coefficient N, 1/s)."""

    name: str
    kp: tuple[float, float, float]
    ki: tuple[float, float, float]
    kd: tuple[float, float, float]
    n: tuple[float, float, float]

    def __post_init__(self) -> None:
        for field_name in ("kp", "ki", "kd", "n"):
            values = tuple(float(v) for v in getattr(self, field_name))
            if len(values) != 3 or not all(math.isfinite(v) and v >= 0 for v in values):
                raise InvalidProblem(f"gains {self.name!r}: {field_name} must be three finite "
                                     f"non-negative numbers, got {values}",
                                     field=f"controller.{field_name}", value=list(values))
            object.__setattr__(self, field_name, values)


PAPER_TABLE1 = PidGains("paper_table1", kp=(4.4, 2.7, 2.2), ki=(159.7, 119.5, 106.8),
                        kd=(0.015, 0.009, 0.007), n=(337.0, 225.0, 291.0))
"""Table 1 of the paper (tuned there on a Simscape model with ideal actuators)."""

TUNED = PidGains("tuned", kp=(1.587, 2.516, 3.988), ki=(1.001, 12.611, 31.684),
                 kd=(0.015, 0.009, 0.007), n=(337.0, 225.0, 291.0))
"""Gains tuned on the Boreks 2201 plant by ``tuning.tune`` (MIGO-style: the largest integral gain
with a peak sensitivity Ms <= 2 on the linearised loops, holding and moving slowly, empty and
full bucket, across each joint's range; kd and N from Table 1). Worst-case margins over those
points (``python -m planning.simulation.tuning``):

    cylinder   kp     ki      Ms    gain margin  phase margin
    boom     1.587   1.001   1.96      2.04         67 deg
    stick    2.516  12.611   1.99      9.1          29 deg
    bucket   3.988  31.684   2.00      2.02         38 deg

Table 1 on the same loops: boom and stick unstable (closed-loop spectral radius 1.020 and
1.007, at the hold points where only friction and leakage damp the oil column), bucket stable
with Ms 23.5 (phase margin 2 deg). In simulation Table 1 holds a pose with a growing boom
oscillation until the port reliefs open; hence these are the default.

The valve feedforward (``feedforward.py``) is computed from the plan before the run, outside the
loop, and the correction reaches the valve through the same slope ``du/dv`` of the steady valve
inverse that ``tuning.linear_loop`` linearises, so the loops, their margins and these gains do
not depend on it (``--search`` after it returns the same gains). The feedforward took the
tracking goal instead: with feedback bounded by Ms <= 2 against a ~4 Hz, lightly damped boom oil
column (the boom's ki is 1/s^2), what the feedforward leaves is what remains."""

GAIN_SETS = MappingProxyType({PAPER_TABLE1.name: PAPER_TABLE1, TUNED.name: TUNED})
"""Named gain sets (read-only)."""

DEFAULT_GAINS = TUNED.name
"""The gains ``controller="pid"`` uses."""


LOAD_FILTER_TIME = 0.1
"""s: time constant of the first-order filter through which load compensation compares the
measured force with the planned one: slower than the boom's ~4 Hz oil column, whose swings would
otherwise reach the valve, and fast against a cut (1-3 s)."""


@dataclass(frozen=True)
class Controller:
    """What runs at each sample: ``kind`` "pid" (feedforward plus (22)) or "none" (feedforward
    only), the ``gains`` of a "pid", and the sample time ``sample_time`` (s).

    ``load_compensation`` (valves only): the valve inverse follows the measured load as well as
    the planned one. Each cylinder's chamber pressure sensors give its net force A_A p_A - A_B
    p_B; that force and the planned one, each through the same first-order filter
    (``LOAD_FILTER_TIME``), differ by what the plan did not know (a stronger soil, a heavier
    bucket, mass errors), and the slopes of the steady valve inverse through which the
    feedforward and the PID's correction reach the spool are taken at the planned force plus
    that difference (the open valve's squared speed is linear in the force): a load heavier than
    planned opens the valve further at once, instead of waiting for the integrator. Off by
    default (the recorded simulations and the tuned loops' margins are without it)."""

    kind: str
    gains: PidGains | None
    sample_time: float = DEFAULT_SAMPLE_TIME
    load_compensation: bool = False

    @property
    def load_filter_share(self) -> float:
        """The filter's step share per sample (0 without load compensation)."""
        return min(self.sample_time / LOAD_FILTER_TIME, 1.0) if self.load_compensation else 0.0

    def __post_init__(self) -> None:
        if self.kind not in ("pid", "none"):
            raise InvalidProblem(f"controller kind {self.kind!r} must be 'pid' or 'none'",
                                 field="controller", value=self.kind, limit=["pid", "none"])
        if not (math.isfinite(self.sample_time) and self.sample_time > 0):
            raise InvalidProblem(f"controller sample time {self.sample_time} s must be positive",
                                 field="controller.sample_time", value=self.sample_time)
        if self.kind == "pid":
            if self.gains is None:
                raise InvalidProblem("a 'pid' controller needs gains", field="controller.gains")
            for j, n in enumerate(self.gains.n):
                if not n * self.sample_time < 2.0:
                    raise InvalidProblem(
                        f"{JOINTS[j]} derivative filter N = {n} 1/s with Ts = "
                        f"{self.sample_time} s puts the filter pole 1 - N Ts = "
                        f"{1 - n * self.sample_time:.3f} outside the unit circle: "
                        f"N must be below {2 / self.sample_time:.1f} 1/s",
                        field=f"controller.{JOINTS[j]}.n", value=n,
                        limit=2 / self.sample_time)


def resolve_controller(controller, sample_time: float = DEFAULT_SAMPLE_TIME) -> Controller:
    """A ``Controller`` from: a ``Controller``; ``"none"``; ``"pid"`` (the default gains); the
    name of a gain set (``"paper_table1"``, ``"tuned"``); or ``PidGains``."""
    if isinstance(controller, Controller):
        return controller
    if isinstance(controller, PidGains):
        return Controller("pid", controller, sample_time)
    if controller == "none":
        return Controller("none", None, sample_time)
    if controller == "pid":
        return Controller("pid", GAIN_SETS[DEFAULT_GAINS], sample_time)
    if isinstance(controller, str) and controller in GAIN_SETS:
        return Controller("pid", GAIN_SETS[controller], sample_time)
    known = ["none", "pid", *GAIN_SETS]
    raise InvalidProblem(f"unknown controller {controller!r}; known: {known}, or PidGains",
                         field="controller", value=str(controller), limit=known)
