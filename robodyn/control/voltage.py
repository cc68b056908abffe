"""Actuator inputs from a torque law on a plant (the book's section 2.6): :class:`Voltage` and
the PI current loop :class:`CurrentLoop`.

Both ask each actuator for its :meth:`~robodyn.actuators.base.Actuator.inversion`, how its input
makes a joint torque: ``u = per_torque tau + per_rate qd`` once its states settle (for a DC
motor v = R tau / (gear Km), plus the back-EMF Kb gear qd when its current is a state), and
which of its states follows the torque (a motor's current, i = tau / (gear Km)).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robodyn.actuators.base import Inversion, checked_inversion
from robodyn.checks import check_scalar, checked_vector, vector_check
from robodyn.control.base import Array, Controller, checked_protocol
from robodyn.errors import InputError, SimulationError

_BARE = Inversion(per_torque=1.0)  # a joint without actuator takes its torque as input


class Voltage:
    """Actuator inputs that produce the joint torques of a torque law on a plant:
    u = per_torque tau_a + per_rate qd per actuator, tau_a = torque_controller(t, q, qd).

    The torque law works in the plant's mechanical terms (``ComputedTorque(plant, ...)``: M with
    the reflected inertias, F with the actuators' damping). For a motor with L = 0 this inverts
    its model exactly, v = tau_a / (gear Km / R); for a motor with inductance it sets the
    quasi-static voltage v = R i_ref + Kb gear qd with i_ref = tau_a / (gear Km) (exact once
    the current has settled, within a few L / R; a :class:`CurrentLoop` does better); a bare
    joint gets tau_a itself. Actuators without an inversion (a hydraulic valve) are refused.

    Args:
        plant: the plant (``rd.actuated``).
        torque_controller: ``(t, q, qd) -> tau_a``, shape (n,).

    Raises:
        InputError: not a plant, a torque law that is not callable, or actuators that have no
            inversion (the message names their joints).
    """

    def __init__(self, plant: Any, torque_controller: Any) -> None:
        from robodyn.actuators import Plant

        if not isinstance(plant, Plant):
            raise InputError(
                f"{type(self).__name__} needs a plant (rd.actuated), got {type(plant).__name__}",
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
        inversions = [checked_inversion(a) if a else _BARE for a in plant.actuators]
        bad = [
            f"{joint} ({type(a).__name__})"
            for joint, a, inversion in zip(plant.joint_names, plant.actuators, inversions)
            if inversion is None
        ]
        if bad:
            raise InputError(
                f"{type(self).__name__} needs actuators that can be inverted (a torque from "
                f"the input); the actuators of joints {', '.join(bad)} have no inversion "
                "(command them with a controller of your own)",
                argument="plant",
                expected="actuators whose inversion() is not None, or bare joints",
                got=", ".join(bad),
            )
        self.plant, self.torque_controller = plant, torque_controller
        self.inversions: list[Inversion] = [i for i in inversions if i is not None]
        #: u = per_torque tau_a + per_rate qd, shape (n,) each
        self.per_torque = np.array([i.per_torque for i in self.inversions])
        self.per_rate = np.array([i.per_rate for i in self.inversions])
        n = plant.n
        self._check = vector_check(n, lambda tau, name: checked_vector(tau, name, n))

    def torques(self, t: float, q: Array, qd: Array) -> Array:
        """tau_a = torque_controller(t, q, qd), checked: float64, shape (n,), finite.

        Raises:
            SimulationError: the torque law returned anything else (it names the time).
        """
        tau = self.torque_controller(t, q, qd)
        try:
            return self._check(tau, "torque law output")
        except InputError as err:
            got = "None" if tau is None else err.got
            raise SimulationError(
                f"{type(self).__name__} on {self.plant.name}: at t = {t:.6g} s the torque law "
                f"returned {got}; expected finite torques of shape ({self.plant.n},)",
                t=t,
                q=np.array(q),
                qd=np.array(qd),
            ) from err

    def current_reference(self, tau: Array) -> Array:
        """The state each actuator's torque follows (i_ref = tau_a / (gear Km) for a motor),
        tau_a itself elsewhere, shape (n,)."""
        tau = self._check(tau, "tau")
        per = np.array(
            [i.state_per_torque if i.state is not None else 1.0 for i in self.inversions]
        )
        return np.asarray(per * tau, dtype=np.float64)

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        # L = 0: v = R tau_a / (gear Km); with L: R i_ref + Kb gear qd; bare joints: tau_a
        tau = self.torques(t, q, qd)
        return np.asarray(self.per_torque * tau + self.per_rate * qd, dtype=np.float64)


class CurrentLoop(Controller):
    """A PI current loop for the motors with inductance, around a torque law:

        v = R i_ref + Kb gear qd + K_p (i_ref - i) + K_i xi,   xi' = i_ref - i,
        i_ref = tau_a / (gear Km),

    the quasi-static voltage of :class:`Voltage` (from the model it was built on) plus
    proportional and integral feedback of the measured current: the current error decays at
    the rate (R + K_p) / L instead of R / L, and the integral removes the steady error the
    feedforward leaves when the running plant's motors differ from the model (a resistance
    30 % off leaves ~4 mrad on the elbow under the proportional loop alone). Its state xi is
    one integral per inductive motor ("theta1.i_error", [A s]); it sees the actuator states
    (``uses_actuator_state``). Anti-windup: at a motor's voltage limit the output is clipped
    there and the integral stops while the error pushes further into the limit. Motors
    without inductance and bare joints get the feedforward of :class:`Voltage`. The loop is
    stiff: RK4 needs dt < 2.8 L / (R + K_p) (e.g. 1e-4 s for L = 1 mH, R = 1 ohm, 20 V/A).

    Called as ``(t, q, qd)`` without the actuator states it gives the feedforward alone.

    Args:
        plant: the plant it is designed on (it may run on another plant of the same shape).
        torque_controller: ``(t, q, qd) -> tau_a``.
        gain: K_p [V/A], >= 0.
        integral_gain: K_i [V/(A s)], >= 0; 0: a proportional loop.

    Raises:
        InputError: as :class:`Voltage`; a gain that is not a finite number >= 0.
    """

    uses_actuator_state = True

    def __init__(
        self, plant: Any, torque_controller: Any, gain: float = 20.0, integral_gain: float = 0.0
    ) -> None:
        self.voltage = Voltage(plant, torque_controller)
        self.plant, self.torque_controller = plant, torque_controller
        self.gain = check_scalar(gain, "gain", minimum=0.0)
        self.integral_gain = check_scalar(integral_gain, "integral_gain", minimum=0.0)
        # per inductive motor: its joint, the index of its current in z, i_ref per torque
        self._loops: list[tuple[int, int, float, float | None]] = []
        for j, (inversion, s) in enumerate(zip(self.voltage.inversions, plant.state_slices)):
            if inversion.state is not None:
                index = s.start + inversion.state
                self._loops.append((j, index, inversion.state_per_torque, inversion.limit))
        self._joints = np.array([j for j, *_ in self._loops], dtype=np.intp)
        self._currents = np.array([i for _, i, *_ in self._loops], dtype=np.intp)
        self._current_per_torque = np.array([p for *_, p, _ in self._loops])
        self._limits = np.array([np.inf if m is None else m for *_, m in self._loops])
        self.state_size = len(self._loops)
        self.state_names = [f"{plant.actuator_state_names[i]}_error" for i in self._currents]
        self._last: tuple[float, bytes, bytes, Array] | None = None

    def _torques(self, t: float, q: Array, qd: Array) -> Array:
        """The torque law at (t, q, qd), once per evaluation: output and derivative of one
        integrator stage share it."""
        key_q, key_qd = q.tobytes(), qd.tobytes()
        last = self._last
        if last is not None and last[0] == t and last[1] == key_q and last[2] == key_qd:
            return last[3]
        tau = self.voltage.torques(t, q, qd)
        self._last = (t, key_q, key_qd, tau)
        return tau

    def _loop(
        self, t: float, q: Array, qd: Array, z: Array, s: Array
    ) -> tuple[Array, Array, Array]:
        """(v unclipped, the current errors, the loops' unclipped voltages)."""
        tau = self._torques(t, q, qd)
        voltage = self.voltage
        v = voltage.per_torque * tau + voltage.per_rate * qd
        error = self._current_per_torque * tau[self._joints] - s[self._currents]
        v_loop = v[self._joints] + self.gain * error + self.integral_gain * z
        v[self._joints] = v_loop
        return v, error, v_loop

    def _checked(self, z: Any, s: Any) -> tuple[Array, Array]:
        z = checked_vector(z, "z (the current loop's state)", self.state_size)
        s = checked_vector(s, "s (the plant's actuator states)", self.plant.k)
        return z, s

    def output(self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any) -> Array:
        """The voltages, shape (n,), clipped at the motors' voltage limits (``s=`` the plant's
        actuator states, shape (k,); without it the feedforward alone)."""
        s = kwargs.get("s")
        if s is None:
            return self.voltage(t, q, qd)
        z, s = self._checked(z, s)
        v, _, v_loop = self._loop(t, q, qd, z, s)
        v[self._joints] = np.clip(v_loop, -self._limits, self._limits)
        return v

    def derivative(self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any) -> Array:
        """xi' = i_ref - i per inductive motor, shape (state_size,), held at 0 where the
        voltage is at its limit and the error pushes it further (anti-windup)."""
        s = kwargs.get("s")
        if s is None:
            raise InputError(
                f"{type(self).__name__}.derivative needs s=, the plant's actuator states",
                argument="s",
                expected=f"shape ({self.plant.k},)",
                got="None",
            )
        if not self.state_size:
            return checked_protocol(self, t, q, qd, z)
        z, s = self._checked(z, s)
        _, error, v_loop = self._loop(t, q, qd, z, s)
        winding = ((v_loop > self._limits) & (error > 0)) | ((v_loop < -self._limits) & (error < 0))
        return np.where(winding, 0.0, error)
