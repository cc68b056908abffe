"""An armature-controlled DC motor driving a joint through a gear (the book's section 2.6).

    L di/dt + R i + Kb gear qd = v         (the armature circuit; back-EMF Kb times rotor speed)
    rotor speed gear * qd, rotor inertia Jm, rotor viscous friction Bm
    joint torque  gear Km i - gear^2 Bm qd, reflected inertia gear^2 Jm on the joint

With L = 0 the current follows the voltage, i = (v - Kb gear qd) / R, and the joint sees
tau = (gear Km / R) v - gear^2 (Km Kb / R + Bm) qd: the Lagrange-Euler form survives with the
voltage as input and the back-EMF as damping. SI units throughout: Km [N m/A], Kb [V s/rad],
R [ohm], L [H], Jm [kg m^2], Bm [N m s/rad], gear [1] (rotor turns per joint turn, or per meter
for a prismatic joint driven by a screw).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robodyn.actuators.base import Actuator, Array, Inversion, check_derived
from robodyn.checks import check_scalar, refused


@dataclass(frozen=True, repr=False)
class DCMotor(Actuator):
    """A DC motor (see the module). ``voltage_limit`` [V] saturates the applied voltage,
    ``current_limit`` [A] the current (for L = 0 the current drawn; for L > 0 the driver stops
    the current growing past it); None: no limit.

    Raises:
        InputError: Km, R not > 0; Kb, L, Jm, Bm not >= 0; gear zero or not finite; a limit
            not > 0; a parameter that is a bool, a string, NaN or infinite; or parameters
            whose products (gear Km, gear^2 Jm, the back-EMF damping, L / R, ...) underflow
            to 0 or overflow.
    """

    Km: float  #: torque constant [N m/A], > 0
    Kb: float  #: back-EMF constant [V s/rad], >= 0
    R: float  #: armature resistance [ohm], > 0
    L: float = 0.0  #: armature inductance [H], >= 0 (0: the current follows the voltage)
    Jm: float = 0.0  #: rotor inertia [kg m^2], >= 0
    Bm: float = 0.0  #: rotor viscous friction [N m s/rad], >= 0
    gear: float = 1.0  #: rotor turns per joint turn (or per meter), non-zero
    voltage_limit: float | None = None  #: |v| saturates here [V]; None: no limit
    current_limit: float | None = None  #: |i| stops growing here [A]; None: no limit

    def __post_init__(self) -> None:
        checked = {
            "Km": check_scalar(self.Km, "Km", minimum=0.0, strict=True),
            "Kb": check_scalar(self.Kb, "Kb", minimum=0.0),
            "R": check_scalar(self.R, "R", minimum=0.0, strict=True),
            "L": check_scalar(self.L, "L", minimum=0.0),
            "Jm": check_scalar(self.Jm, "Jm", minimum=0.0),
            "Bm": check_scalar(self.Bm, "Bm", minimum=0.0),
            "gear": check_scalar(self.gear, "gear"),
        }
        if checked["gear"] == 0.0:
            raise refused(
                "gear",
                "non-zero finite number",
                "0",
                "gear must be a non-zero ratio (rotor turns per joint turn), got 0",
            )
        for name in ("voltage_limit", "current_limit"):
            value = getattr(self, name)
            if value is not None:
                checked[name] = check_scalar(value, name, minimum=0.0, strict=True)
        for name, value in checked.items():
            object.__setattr__(self, name, value)
        self._check_products()

    def _check_products(self) -> None:
        """Refuse parameters whose products the model divides by or adds up underflow to 0 or
        overflow: the model would hand out inf or NaN later."""
        g, Km, R, L = self.gear, self.Km, self.R, self.L
        products = {
            "gear * Km": (abs(g) * Km, True),
            "R / (gear Km)": (R / (abs(g) * Km) if abs(g) * Km > 0 else math.inf, True),
            "gear Km / R": (abs(g) * Km / R, True),
            "gear^2 Jm": (g * g * self.Jm, self.Jm > 0),
            "gear^2 Bm": (g * g * self.Bm, self.Bm > 0),
            "gear^2 Km Kb / R": (g * g * Km * self.Kb / R, self.Kb > 0),
            "Kb gear": (self.Kb * abs(g), self.Kb > 0),
            "L / R": (L / R, L > 0),
            "R / L": (R / L if L > 0 else 0.0, L > 0),
        }
        check_derived(self, products)

    # --- what the plant asks (the Actuator protocol) ------------------------------------------

    @property
    def state_names(self) -> tuple[str, ...]:  # type: ignore[override]
        """("i",) when the motor has inductance (its current is a state), else ()."""
        return ("i",) if self.L > 0 else ()

    @property
    def state_units(self) -> tuple[str, ...]:
        return ("A",) if self.L > 0 else ()

    @property
    def input_name(self) -> str:  # type: ignore[override]
        return "v"

    @property
    def reflected_inertia(self) -> float:  # type: ignore[override]
        """gear^2 Jm, [kg m^2]: the rotor's inertia as the joint feels it."""
        return self.gear**2 * self.Jm

    @property
    def damping(self) -> float:  # type: ignore[override]
        """The joint's viscous friction the motor adds: gear^2 Bm, plus the back-EMF damping
        gear^2 Km Kb / R when L = 0, [N m s/rad]."""
        back_emf = self.gear**2 * self.Km * self.Kb / self.R if self.L == 0 else 0.0
        return self.gear**2 * self.Bm + back_emf

    @property
    def energy_weights(self) -> tuple[float, ...]:  # type: ignore[override]
        """(L,): the inductance stores L i^2 / 2 (the rotor's kinetic energy is in the arm's T)."""
        return (self.L,) if self.L > 0 else ()

    @property
    def is_linear(self) -> bool:
        """True without voltage and current limits."""
        return self.voltage_limit is None and self.current_limit is None

    @property
    def input_gain(self) -> float:
        """gear Km / R [N m/V]: joint torque per volt when L = 0."""
        return self.gear * self.Km / self.R

    def voltage(self, v: float) -> float:
        """The applied voltage after saturation, [V].

        Raises:
            InputError: v not a finite number.
        """
        return self._voltage(check_scalar(v, "v"))

    def _voltage(self, v: float) -> float:
        limit = self.voltage_limit
        return v if limit is None else min(max(v, -limit), limit)

    def current(self, qd: float, z: Array, u: float) -> float:
        """The armature current [A]: the state for L > 0, else (v - Kb gear qd) / R (limited)."""
        return self._current(qd, z, u)

    def _current(self, qd: float, z: Array, u: float) -> float:
        if self.L > 0:
            return float(z[0])
        i = (self._voltage(u) - self.Kb * self.gear * qd) / self.R
        limit = self.current_limit
        return i if limit is None else min(max(i, -limit), limit)

    def torque(self, qd: float, z: Array, u: float) -> float:
        """Joint torque gear Km i - gear^2 Bm qd, [N m]."""
        return self.gear * self.Km * self._current(qd, z, u) - self.gear**2 * self.Bm * qd

    def derivative(self, qd: float, z: Array, u: float) -> Array:
        """di/dt = (v - R i - Kb gear qd) / L for L > 0 (zero where the driver's current limit
        holds the current), shape (1,); else shape (0,)."""
        if self.L == 0:
            return np.zeros(0)
        i = float(z[0])
        di = (self._voltage(u) - self.R * i - self.Kb * self.gear * qd) / self.L
        limit = self.current_limit
        if limit is not None and abs(i) >= limit and di * i > 0:
            di = 0.0
        return np.array([di])

    def stored_energy(self, z: Array) -> float:
        """L i^2 / 2 [J] in the inductance (the rotor's kinetic energy is in the arm's T)."""
        return 0.5 * self.L * float(z[0]) ** 2 if self.L > 0 else 0.0

    def power_loss(self, qd: float, z: Array, u: float) -> float:
        """R i^2 + Bm (gear qd)^2 [W]: heat in the winding and the rotor's friction."""
        i = self._current(qd, z, u)
        return self.R * i * i + self.Bm * (self.gear * qd) ** 2

    def input_power(self, qd: float, z: Array, u: float) -> float:
        """v i [W]: the electrical power the supply delivers."""
        return self._voltage(u) * self._current(qd, z, u)

    def inversion(self) -> Inversion:
        """v = R tau / (gear Km), plus the back-EMF Kb gear qd when the current is a state
        (then i = tau / (gear Km) once it settles): exact for L = 0, quasi-static with L."""
        inductive = self.L > 0
        return Inversion(
            per_torque=self.R / (self.gear * self.Km),
            per_rate=self.Kb * self.gear if inductive else 0.0,
            state=0 if inductive else None,
            state_per_torque=1.0 / (self.gear * self.Km),
            limit=self.voltage_limit,
        )

    def holding(self, tau: float) -> tuple[Array, float]:
        """(z, v) holding tau at rest: i = tau / (gear Km), v = R i."""
        tau = check_scalar(tau, "tau")
        current = tau / (self.gear * self.Km)
        return np.array([current] if self.L > 0 else []), self.R * current

    def electrical_time_constant(self) -> float | None:
        """L / R [s], None without inductance: RK4 needs a step well below it (dt <= L / R
        keeps it stable; dt <= L / (5 R) accurate) or an implicit method (``method="Radau"``)."""
        return self.L / self.R if self.L > 0 else None

    def __repr__(self) -> str:
        fields = ", ".join(
            f"{k}={getattr(self, k):g}"
            for k in ("Km", "Kb", "R", "L", "Jm", "Bm", "gear")
            if not (k in ("L", "Jm", "Bm") and getattr(self, k) == 0)
            and not (k == "gear" and self.gear == 1)
        )
        return f"DCMotor({fields})"
