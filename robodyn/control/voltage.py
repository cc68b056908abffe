"""Actuator inputs from a torque law on a plant (the book's section 2.6): :class:`Voltage` and
the current loop :class:`CurrentLoop`."""

from __future__ import annotations

from typing import Any

import numpy as np

from robodyn.checks import check_scalar
from robodyn.control.base import Array
from robodyn.errors import InputError


class Voltage:
    """Actuator inputs that produce the joint torques of a torque law on a plant:
    u = what makes the actuators add tau_a = torque_controller(t, q, qd).

    The torque law works in the plant's mechanical terms (``ComputedTorque(plant, ...)``: M with
    the reflected inertias, F with the actuators' damping). For a motor with L = 0 this inverts
    its model exactly, v = tau_a / (gear Km / R); for a motor with inductance it sets the
    quasi-static voltage v = R i_ref + Kb gear qd with i_ref = tau_a / (gear Km) (exact once
    the current has settled, within a few L / R; add a :class:`CurrentLoop` for more); a bare
    joint gets tau_a itself. Hydraulic joints have no such inversion: they are refused.

    Args:
        plant: the plant (``rd.actuated``).
        torque_controller: ``(t, q, qd) -> tau_a``, shape (n,).
    """

    def __init__(self, plant: Any, torque_controller: Any) -> None:
        from robodyn.actuators import DCMotor, Plant

        if not isinstance(plant, Plant):
            raise InputError(
                f"Voltage needs a plant (rd.actuated), got {type(plant).__name__}",
                argument="plant",
                expected="rd.actuators.Plant",
                got=type(plant).__name__,
            )
        if not callable(torque_controller):
            raise InputError(
                "torque_controller must be a callable (t, q, qd) -> tau",
                argument="torque_controller",
                expected="callable",
                got=type(torque_controller).__name__,
            )
        bad = [
            j
            for j, a in zip(plant.joint_names, plant.actuators)
            if a and not isinstance(a, DCMotor)
        ]
        if bad:
            raise InputError(
                f"Voltage inverts DC motors only; joints {', '.join(bad)} have hydraulic "
                "actuators (command their valves with a controller of your own)",
                argument="plant",
                expected="DC motors or bare joints",
                got="Hydraulic",
            )
        self.plant, self.torque_controller = plant, torque_controller
        motors = [a if isinstance(a, DCMotor) else None for a in plant.actuators]
        self._gain = np.array([m.gear * m.Km if m else 1.0 for m in motors])
        self._R = np.array([m.R if m else 0.0 for m in motors])
        self._emf = np.array([(m.Kb * m.gear if m and m.L > 0 else 0.0) for m in motors])
        self._inductive = np.array([bool(m and m.L > 0) for m in motors])
        # v = a tau_a + b qd: a = R / (gear Km) per motor (1 at bare joints), b = Kb gear with L
        self._a = np.where([m is not None for m in motors], self._R / self._gain, 1.0)
        self._b = self._emf

    def currentas_reference(self, tau: Array) -> Array:
        """i_ref = tau_a / (gear Km) per motor (tau_a itself at bare joints), shape (n,)."""
        return np.asarray(tau / self._gain, dtype=np.float64)

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        # L = 0: v = R tau_a / (gear Km); with L: R i_ref + Kb gear qd; bare joints: tau_a
        tau = self.torque_controller(t, q, qd)
        return np.asarray(self._a * tau + self._b * qd, dtype=np.float64)


class CurrentLoop(Voltage):
    """An inner current loop for motors with inductance, around a torque law:
    v = R i_ref + Kb gear qd + K_i (i_ref - i), i_ref = tau_a / (gear Km): the quasi-static
    voltage of :class:`Voltage` plus proportional feedback of the measured current, which
    makes the current error decay at the rate (R + K_i) / L instead of R / L. (Proportional:
    the feedforward removes the steady-state error that an integral term would; a controller
    sees the actuator states because ``needs_actuator_state`` is True.) The loop is stiff: RK4
    needs dt < 2.8 L / (R + K_i) (e.g. 1e-4 s for L = 1 mH, R = 1 ohm, K_i = 20 V/A).

    Args:
        plant: the plant.
        torque_controller: ``(t, q, qd) -> tau_a``.
        gain: K_i [V/A], >= 0.
    """

    needs_actuator_state = True

    def __init__(self, plant: Any, torque_controller: Any, gain: float = 20.0) -> None:
        super().__init__(plant, torque_controller)
        self.gain = check_scalar(gain, "gain", minimum=0.0)
        names = plant.actuator_state_names
        self._current_index = [
            names.index(f"{joint}.i") if inductive else -1
            for joint, inductive in zip(plant.joint_names, self._inductive)
        ]

    def __call__(self, t: float, q: Array, qd: Array, z: Array | None = None) -> Array:
        v = super().__call__(t, q, qd)
        if z is None:
            return v
        tau = np.asarray(self.torque_controller(t, q, qd), dtype=np.float64)
        i_ref = self.currentas_reference(tau)
        for j, index in enumerate(self._current_index):
            if index >= 0:
                v[j] += self.gain * (i_ref[j] - z[index])
        return v
