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
from robodyn.checks import (
    as_float_array,
    check_instance,
    check_scalar,
    checked_vector,
    refused,
    vector_check,
)
from robodyn.control.base import Array, Controller, checked_protocol, controller_layout
from robodyn.errors import InputError, SimulationError

_BARE = Inversion(per_torque=1.0)  # a joint without actuator takes its torque as input
_NONE = np.zeros(0)


class Voltage(Controller):
    """Actuator inputs that produce the joint torques of a torque law on a plant:
    u = per_torque tau_a + per_rate qd per actuator, tau_a = torque_controller(t, q, qd).

    A torque law that is a :class:`Controller` keeps its declarations: the Voltage has its
    state_size, state_names, period, uses_actuator_state and takes_rows (a stateless digital
    law stays sampled), delegates initial_state, derivative, update and evaluate to it, and
    its output is the inversion of the law's output (called as ``(t, q, qd)``: at z0). A
    plain callable law takes rows when it carries ``takes_rows = True``.

    The torque law works in the plant's mechanical terms (``ComputedTorque(plant, ...)``: M with
    the reflected inertias, F with the actuators' damping). For a motor with L = 0 this inverts
    its model exactly, v = tau_a / (gear Km / R); for a motor with inductance it sets the
    quasi-static voltage v = R i_ref + Kb gear qd with i_ref = tau_a / (gear Km) (exact once
    the current has settled, within a few L / R; a :class:`CurrentLoop` does better); a bare
    joint gets tau_a itself. Actuators without an inversion (a hydraulic valve) are refused.

    Args:
        plant: the plant (``rd.actuated``).
        torque_controller: ``(t, q, qd) -> tau_a``, shape (n,), or a Controller.

    Raises:
        InputError: not a plant, a torque law that is not callable (or a Controller whose
            layout is wrong), or actuators that have no inversion (the message names their
            joints).
    """

    def __init__(self, plant: Any, torque_controller: Any) -> None:
        from robodyn.actuators import Plant

        needs = f"{type(self).__name__} needs a plant (rd.actuated)"
        check_instance(plant, Plant, "plant", "rd.actuators.Plant", needs=needs)
        if not callable(torque_controller):
            raise refused(
                "torque_controller",
                "callable",
                type(torque_controller).__name__,
                "torque_controller must be a callable (t, q, qd) -> tau",
            )
        inversions = [checked_inversion(a) if a else _BARE for a in plant.actuators]
        bad = [
            f"{joint} ({type(a).__name__})"
            for joint, a, inversion in zip(plant.joint_names, plant.actuators, inversions)
            if inversion is None
        ]
        if bad:
            raise refused(
                "plant",
                "actuators whose inversion() is not None, or bare joints",
                ", ".join(bad),
                f"{type(self).__name__} needs actuators that can be inverted (a torque from "
                f"the input); the actuators of joints {', '.join(bad)} have no inversion "
                "(command them with a controller of your own)",
            )
        self.plant, self.torque_controller = plant, torque_controller
        self.inversions: list[Inversion] = [i for i in inversions if i is not None]
        #: u = per_torque tau_a + per_rate qd, shape (n,) each
        self.per_torque = np.array([i.per_torque for i in self.inversions])
        self.per_rate = np.array([i.per_rate for i in self.inversions])
        n = plant.n
        self._check = vector_check(n, lambda tau, name: checked_vector(tau, name, n))
        layout = controller_layout(torque_controller)
        self._law = torque_controller if isinstance(torque_controller, Controller) else None
        self.state_size, self.state_names = layout.size, layout.names
        self.period, self.uses_actuator_state = layout.period, layout.uses_actuator_state
        self.takes_rows = layout.takes_rows

    def torques(self, t: float, q: Array, qd: Array) -> Array:
        """tau_a = torque_controller(t, q, qd), checked: float64, shape (n,), finite.

        Raises:
            SimulationError: the torque law returned anything else (it names the time).
        """
        tau = self.torque_controller(t, q, qd)
        if getattr(q, "ndim", 1) == 2:  # stacked runs (a batch): one row of torques per run
            return self._inputs_rows(t, q, qd, tau)
        return self._checked_torques(t, q, qd, tau)

    def _inputs_rows(self, t: float, q: Any, qd: Any, tau: Any) -> Array:
        """Stacked torques (B, n) of stacked states q (B, n), checked row by row."""
        rows = np.asarray(q).shape[0]
        try:
            out = as_float_array(tau, "torque law output")
        except InputError as err:
            raise self._bad_torques(t, q, qd, tau, err) from err
        if out.shape != (rows, self.plant.n) or not np.isfinite(out).all():
            got = f"shape {out.shape}" if out.shape != (rows, self.plant.n) else "NaN or inf"
            refused = InputError(
                f"torque law output: {got}", argument="tau", expected="(B, n)", got=got
            )
            raise self._bad_torques(t, q, qd, tau, refused)
        return np.asarray(out, dtype=np.float64)

    def _bad_torques(self, t: float, q: Any, qd: Any, tau: Any, err: InputError) -> Exception:
        got = "None" if tau is None else err.got
        return SimulationError(
            f"{type(self).__name__} on {self.plant.name}: at t = {t:.6g} s the torque law "
            f"returned {got}; expected finite torques of shape ({self.plant.n},)",
            t=t,
            q=np.array(q),
            qd=np.array(qd),
        )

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

    def _checked_torques(self, t: float, q: Any, qd: Any, tau: Any) -> Array:
        """tau (the torque law's output at (t, q, qd)) checked: float64, shape (n,), finite.

        Raises:
            SimulationError: anything else (it names the time).
        """
        try:
            checked: Array = self._check(tau, "torque law output")
        except InputError as err:
            raise self._bad_torques(t, q, qd, tau, err) from err
        return checked

    def _inputs(self, t: float, q: Array, qd: Array, tau: Any) -> Array:
        """u of the torque law's output tau, shape (n,) or stacked (B, n) (q, qd as the law
        was given them, after it checked them)."""
        qd = as_float_array(qd, "qd")
        if not (isinstance(tau, np.ndarray) and tau.dtype == np.float64 and tau.shape == qd.shape):
            tau = self._checked_torques(t, q, qd, tau)
        return np.asarray(self.per_torque * tau + self.per_rate * qd, dtype=np.float64)

    def initial_state(self, q0: Array, qd0: Array) -> Array:
        """The torque law's z0, shape (state_size,)."""
        if self._law is None:
            return super().initial_state(q0, qd0)
        return self._law.initial_state(q0, qd0)

    def output(self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any) -> Array:
        """u of the torque law's output at state z, shape (n,) or (B, n)."""
        if self._law is None:
            return self(t, q, qd)
        return self._inputs(t, q, qd, self._law.output(t, q, qd, z, **kwargs))

    def derivative(self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any) -> Array:
        """The torque law's zdot, shape (state_size,) or (B, state_size)."""
        if self._law is None:
            return super().derivative(t, q, qd, z, **kwargs)
        return self._law.derivative(t, q, qd, z, **kwargs)

    def update(self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any) -> Array:
        """The torque law's next sampled state, shape (state_size,) or (B, state_size)."""
        if self._law is None:
            return super().update(t, q, qd, z, **kwargs)
        return self._law.update(t, q, qd, z, **kwargs)

    def evaluate(
        self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any
    ) -> tuple[Array, Array]:
        """(u, zdot) of one evaluation of the torque law (its ``evaluate``: one regressor per
        stage for SlotineLi)."""
        if self._law is None:
            return super().evaluate(t, q, qd, z, **kwargs)
        tau, zdot = self._law.evaluate(t, q, qd, z, **kwargs)
        return self._inputs(t, q, qd, tau), zdot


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

    A continuous torque law with memory (``SlotineLi``) keeps it: z = [the law's state; xi],
    its names first, and the law's derivative with xi' (the law gets ``s=`` when it reads
    the actuator states).

    Args:
        plant: the plant it is designed on (it may run on another plant of the same shape).
        torque_controller: ``(t, q, qd) -> tau_a``.
        gain: K_p [V/A], >= 0.
        integral_gain: K_i [V/(A s)], >= 0; 0: a proportional loop.

    Raises:
        InputError: as :class:`Voltage`; a gain that is not a finite number >= 0; a sampled
            torque law with memory (the loop is continuous).
    """

    uses_actuator_state = True
    takes_rows = False  # its loops index one row's actuator states

    def __init__(
        self, plant: Any, torque_controller: Any, gain: float = 20.0, integral_gain: float = 0.0
    ) -> None:
        self.voltage = voltage = Voltage(plant, torque_controller)
        if voltage.state_size and voltage.period is not None:
            raise refused(
                "torque_controller",
                "a law without memory or a continuous one",
                f"period = {voltage.period:g}",
                f"{type(self).__name__} is continuous; the torque law "
                f"{type(torque_controller).__name__} has memory sampled at period = "
                f"{voltage.period:g} s (give it period=None, or use Voltage for a digital law)",
            )
        self._memory = voltage.state_size  # the law's state, first in z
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
        self.state_size = self._memory + len(self._loops)
        self.state_names = list(voltage.state_names) + [
            f"{plant.actuator_state_names[i]}_error" for i in self._currents
        ]
        self._last: tuple[float, bytes, bytes, bytes, Array, Array] | None = None

    def initial_state(self, q0: Array, qd0: Array) -> Array:
        """z0 = [the torque law's z0; 0 per inductive motor], shape (state_size,)."""
        z0 = super().initial_state(q0, qd0)
        if self._memory:
            z0[: self._memory] = self.voltage.initial_state(q0, qd0)
        return z0

    def _torques(self, t: float, q: Array, qd: Array, z: Array, s: Array) -> tuple[Array, Array]:
        """(tau_a, the law's zdot) at (t, q, qd, z), once per evaluation: output and
        derivative of one integrator stage share it."""
        k = self._memory
        key_q, key_qd = q.tobytes(), qd.tobytes()
        key_z = z[:k].tobytes() + (s.tobytes() if self.voltage.uses_actuator_state else b"")
        last = self._last
        if last is not None and last[:4] == (t, key_q, key_qd, key_z):
            return last[4], last[5]
        if k:
            law, memory = self.torque_controller, z[:k]
            kwargs = {"s": s} if self.voltage.uses_actuator_state else {}
            tau, zdot = law.evaluate(t, q, qd, memory, **kwargs)
            tau, zdot = self.voltage._checked_torques(t, q, qd, tau), np.asarray(zdot, dtype=float)
        else:
            tau, zdot = self.voltage.torques(t, q, qd), _NONE
        self._last = (t, key_q, key_qd, key_z, tau, zdot)
        return tau, zdot

    def _loop(
        self, t: float, q: Array, qd: Array, z: Array, s: Array
    ) -> tuple[Array, Array, Array]:
        """(v unclipped, the current errors, the loops' unclipped voltages)."""
        tau, _ = self._torques(t, q, qd, z, s)
        voltage = self.voltage
        v = voltage.per_torque * tau + voltage.per_rate * qd
        error = self._current_per_torque * tau[self._joints] - s[self._currents]
        v_loop = v[self._joints] + self.gain * error + self.integral_gain * z[self._memory :]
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
            if self._memory:
                z = checked_vector(z, "z (the current loop's state)", self.state_size)
                return self.voltage.output(t, q, qd, z[: self._memory])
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
            raise refused(
                "s",
                f"shape ({self.plant.k},)",
                "None",
                f"{type(self).__name__}.derivative needs s=, the plant's actuator states",
            )
        if not self.state_size:
            return checked_protocol(self, t, q, qd, z)
        z, s = self._checked(z, s)
        _, error, v_loop = self._loop(t, q, qd, z, s)
        winding = ((v_loop > self._limits) & (error > 0)) | ((v_loop < -self._limits) & (error < 0))
        xi = np.where(winding, 0.0, error)
        if self._memory:
            return np.concatenate((self._torques(t, q, qd, z, s)[1], xi))
        return xi
