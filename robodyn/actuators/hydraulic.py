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

import numpy as np

from robodyn.actuators.base import Actuator, Array, Inversion, check_derived, check_states
from robodyn.checks import check_scalar


@dataclass(frozen=True, repr=False)
class Hydraulic(Actuator):
    """A valve-controlled cylinder (see the module); ``opening_limit`` saturates |u|.

    Raises:
        InputError: area, volume, bulk_modulus, flow_gain not > 0; pressure_gain, leakage,
            valve_time_constant not >= 0; an opening_limit not > 0; a parameter that is a
            bool, a string, NaN or infinite; or parameters whose ratios (the capacitance
            volume / (4 bulk_modulus), 1 / capacitance, ...) underflow to 0 or overflow.
    """

    area: float  #: piston area [m^2] (a rotary actuator: displacement [m^3/rad]), > 0
    volume: float  #: oil volume of both chambers [m^3], > 0
    bulk_modulus: float  #: the oil's stiffness [Pa], > 0
    flow_gain: float  #: flow per unit valve opening [m^3/s], > 0
    pressure_gain: float = 0.0  #: the valve's flow-pressure coefficient [m^3/(s Pa)], >= 0
    leakage: float = 0.0  #: leakage across the piston [m^3/(s Pa)], >= 0
    valve_time_constant: float = 0.0  #: the valve's first-order lag [s], >= 0 (0: none)
    opening_limit: float | None = None  #: |u| saturates here; None: no limit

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
        C, tau = self.volume / (4.0 * self.bulk_modulus), self.valve_time_constant
        ratios = {
            "volume / (4 bulk_modulus)": (C, True),
            "area / capacitance": (self.area / C if C > 0 else np.inf, True),
            "flow_gain / capacitance": (self.flow_gain / C if C > 0 else np.inf, True),
            "1 / valve_time_constant": (1.0 / tau if tau > 0 else 0.0, tau > 0),
        }
        check_derived(self, ratios)

    @property
    def capacitance(self) -> float:
        """C = volume / (4 bulk_modulus), [m^3/Pa]: the fluid's compliance."""
        return self.volume / (4.0 * self.bulk_modulus)

    @property
    def state_names(self) -> tuple[str, ...]:  # type: ignore[override]
        """("p",), and "valve" when the valve has a time constant."""
        return ("p", "valve") if self.valve_time_constant > 0 else ("p",)

    @property
    def state_units(self) -> tuple[str, ...]:
        return ("Pa", "1") if self.valve_time_constant > 0 else ("Pa",)

    @property
    def input_name(self) -> str:  # type: ignore[override]
        return "u"

    @property
    def energy_weights(self) -> tuple[float, ...]:  # type: ignore[override]
        """(C,), and 0 for the valve: the fluid stores C p^2 / 2."""
        return (self.capacitance, 0.0) if self.valve_time_constant > 0 else (self.capacitance,)

    @property
    def is_linear(self) -> bool:
        """True without an opening limit."""
        return self.opening_limit is None

    def _saturated(self, u: float) -> float:
        limit = self.opening_limit
        return u if limit is None else min(max(u, -limit), limit)

    def opening(self, u: float, z: Array) -> float:
        """The valve opening x_v: the (saturated) input u, or the valve's state in z (k,).

        Raises:
            InputError: u not a finite number, z not finite of shape (k,).
        """
        return self._opening(check_scalar(u, "u"), check_states(self, z))

    def _opening(self, u: float, z: Array) -> float:
        return float(z[1]) if self.valve_time_constant > 0 else self._saturated(u)

    def torque(self, qd: float, z: Array, u: float) -> float:
        """area p: the joint's force [N] (or torque [N m] for a rotary actuator)."""
        return self.area * float(z[0])

    def derivative(self, qd: float, z: Array, u: float) -> Array:
        """(dp/dt, and dx_v/dt with a valve time constant), shape (1,) or (2,)."""
        p = float(z[0])
        flow = self.flow_gain * self._opening(u, z) - (self.pressure_gain + self.leakage) * p
        dp = (flow - self.area * qd) / self.capacitance
        if self.valve_time_constant == 0:
            return np.array([dp])
        return np.array([dp, (self._saturated(u) - float(z[1])) / self.valve_time_constant])

    def stored_energy(self, z: Array) -> float:
        """C p^2 / 2 [J] in the compressed fluid."""
        return 0.5 * self.capacitance * float(z[0]) ** 2

    def power_loss(self, qd: float, z: Array, u: float) -> float:
        """(pressure_gain + leakage) p^2 [W]."""
        return (self.pressure_gain + self.leakage) * float(z[0]) ** 2

    def input_power(self, qd: float, z: Array, u: float) -> float:
        """p flow_gain x_v [W]: the hydraulic power the valve lets in."""
        return float(z[0]) * self.flow_gain * self._opening(u, z)

    def inversion(self) -> Inversion | None:
        """None: a valve commands a flow, not a force (command it with a controller of yours)."""
        return None

    def holding(self, tau: float) -> tuple[Array, float]:
        """(z, u) holding tau at rest: p = tau / area with the valve opened just enough to
        make up the leakage, p (pressure_gain + leakage) / flow_gain."""
        tau = check_scalar(tau, "tau")
        p = tau / self.area
        opening = p * (self.pressure_gain + self.leakage) / self.flow_gain
        z = [p, opening] if self.valve_time_constant > 0 else [p]
        return np.array(z), opening

    def natural_frequency(self, mass: float) -> float:
        """sqrt(4 bulk_modulus area^2 / (volume mass)) [rad/s]: the oil spring against a load
        of ``mass`` [kg] (or inertia [kg m^2])."""
        mass = check_scalar(mass, "mass", minimum=0.0, strict=True)
        return float((self.area**2 / (self.capacitance * mass)) ** 0.5)

    def __repr__(self) -> str:
        fields = ", ".join(
            f"{k}={getattr(self, k):g}"
            for k in ("area", "volume", "bulk_modulus", "flow_gain")
            + ("pressure_gain", "leakage", "valve_time_constant")
            if k in ("area", "volume", "bulk_modulus", "flow_gain") or getattr(self, k)
        )
        return f"Hydraulic({fields})"
