"""A servo valve and a symmetric hydraulic cylinder driving a joint (the book's section 2.6),
in the standard linearized model:

    (volume / (4 bulk_modulus)) dp/dt = flow_gain x_v - (pressure_gain + leakage) p - area qd
    joint force  area p

p is the load pressure [Pa] (the difference across the piston), x_v the valve opening (the
input u, or its first-order response with ``valve_time_constant`` tau: tau dx_v/dt = u - x_v).
For a revolute joint this is a rotary actuator: ``area`` is its displacement per radian
[m^3/rad] and the joint receives a torque. Units: area [m^2], volume [m^3] (both chambers),
bulk_modulus [Pa], flow_gain [m^3/s per unit opening], pressure_gain and leakage [m^3/(s Pa)].

The fluid stores C p^2 / 2 with C = volume / (4 bulk_modulus); the valve delivers p flow_gain
x_v; (pressure_gain + leakage) p^2 is lost; area p qd goes into the arm.
"""

from __future__ import annotations

from dataclasses import dataclass

from robodyn.checks import check_scalar


@dataclass(frozen=True)
class Hydraulic:
    """A valve-controlled cylinder (see the module); ``opening_limit`` saturates |u|.

    Raises:
        InputError: area, volume, bulk_modulus, flow_gain not > 0; pressure_gain, leakage,
            valve_time_constant not >= 0; an opening_limit not > 0.
    """

    area: float
    volume: float
    bulk_modulus: float
    flow_gain: float
    pressure_gain: float = 0.0
    leakage: float = 0.0
    valve_time_constant: float = 0.0
    opening_limit: float | None = None

    def __post_init__(self) -> None:
        for name in ("area", "volume", "bulk_modulus", "flow_gain"):
            object.__setattr__(
                self, name, check_scalar(getattr(self, name), name, minimum=0.0, strict=True)
            )
        for name in ("pressure_gain", "leakage", "valve_time_constant"):
            object.__setattr__(self, name, check_scalar(getattr(self, name), name, minimum=0.0))
        if self.opening_limit is not None:
            limit = check_scalar(self.opening_limit, "opening_limit", minimum=0.0, strict=True)
            object.__setattr__(self, "opening_limit", limit)

    @property
    def capacitance(self) -> float:
        """C = volume / (4 bulk_modulus), [m^3/Pa]: the fluid's compliance."""
        return self.volume / (4.0 * self.bulk_modulus)

    @property
    def state_names(self) -> tuple[str, ...]:
        """("p",), and "valve" when the valve has a time constant."""
        return ("p", "valve") if self.valve_time_constant > 0 else ("p",)

    @property
    def input_name(self) -> str:
        return "u"

    @property
    def reflected_inertia(self) -> float:
        return 0.0

    @property
    def damping(self) -> float:
        return 0.0

    def opening(self, u: float, state: tuple[float, ...]) -> float:
        """The valve opening x_v: the (saturated) input, or the valve's state."""
        if self.valve_time_constant > 0:
            return state[1]
        limit = self.opening_limit
        return u if limit is None else min(max(u, -limit), limit)

    def torque(self, u: float, qd: float, state: tuple[float, ...]) -> float:
        """area p: the joint's force [N] (or torque [N m] for a rotary actuator)."""
        return self.area * state[0]

    def state_derivative(self, u: float, qd: float, state: tuple[float, ...]) -> tuple[float, ...]:
        """(dp/dt, and dx_v/dt with a valve time constant)."""
        p = state[0]
        flow = self.flow_gain * self.opening(u, state) - (self.pressure_gain + self.leakage) * p
        dp = (flow - self.area * qd) / self.capacitance
        if self.valve_time_constant == 0:
            return (dp,)
        limit = self.opening_limit
        target = u if limit is None else min(max(u, -limit), limit)
        return (dp, (target - state[1]) / self.valve_time_constant)

    def stored_energy(self, state: tuple[float, ...]) -> float:
        """C p^2 / 2 [J] in the compressed fluid."""
        return 0.5 * self.capacitance * state[0] ** 2

    def power_loss(self, u: float, qd: float, state: tuple[float, ...]) -> float:
        """(pressure_gain + leakage) p^2 [W]."""
        return (self.pressure_gain + self.leakage) * state[0] ** 2

    def input_power(self, u: float, qd: float, state: tuple[float, ...]) -> float:
        """p flow_gain x_v [W]: the hydraulic power the valve lets in."""
        return state[0] * self.flow_gain * self.opening(u, state)

    def natural_frequency(self, mass: float) -> float:
        """sqrt(4 bulk_modulus area^2 / (volume mass)) [rad/s]: the oil spring against a load
        of ``mass`` [kg] (or inertia [kg m^2])."""
        return float((self.area**2 / (self.capacitance * mass)) ** 0.5)
