"""Joint angles -> cylinder lengths: equations (1)-(17) of the paper, with signed angles.

Notation follows the paper's Fig. 3. Lengths such as ``O1A1`` are distances between pins (m); an
angle written ``XYZ`` is at vertex Y. Every angle the paper adds or subtracts is *signed* here: it is
the counter-clockwise rotation (rad) carrying one ray onto another, stated for each below. Angles
that enter the law of cosines only through ``cos`` need no sign; angles that are summed carry the
orientation of their triangle, and every orientation is read off a signed angle at a vertex whose
rays are known from the joint angle (O1, O2 or O3).

Why signed: the paper's (8)-(11) pick the sign by hand, branching at the bucket angle ``theta_b``
where C4 crosses the line C3 O3; here that branch is the sign of the signed angle (6), which
flips exactly at ``theta_b``. Its (16) assumes the rays C1, O2, O3, C2 lie around C4 in the order of
its figure. On other pin sets they do not (the estimated Boreks 2201 is one), and the printed sum
of magnitudes is then wrong; the sum of signed angles holds for any assembly.

Angles that the paper takes by arccos from three sides, (6), (13), (14) and (15), are computed as
signed angles from two sides and the signed angle between them (atan2): the same magnitude, but
well conditioned where a triangle flattens. Only (7), the rocker-link triangle, stays an arccos:
the loader refuses a linkage that folds flat.

All functions accept numpy arrays (elementwise) or CasADi expressions: one implementation serves
evaluation, automatic differentiation and the optimisers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from planning.kinematics.backend import ops_for


def _direction(v) -> float:
    return math.atan2(v[1], v[0])


def _distance(p, q) -> float:
    return math.hypot(p[0] - q[0], p[1] - q[1])


def _wrap(angle: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    wrapped = math.remainder(angle, 2 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


@dataclass(frozen=True)
class LinkageConstants:
    """The paper's constant lengths (m) and angles (rad), derived from the pins.

    Directions are counter-clockwise from the x axis of the named body frame:

    - ``phi1`` direction of O1->A2 in the boom frame; ``phi2`` direction of O1->A1 in the world.
      Then (2) ``A1O1A2 = phi2 - phi1 - theta2`` is the rotation from ray O1A2 to ray O1A1.
    - ``phi3`` direction of O2->B1 in the boom frame; ``phi4 = pi -`` direction of O2->B2 in the
      stick frame. Then (4) ``B1O2B2 = theta3 - phi3 - phi4 + pi`` is the rotation from ray O2B1 to
      ray O2B2.
    - ``phi5 = pi -`` direction of O3->C1, ``phi7 = pi -`` direction of O3->C3 (stick frame);
      ``phi6`` direction of O3->C4 in the bucket frame; ``dir_O3O2`` direction of O3->O2 (stick);
      ``kappa`` rotation at O2 from ray O2O3 to ray O2C1.
      Then (10) ``C3O3C4 = pi - theta4 - phi6 - phi7`` is the rotation from ray O3C4 to ray O3C3;
      (8) is the same angle with the opposite sense.
    - ``theta_b = -(phi6 + phi7)`` wrapped: the bucket angle at which C4 lies on the line C3 O3
      (beyond O3), where (8)/(9) hand over to (10)/(11).
    - ``sigma``: the four-bar's assembly, +1 when C2 lies left of the ray C3->C4.
    """

    O1A1: float
    O1A2: float
    phi1: float
    phi2: float
    O2B1: float
    O2B2: float
    phi3: float
    phi4: float
    O3C3: float
    O3C4: float
    O3C1: float
    O2O3: float
    C1O2: float
    C2C3: float
    C2C4: float
    phi5: float
    phi6: float
    phi7: float
    dir_O3O2: float
    kappa: float
    theta_b: float
    sigma: int


def derive_constants(pins, rocker: float, link: float, assembly_sign: int) -> LinkageConstants:
    """The paper's constants from the pins (``pins[body][pin] = (x, y)`` in the body's frame)."""
    base, boom, stick, bucket = pins["base"], pins["boom"], pins["stick"], pins["bucket"]
    o1, a1 = base["O1"], base["A1"]
    o2, b1, a2 = boom["O2"], boom["B1"], boom["A2"]
    b2, c1, c3, o3 = stick["B2"], stick["C1"], stick["C3"], stick["O3"]
    c4 = bucket["C4"]
    rel = lambda p, q: (p[0] - q[0], p[1] - q[1])  # noqa: E731
    phi6 = _direction(c4)
    phi7 = math.pi - _direction(rel(c3, o3))
    return LinkageConstants(
        O1A1=_distance(a1, o1), O1A2=math.hypot(*a2),
        phi1=_direction(a2), phi2=_direction(rel(a1, o1)),
        O2B1=_distance(b1, o2), O2B2=math.hypot(*b2),
        phi3=_direction(rel(b1, o2)), phi4=math.pi - _direction(b2),
        O3C3=_distance(c3, o3), O3C4=math.hypot(*c4), O3C1=_distance(c1, o3),
        O2O3=math.hypot(*o3), C1O2=math.hypot(*c1),
        C2C3=rocker, C2C4=link,
        phi5=math.pi - _direction(rel(c1, o3)), phi6=phi6, phi7=phi7,
        dir_O3O2=_direction((-o3[0], -o3[1])),
        kappa=_wrap(_direction(c1) - _direction(o3)),
        theta_b=_wrap(-(phi6 + phi7)),
        sigma=1 if assembly_sign >= 0 else -1,
    )


def _law_of_cosines(ops, a, b, angle):
    """Side opposite ``angle`` in a triangle with sides a, b around it."""
    return ops.sqrt(a * a + b * b - 2.0 * a * b * ops.cos(angle))


def _angle_from_sides(ops, adjacent1, adjacent2, opposite):
    """Unsigned angle (rad, [0, pi]) between sides adjacent1 and adjacent2."""
    return ops.arccos((adjacent1 * adjacent1 + adjacent2 * adjacent2 - opposite * opposite)
                      / (2.0 * adjacent1 * adjacent2))


def _turn_at_far_vertex(ops, pq, pr, turn_at_p):
    """Signed angle at R of triangle P, Q, R from two sides and the signed angle between them.

    Given |PQ| = ``pq``, |PR| = ``pr`` and ``turn_at_p`` = rotation from ray PR to ray PQ, returns
    the rotation from ray RP to ray RQ. Its magnitude is the paper's arccos of three sides; unlike
    arccos it keeps its sign and stays well conditioned when the triangle flattens, which happens
    inside the bucket range (C3, O3, C4 in line at theta_b; O2, O3, C4 in line near -103 deg).
    """
    return ops.atan2(-pq * ops.sin(turn_at_p), pr - pq * ops.cos(turn_at_p))


def _rocker_turns(ops, k: LinkageConstants, theta4):
    """(10) rot(O3C4 -> O3C3) and (9)/(11) rot(C3O3 -> C3C2), the rocker's angle on the stick."""
    c3o3c4 = math.pi - theta4 - k.phi6 - k.phi7      # (10): rot(O3C4 -> O3C3); (8) is its negative
    c3c4 = _law_of_cosines(ops, k.O3C3, k.O3C4, c3o3c4)                      # (5)
    # (6) rot(C3O3 -> C3C4). Its sign is the paper's branch: >= 0 for theta4 >= theta_b, where
    # (10)/(11) apply, < 0 below, where (8)/(9) apply.
    o3c3c4 = _turn_at_far_vertex(ops, k.O3C4, k.O3C3, -c3o3c4)
    # (7) rot(C3C4 -> C3C2): the four-bar never folds flat (checked on load), so arccos is safe and
    # the assembly fixes the sense.
    c2c3c4 = k.sigma * _angle_from_sides(ops, c3c4, k.C2C3, k.C2C4)
    return c3o3c4, o3c3c4 + c2c3c4                   # (9)/(11): rot(C3O3 -> C3C2)


