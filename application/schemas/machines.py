"""``GET /machines`` and ``GET /machines/{id}``: the machine model as data."""

from __future__ import annotations

from pydantic import Field

from application.schemas.common import Pair, Schema, per_joint


class MachineSummary(Schema):
    id: str = Field(description="Machine id, used as `machine` in other requests.")
    name: str = Field(description="Human-readable name.")
    estimated: bool = Field(description="True when the dimensions are estimates, not a data sheet.")


class CylinderSpec(Schema):
    min_length: float = Field(description="Fully retracted length pin to pin, m.")
    max_length: float = Field(description="Fully extended length pin to pin, m.")
    stroke: float = Field(description="max_length - min_length, m.")
    max_speed: float = Field(description="Rod speed limit, m/s.")
    max_acceleration: float = Field(description="Rod acceleration limit, m/s^2.")
    max_jerk: float = Field(description="Rod jerk limit, m/s^3 (the `jerk_limited` method's).")
    bore: float = Field(description="Piston diameter, m.")
    rod: float = Field(description="Rod diameter, m.")
    mass: float = Field(description="Cylinder mass, kg.")


class BodySpec(Schema):
    mass: float = Field(description="Link mass, kg.")
    com: Pair = Field(description="Centre of mass [x, y] in the body frame, m.")
    inertia: float = Field(description="Rotational inertia about the centre of mass, kg m^2.")


JointLimits = per_joint("JointLimits", Pair, "[min, max] joint angle, rad.",
                        "Joint ranges, rad: where each cylinder reaches its stroke ends.")
Cylinders = per_joint("Cylinders", CylinderSpec, "cylinder data (m, m/s, m/s^2, m/s^3, kg).",
                      "The three cylinders.")
Bodies = per_joint("Bodies", BodySpec, "rigid link (kg, m, kg m^2).", "The three links.")


class Pins(Schema):
    """Pins [x, y] (m) in the frame of the body that carries them (Fig. 3 of the paper)."""

    base: dict[str, Pair] = Field(description="World frame: O1, A1.")
    boom: dict[str, Pair] = Field(description="Boom frame (origin O1, x to O2): O1, A2, B1, O2.")
    stick: dict[str, Pair] = Field(description="Stick frame (origin O2, x to O3): O2, B2, C1, C3, "
                                               "O3.")
    bucket: dict[str, Pair] = Field(description="Bucket frame (origin O3, x to tip): O3, C4, tip.")


class LinkageSpec(Schema):
    rocker: float = Field(description="|C3 C2|, m.")
    link: float = Field(description="|C2 C4|, m.")
    assembly_sign: int = Field(description="+1 when C2 lies left of the ray C3->C4.")


class MachineDetail(Schema):
    id: str = Field(description="Machine id.")
    name: str = Field(description="Human-readable name.")
    estimated: bool = Field(description="True: the dimensions are estimates, not a data sheet.")
    pins: Pins = Field(description="Every pin of the paper's Fig. 3, m, in its body's frame.")
    linkage: LinkageSpec = Field(description="The bucket four-bar linkage.")
    joint_limits: JointLimits = Field(description="[min, max] joint angle, rad: where the "
                                               "cylinder reaches its stroke ends.")
    cylinders: Cylinders = Field(description="Strokes, limits and sizes of the cylinders.")
    masses: Bodies = Field(description="Rigid links (cylinders and linkage not lumped in).")
    segment_lengths: list[float] = Field(description="|O1O2|, |O2O3|, |O3 tip|, m.")
    o1_height: float = Field(description="Boom foot pin O1 above the ground, m.")
    paper_constants: dict[str, float] = Field(
        description="The paper's constants derived from the pins: lengths in m (O1A1, O1A2, "
                    "O2B1, ...), angles in rad (phi1..phi7, theta_b).")


class Outline(Schema):
    x: list[float] = Field(description="Outline x, world frame, m.")
    y: list[float] = Field(description="Outline y, world frame, m (the first point repeated "
                                       "last).")


class Workspace(Schema):
    """Where the tooth tip can be with the bucket held at one world angle."""

    machine: str = Field(description="Machine id.")
    bucket_angle: float = Field(description="psi = theta2 + theta3 + theta4, the bucket frame's "
                                            "world angle, rad.")
    outlines: list[Outline] = Field(
        description="Closed outlines of the reachable tip region with every joint in its range "
                    "(every cylinder within its stroke), m: usually one, two when two whole "
                    "turns of the bucket joint fit, none when the angle cannot be held.")
