"""Forward dynamics of the planar boom-stick-bucket chain, compiled, for the plant's inner loop.

The simulation steps the chain every millisecond; one ``pinocchio.aba`` call from Python costs
about 1.2 us, as much as everything else in a step together, and cannot be called from compiled
code. So the plant's step computes the same forward dynamics in compiled code
(``kernel.forward_dynamics``, re-exported here), for this one topology: three revolute joints about z in the x-y plane, each body's frame at its joint, gravity
along -y. The numbers come from the Pinocchio model (``chain_parameters`` reads its joint
placements, masses, centres of mass and z inertias and refuses a model that is not this planar
chain), so the model stays the one source of the rigid-body data; the tests hold this against
``pinocchio.aba`` and ``pinocchio.rnea`` at random states.

With absolute body angles ``phi_i = q_0 + ... + q_i``, joint origins ``o_i`` and centres of mass
``g_i`` (world, m):

- mass matrix ``M_jk = sum_{i >= max(j, k)} m_i (g_i - o_j).(g_i - o_k) + I_i`` (each joint turns
  every body after it about its own origin);
- bias ``b = C(q, qd) qd + g(q)`` by the recursive Newton-Euler pass at zero joint acceleration
  (joint-origin accelerations outwards with gravity as a base acceleration, forces and moments
  about each joint inwards);
- ``qdd = M^{-1} (tau - b)``, the symmetric 3x3 solved by its cofactors.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from planning.errors import InvalidModel
# the dynamics, compiled with the plant's step (kernel.py says why there)
from planning.simulation.kernel import forward_dynamics  # noqa: F401

CHAIN_ROWS = 3
"""Bodies of the chain (boom, stick, bucket)."""


def chain_parameters(model: pin.Model) -> np.ndarray:
    """(4, 6) floats: rows 0-2 the bodies boom, stick, bucket, each (joint placement x, y in the
    parent frame (m), mass (kg), centre of mass x, y in the body frame (m), inertia about z at
    the centre of mass (kg m^2)); row 3 the gravity (m/s^2, along -y) then zeros.
    ``InvalidModel`` if ``model`` is not a planar chain of three z-revolute joints."""
    if model.nq != 3 or model.njoints != 4:
        raise InvalidModel(f"model '{model.name}' is not a three-joint chain", field="model")
    gravity = np.asarray(model.gravity.linear)
    if not (gravity[0] == 0.0 and gravity[2] == 0.0 and gravity[1] < 0.0):
        raise InvalidModel("the chain's gravity must point along -y", field="model.gravity")
    out = np.zeros((CHAIN_ROWS + 1, 6))
    for i in range(1, 4):
        if model.parents[i] != i - 1 or model.joints[i].shortname() != "JointModelRZ":
            raise InvalidModel(f"joint {i} of '{model.name}' is not a z-revolute joint on the "
                               "previous body", field="model")
        placement = model.jointPlacements[i]
        inertia = model.inertias[i]
        if not (np.array_equal(placement.rotation, np.eye(3))
                and placement.translation[2] == 0.0 and inertia.lever[2] == 0.0):
            raise InvalidModel(f"joint {i} of '{model.name}' is not in the x-y plane",
                               field="model")
        out[i - 1] = (placement.translation[0], placement.translation[1], inertia.mass,
                      inertia.lever[0], inertia.lever[1], inertia.inertia[2, 2])
    out[CHAIN_ROWS, 0] = -gravity[1]
    return out