def rocker_angle(k: LinkageConstants, theta4):
    """rot(C3O3 -> C3C2), rad: where the rocker points, turned from the ray C3->O3 on the stick,
    for the bucket angle theta4 (rad); equations (5)-(11), signed."""
    return _rocker_turns(ops_for(theta4), k, theta4)[1]


def boom_cylinder_length(k: LinkageConstants, theta2):
    """A1A2 (m) from the boom angle theta2 (rad): equations (1)-(2)."""
    ops = ops_for(theta2)
    a1o1a2 = k.phi2 - k.phi1 - theta2                                        # (2)
    return _law_of_cosines(ops, k.O1A1, k.O1A2, a1o1a2)                      # (1)


def stick_cylinder_length(k: LinkageConstants, theta3):
    """B1B2 (m) from the stick angle theta3 (rad): equations (3)-(4)."""
    ops = ops_for(theta3)
    b1o2b2 = theta3 - k.phi3 - k.phi4 + math.pi                              # (4)
    return _law_of_cosines(ops, k.O2B1, k.O2B2, b1o2b2)                      # (3)


def bucket_cylinder_length(k: LinkageConstants, theta4):
    """C1C2 (m) from the bucket angle theta4 (rad): equations (5)-(17), signed.

    ``rot(XA -> XB)`` below is the counter-clockwise rotation at vertex X from ray XA to ray XB.
    """
    ops = ops_for(theta4)
    c3o3c4, c2c3o3 = _rocker_turns(ops, k, theta4)
    c2o3 = _law_of_cosines(ops, k.O3C3, k.C2C3, c2c3o3)                      # (12)
    # (13) rot(C4C2 -> C4O3), solved at O3 where rot(O3C4 -> O3C2) is known:
    # rot(O3C4 -> O3C3) + rot(O3C3 -> O3C2).
    o3c4_to_o3c2 = c3o3c4 + _turn_at_far_vertex(ops, k.C2C3, k.O3C3, c2c3o3)
    c2c4o3 = -_turn_at_far_vertex(ops, c2o3, k.O3C4, o3c4_to_o3c2)

    # O2C4 and C1C4, which (14), (15) and (17) need and the paper never derives: triangles at O3.
    o2o3c4 = theta4 + k.phi6 - k.dir_O3O2            # rot(O3O2 -> O3C4)
    o2c4 = _law_of_cosines(ops, k.O2O3, k.O3C4, o2o3c4)
    c1o3c4 = theta4 + k.phi6 - (math.pi - k.phi5)    # rot(O3C1 -> O3C4)
    c1c4 = _law_of_cosines(ops, k.O3C1, k.O3C4, c1o3c4)

    o2c4o3 = _turn_at_far_vertex(ops, k.O2O3, k.O3C4, -o2o3c4)  # (14) rot(C4O3 -> C4O2)
    # (15) rot(C4O2 -> C4C1), solved at O2 where rot(O2C4 -> O2C1) is known:
    # rot(O2O3 -> O2C1) - rot(O2O3 -> O2C4).
    o2c4_to_o2c1 = k.kappa - _turn_at_far_vertex(ops, k.O3C4, k.O2O3, o2o3c4)
    c1c4o2 = _turn_at_far_vertex(ops, k.C1O2, o2c4, o2c4_to_o2c1)

    # (16), signed: rot(C4C2 -> C4C1) = rot(C4C2 -> C4O3) + rot(C4O3 -> C4O2) + rot(C4O2 -> C4C1).
    # The paper's 2 pi - (15) - (13) - (14) is the case where all three turn the same way.
    c1c4c2 = c2c4o3 + o2c4o3 + c1c4o2
    return _law_of_cosines(ops, c1c4, k.C2C4, c1c4c2)                        # (17)


def cylinder_lengths(k: LinkageConstants, theta2, theta3, theta4):
    """(A1A2, B1B2, C1C2) in m for joint angles in rad (arrays broadcast elementwise)."""
    return (boom_cylinder_length(k, theta2), stick_cylinder_length(k, theta3),
            bucket_cylinder_length(k, theta4))


LENGTH_FUNCTIONS = (boom_cylinder_length, stick_cylinder_length, bucket_cylinder_length)
"""Length of cylinder j as a function of joint j, in the order boom, stick, bucket."""
