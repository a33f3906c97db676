"""Physical parameters of the planar AUVMS (defaults and their sources: docs/parameters.md).

Every field is an FMU parameter of the plant under the same name. Quantities that follow from
the geometry by a formula (link inertia, link added mass) are computed here, not stored, so
that changing a radius or a length keeps the model self-consistent.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace


class ParameterError(ValueError):
    """A parameter value that makes the model meaningless; names the parameter and the value."""

    def __init__(self, name: str, value, requirement: str):
        self.name, self.value, self.requirement = name, value, requirement
        super().__init__(f"parameter {name} = {value!r} is invalid: it must be {requirement}")


# Requirements a parameter value must meet.
POSITIVE = "positive"
NONNEGATIVE = "nonnegative"
FINITE = "finite"
REQUIREMENT_TEXT = {POSITIVE: "a finite number > 0", NONNEGATIVE: "a finite number >= 0",
                    FINITE: "a finite number"}
PASSIVE_SIGNS = "<= 0 (SNAME sign convention: added mass and damping are negative)"
# fmi2Integer's range (a 32-bit int): what an Integer parameter can hold in an FMU.
INT32_RANGE = (-2**31, 2**31 - 1)
NO_YAW_LEVER = "> 0 when thruster_x = 0 (without a lever the thrusters cannot turn the vehicle)"


def param_field(default: float, unit: str, description: str, requirement: str = FINITE,
                limits: tuple[int, int] | None = None):
    """A dataclass field carrying what the FMU declares: unit, description, requirement and,
    for an Integer, its range (minimum, maximum), which the FMU declares and enforces."""
    metadata = {"unit": unit, "description": description, "requirement": requirement}
    if limits is not None:
        metadata["limits"] = limits
    return field(default=default, metadata=metadata)


@dataclass(frozen=True)
class PlantParameters:
    """Vehicle, links, actuators, sensors and integration settings; SI units."""

    rho: float = param_field(1025.0, "kg/m3", "water density", POSITIVE)
    # Vehicle: 1.0 x 0.5 x 0.3 m prism, neutrally buoyant; rigid body with CG = CB = CO.
    m_v: float = param_field(153.75, "kg", "vehicle rigid-body mass", POSITIVE)
    Iz_v: float = param_field(16.02, "kg.m2", "vehicle rigid-body yaw inertia", POSITIVE)
    # Fossen's hydrodynamic derivatives (SNAME notation), all <= 0.
    X_udot: float = param_field(-45.6, "kg", "surge added-mass derivative")
    Y_vdot: float = param_field(-98.0, "kg", "sway added-mass derivative")
    N_rdot: float = param_field(-8.17, "kg.m2", "yaw added-inertia derivative")
    X_u: float = param_field(-9.97, "kg/s", "linear surge damping derivative")
    Y_v: float = param_field(-12.59, "kg/s", "linear sway damping derivative")
    N_r: float = param_field(-4.84, "kg.m2/s", "linear yaw damping derivative")
    X_uu: float = param_field(-69.2, "kg/m", "quadratic surge damping derivative")
    Y_vv: float = param_field(-169.1, "kg/m", "quadratic sway damping derivative")
    N_rr: float = param_field(-5.29, "kg.m2", "quadratic yaw damping derivative")
    # Manipulator: two uniform solid cylinders on vertical joint axes.
    base_x: float = param_field(0.5, "m", "arm base, body x coordinate")
    base_y: float = param_field(0.0, "m", "arm base, body y coordinate")
    l1: float = param_field(0.5, "m", "length of link 1", POSITIVE)
    l2: float = param_field(0.4, "m", "length of link 2", POSITIVE)
    r1: float = param_field(0.05, "m", "radius of link 1", POSITIVE)
    r2: float = param_field(0.04, "m", "radius of link 2", POSITIVE)
    m1: float = param_field(4.025, "kg", "mass of link 1", POSITIVE)
    m2: float = param_field(2.061, "kg", "mass of link 2", POSITIVE)
    Ca1: float = param_field(1.0, "1", "transverse added-mass coefficient of link 1", NONNEGATIVE)
    Ca2: float = param_field(1.0, "1", "transverse added-mass coefficient of link 2", NONNEGATIVE)
    Cd1: float = param_field(1.0, "1", "cross-flow drag coefficient of link 1", NONNEGATIVE)
    Cd2: float = param_field(1.0, "1", "cross-flow drag coefficient of link 2", NONNEGATIVE)
    # Thrusters (docs/interfaces.md): T1, T2 at (0, +-thruster_y) along x_b; T3, T4 at
    # (+-thruster_x, 0) along y_b.
    thruster_x: float = param_field(0.35, "m", "longitudinal offset of the lateral thrusters T3, T4",
                               NONNEGATIVE)
    thruster_y: float = param_field(0.2, "m", "lateral offset of the surge thrusters T1, T2", NONNEGATIVE)
    # Actuators and sensors.
    T_thruster: float = param_field(0.1, "s", "thruster first-order time constant", NONNEGATIVE)
    thrust_max: float = param_field(50.0, "N", "thruster force limit (each, +-)", POSITIVE)
    T_motor: float = param_field(0.05, "s", "joint motor first-order time constant", NONNEGATIVE)
    torque_max: float = param_field(10.0, "N.m", "joint torque limit (each, +-)", POSITIVE)
    T_sensor: float = param_field(0.01, "s", "sensor first-order time constant", NONNEGATIVE)
    sensor_period: float = param_field(0.01, "s", "sensor sample period; noise drawn once per sample",
                                  POSITIVE)
    # Integration.
    h_max: float = param_field(0.005, "s", "longest internal RK4 sub-step", POSITIVE)
    max_turn_per_substep: float = param_field(0.02, "rad", "longest rotation of any body in one sub-step",
                                         POSITIVE)
    max_substeps_per_step: int = param_field(
        10000, "", "most RK4 sub-steps in one communication step: a step that needs more fails "
        "before integrating (the bound on the work of one step)", limits=(1, INT32_RANGE[1]))

    # -- derived geometry (formulas of docs/parameters.md) -------------------------------------
    @property
    def link_inertias(self) -> tuple[float, float]:
        """Rigid yaw inertia of each link about its centre of mass, m (3 r^2 + l^2) / 12."""
        return (self.m1 * (3 * self.r1**2 + self.l1**2) / 12,
                self.m2 * (3 * self.r2**2 + self.l2**2) / 12)

    @property
    def link_added_masses(self) -> tuple[float, float]:
        """Transverse added mass of each link, Ca rho pi r^2 l (axial added mass is zero)."""
        return (self.Ca1 * self.rho * math.pi * self.r1**2 * self.l1,
                self.Ca2 * self.rho * math.pi * self.r2**2 * self.l2)

    @property
    def link_added_inertias(self) -> tuple[float, float]:
        """Added yaw inertia of each link about its centre, Ca rho pi r^2 l^3 / 12 (strip theory)."""
        return (self.Ca1 * self.rho * math.pi * self.r1**2 * self.l1**3 / 12,
                self.Ca2 * self.rho * math.pi * self.r2**2 * self.l2**3 / 12)

    def scaled(self, factor: float) -> "PlantParameters":
        """The same vehicle with every mass, inertia, added mass and damping coefficient times
        `factor`: the nominal model of a controller whose model is `factor` of the truth."""
        # rho enters only the links' added mass and drag (m1, m2 are parameters of their own),
        # so scaling it scales exactly those.
        names = ("rho", "m_v", "Iz_v", "X_udot", "Y_vdot", "N_rdot", "X_u", "Y_v", "N_r",
                 "X_uu", "Y_vv", "N_rr", "m1", "m2")
        changes = {name: getattr(self, name) * factor for name in names}
        return replace(self, **changes)


def check_value(name: str, value: float, requirement: str) -> None:
    """Raise ParameterError unless `value` meets `requirement` (POSITIVE, NONNEGATIVE, FINITE)."""
    ok = isinstance(value, (int, float)) and math.isfinite(value)
    if ok and requirement == POSITIVE:
        ok = value > 0
    elif ok and requirement == NONNEGATIVE:
        ok = value >= 0
    if not ok:
        raise ParameterError(name, value, REQUIREMENT_TEXT[requirement])


def validate_fields(settings):
    """Check every Real field of a param_field dataclass against its requirement; returns
    `settings` (Boolean and Integer fields are taken as they are)."""
    for f in fields(settings):
        if f.type in ("float", float):
            check_value(f.name, getattr(settings, f.name), f.metadata["requirement"])
    return settings


def validate_parameters(params: PlantParameters) -> PlantParameters:
    """Check every parameter against its requirement; the hydrodynamic derivatives must also
    have the signs of a passive vehicle (added mass and damping coefficients <= 0), and the
    thrusters a lever for yaw (thruster_x or thruster_y > 0: else B has rank 2)."""
    validate_fields(params)
    for name in ("X_udot", "Y_vdot", "N_rdot", "X_u", "Y_v", "N_r", "X_uu", "Y_vv", "N_rr"):
        if getattr(params, name) > 0:
            raise ParameterError(name, getattr(params, name), PASSIVE_SIGNS)
    if params.thruster_x == 0 and params.thruster_y == 0:
        raise ParameterError("thruster_y", params.thruster_y, NO_YAW_LEVER)
    return params
