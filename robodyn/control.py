"""Joint-space controllers. A controller is any callable ``controller(t, q, qd) -> tau``.

Gains are scalars or shape (n,) (one per joint). Set points are vectors of shape (n,), or
references ``reference(t) -> (q_d, qd_d, qdd_d)`` from :mod:`robodyn.trajectory`.

- ``PD(Kp, Kv, q_ref)``: tau = Kp (q_d - q) + Kv (qd_d - qd); with a fixed set point,
  tau = Kp (q_ref - q) - Kv qd.
- ``PDGravity(arm, Kp, Kv, q_ref)``: PD plus gravity compensation G(q).
- ``ComputedTorque(arm, reference, Kp, Kv)``: feedback linearization,
  tau = M (qdd_d + Kv e_dot + Kp e) + V + F + G with e = q_d - q: one inverse-dynamics pass.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robodyn.checks import as_float_array, check_arm, check_scalar
from robodyn.errors import InputError
from robodyn.trajectory import Hold, Reference, quintic

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator

Array = NDArray[np.float64]


def _gain(value: ArrayLike, name: str, n: int | None) -> Array:
    gain = as_float_array(value, name, ndmin=1)
    if gain.shape == (1,) and n is not None:
        gain = np.full(n, gain[0])
    per_run = gain.ndim == 2 and n is not None and gain.shape[1] == n  # (B, n): one row per run
    if (
        not per_run and (gain.ndim != 1 or (n is not None and gain.shape != (n,)))
    ) or not np.isfinite(gain).all():
        raise InputError(
            f"{name} must be a finite scalar, shape ({n},), or (B, {n}) for per-run gains of "
            f"simulate_batch; got shape {gain.shape}",
            argument=name,
            expected=f"scalar, ({n},) or (B, {n})",
            got=f"shape {gain.shape}",
        )
    if (gain < 0).any():
        raise InputError(
            f"{name} must be >= 0 (a negative gain destabilizes), got {gain.tolist()}",
            argument=name,
            expected=">= 0",
            got=str(gain.tolist()),
        )
    return gain


def _probe(reference: Any, size: int | None, pose: bool = False) -> tuple[Any, ...]:
    """reference(0.0), checked: three arrays, the first (n,) (or (4, 4) for a pose reference)."""
    try:
        values = tuple(reference(0.0))
    except (TypeError, ValueError) as err:
        values = ()
        if isinstance(err, ValueError) and not isinstance(err, InputError):
            raise InputError(
                f"reference(0) failed: {err}",
                argument="reference",
                expected="(q_d, qd_d, qdd_d)",
                got=type(err).__name__,
            ) from err
    shapes = [np.shape(v) for v in values] if len(values) == 3 else []
    first_ok = bool(shapes) and (
        shapes[0] == (4, 4)
        if pose
        else len(shapes[0]) == 1 and shapes[0][0] == (size or shapes[0][0])
    )
    if not first_ok:
        raise InputError(
            "a reference must be a callable r(t) -> (q_d, qd_d, qdd_d) of arrays of shape "
            f"({size if size is not None else 'n'},) (or a set point); r(0) gave {values!r:.80}",
            argument="reference",
            expected="r(t) -> three arrays",
            got=repr(values)[:80],
        )
    return values


def _reference(target: Any, n: int | None) -> Reference:
    if callable(target):
        _probe(target, n)
        return target  # type: ignore[no-any-return]
    reference = Hold(target)
    if n is not None and reference.q.shape != (n,):
        raise InputError(
            f"q_ref has shape {reference.q.shape}, expected ({n},)",
            argument="q_ref",
            expected=f"shape ({n},)",
            got=f"shape {reference.q.shape}",
        )
    return reference


def _state(x: Any, size: int, name: str) -> Array:
    """A joint vector given to a controller called directly, or an InputError."""
    value = as_float_array(x, "q")
    if value.shape[-1:] != (size,) or value.ndim > 2:  # one state, or stacked (B, n)
        raise InputError(
            f"{name} got q of shape {value.shape}; it was built for {size} joints",
            argument="q",
            expected=f"shape ({size},)",
            got=f"shape {value.shape}",
        )
    return value


class PD:
    """tau = Kp (q_d - q) + Kv (qd_d - qd).

    Args:
        Kp: position gain, scalar or shape (n,), [N m/rad] or [N/m].
        Kv: velocity gain, scalar or shape (n,), [N m s/rad] or [N s/m].
        q_ref: set point, shape (n,), or a reference ``reference(t) -> (q_d, qd_d, qdd_d)``.
    """

    def __init__(self, Kp: ArrayLike, Kv: ArrayLike, q_ref: Any, n: int | None = None) -> None:
        self.reference = _reference(q_ref, n)
        size = n if n is not None else len(self.reference(0.0)[0])
        self.Kp = _gain(Kp, "Kp", size)
        self.Kv = _gain(Kv, "Kv", size)

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        q_d, qd_d, _ = self.reference(t)
        shape = self.Kp.shape[-1:]
        if (
            getattr(q, "shape", (None,))[-1:] != shape
            or getattr(qd, "shape", (None,))[-1:] != shape
        ):
            q, qd = (_state(x, len(self.Kp), type(self).__name__) for x in (q, qd))  # or (B, n)
        return self.Kp * (q_d - q) + self.Kv * (qd_d - qd)


class PDGravity(PD):
    """PD plus gravity compensation: tau = Kp (q_d - q) + Kv (qd_d - qd) + G(q).

    Args:
        arm: the arm whose G(q) is compensated.
        Kp, Kv: gains, scalars or shape (n,).
        q_ref: set point, shape (n,), or a reference.
    """

    def __init__(self, arm: Manipulator, Kp: ArrayLike, Kv: ArrayLike, q_ref: Any) -> None:
        check_arm(arm, "PDGravity", plants=True)
        super().__init__(Kp, Kv, q_ref, n=arm.n)
        self.arm = arm

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        return super().__call__(t, q, qd) + self.arm.G(q)


class ComputedTorque:
    """Computed-torque control (feedback linearization):
    tau = M(q) (qdd_d + Kv e_dot + Kp e) + V(q, qd) + F(qd) + G(q), e = q_d - q.

    On the exact model the closed loop is e_ddot + Kv e_dot + Kp e = 0.

    Args:
        arm: the model used by the controller.
        reference: ``reference(t) -> (q_d, qd_d, qdd_d)``, or a set point of shape (n,).
        Kp, Kv: gains, scalars or shape (n,), [1/s^2] and [1/s].
    """

    def __init__(self, arm: Manipulator, reference: Any, Kp: ArrayLike, Kv: ArrayLike) -> None:
        check_arm(arm, "ComputedTorque", plants=True)
        self.arm = arm
        self.reference = _reference(reference, arm.n)
        self.Kp = _gain(Kp, "Kp", arm.n)
        self.Kv = _gain(Kv, "Kv", arm.n)

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        q_d, qd_d, qdd_d = self.reference(t)
        command = qdd_d + self.Kv * (qd_d - qd) + self.Kp * (q_d - q)
        return self.arm.inverse_dynamics(q, qd, command)


#: The controllers of ``robodyn simulate --controller``.
CONTROLLERS = ("computed-torque", "pd-gravity", "pd", "task-space", "none")


def demo_controller(
    arm: Any, kind: str, q0: Array, q1: Array, duration: float
) -> tuple[Any, Reference | None, str]:
    """(controller, joint reference or None, description) of a demonstration run from q0 to q1
    (shape (n,)) over ``duration`` [s]: computed torque (Kp = 100, Kv = 20: critically damped
    at 10 rad/s) tracking a quintic that arrives at 3/4 of the duration; PD or PD plus gravity
    with gains 100 and 20 scaled by M(q1)'s diagonal (each joint's inertia), regulating to q1;
    task-space computed torque (the same gains) moving the tool along a straight-line quintic
    (a pose quintic with six axes) from its pose at q0 to its pose at q1; or no control."""
    if kind == "computed-torque":
        reference = quintic(q0, q1, 0.75 * duration)
        controller = ComputedTorque(arm, reference, Kp=100.0, Kv=20.0)
        return (
            controller,
            reference,
            f"computed torque tracking a quintic to q1 in {0.75 * duration:g} s",
        )
    if kind in ("pd", "pd-gravity"):
        scale = np.diag(arm.M(q1))  # gains sized to each joint's inertia
        if kind == "pd":
            return PD(100.0 * scale, 20.0 * scale, q1), None, "pd regulating to q1"
        return PDGravity(arm, 100.0 * scale, 20.0 * scale, q1), None, "pd-gravity regulating to q1"
    if kind == "task-space":
        from robodyn.trajectory import pose_quintic

        axes = arm.task_axes()
        T0, T1 = arm.frame_pose(q0), arm.frame_pose(q1)
        rows = ["x", "y", "z"]
        if all(a in rows for a in axes):
            index = [rows.index(a) for a in axes]
            task: Any = quintic(T0[index, 3], T1[index, 3], 0.75 * duration)
        else:
            task = pose_quintic(T0, T1, 0.75 * duration)
        # a plant: its mechanical part, so that the torques are what the actuators must add
        tracker = TaskSpaceComputedTorque(getattr(arm, "equivalent", arm), task, Kp=100.0, Kv=20.0)
        what = f"task-space computed torque moving the tool ({', '.join(axes)}) along a quintic"
        return tracker, None, f"{what} in {0.75 * duration:g} s"
    if kind == "none":
        return None, None, "free motion"
    raise InputError(
        f"controller {kind!r} is unknown; valid: {', '.join(CONTROLLERS)}",
        argument="controller",
        expected=" | ".join(CONTROLLERS),
        got=repr(kind),
    )


# --- task space (book section 2.5) -------------------------------------------------------------


class _TaskTarget:
    """A task-space reference for the coordinates ``axes`` of a frame: any reference
    ``r(t) -> (y_d, yd_d, ydd_d)`` of shape (m,) or a fixed y (m,) for translations only, or a
    pose reference ``r(t) -> (T (4, 4), twist (6,), acceleration (6,))`` (or a fixed pose) for
    any axes. ``error(t, T)`` gives (e, yd_d, ydd_d), each (m,), with the orientation error
    log3(R_d R^T) in world axes."""

    def __init__(self, arm: Manipulator, target: Any, frame: str | None, axes: Any) -> None:
        from robodyn import kinematics

        names = arm.task_axes(frame) if axes is None else axes
        self.rows = kinematics.axis_indices(arm, names, frame)
        self.m = len(self.rows)
        fixed = None if callable(target) else as_float_array(target, "reference")
        if fixed is not None and fixed.shape == (4, 4):
            from robodyn.trajectory import pose_quintic

            pose = pose_quintic(fixed, fixed, 1.0)
            self.reference: Any = pose
        elif fixed is not None:
            self.reference = Hold(fixed)
        else:
            self.reference = target
        try:
            first = _probe(self.reference, None, pose=True)
        except InputError:
            first = _probe(self.reference, self.m)
        self.pose = np.shape(first[0]) == (4, 4)
        if not self.pose and (any(r >= 3 for r in self.rows) or np.shape(first[0]) != (self.m,)):
            raise InputError(
                f"the task reference gives shape {np.shape(first[0])}; axes "
                f"{[kinematics.AXES[r] for r in self.rows]} need a pose reference "
                "(rd.trajectory.pose_quintic, or a 4 x 4 pose) or, for translations only, a "
                f"reference of shape ({self.m},)",
                argument="reference",
                expected=f"pose reference or shape ({self.m},)",
                got=f"shape {np.shape(first[0])}",
            )

    def error(self, t: float, T: Array) -> tuple[Array, Array, Array]:
        desired, velocity, acceleration = self.reference(t)
        rows = self.rows
        if not self.pose:
            return desired - T[:3, 3][rows], velocity, acceleration
        import pinocchio as pin

        e = np.concatenate([desired[:3, 3] - T[:3, 3], pin.log3(desired[:3, :3] @ T[:3, :3].T)])
        return e[rows], velocity[rows], acceleration[rows]


class _TaskController:
    """What the task-space controllers share: the arm, the frame, the target and the gains."""

    def __init__(
        self,
        arm: Manipulator,
        reference: Any,
        Kp: ArrayLike,
        Kv: ArrayLike,
        frame: str | None = None,
        axes: Any = None,
    ) -> None:
        check_arm(arm, type(self).__name__)
        self.arm, self.frame = arm, frame
        self.target = _TaskTarget(arm, reference, frame, axes)
        self.axes = [("x", "y", "z", "rx", "ry", "rz")[r] for r in self.target.rows]
        self.Kp = _gain(Kp, "Kp", self.target.m)
        self.Kv = _gain(Kv, "Kv", self.target.m)


class TaskSpaceComputedTorque(_TaskController):
    """Computed torque in task space (the book's section 2.5):
    tau = J^T (M_y (ydd_d + Kv e_dot + Kp e) + V_y + F_y + G_y), e = y_d - y, on the coordinates
    ``axes`` of ``frame`` (defaults: the tool, :meth:`Manipulator.task_axes`).

    On the exact model the task's closed loop is e_ddot + Kv e_dot + Kp e = 0. For a redundant
    arm (n > m) it adds, in the dynamically consistent null space (N^T = I - J^T Jbar^T, which
    leaves the task force untouched), N^T (G + F - null_damping M(q) qd): gravity and friction
    compensation of the self-motion (so that together with J^T (G_y + F_y) exactly G + F are
    compensated) and joint damping, so that the elbow neither sags nor drifts.

    Args:
        arm: the model used by the controller.
        reference: for translations, any reference ``r(t) -> (y_d, yd_d, ydd_d)`` of shape (m,)
            (e.g. ``rd.trajectory.quintic(y0, y1, T)``) or a fixed y; with rotations, a pose
            reference (``rd.trajectory.pose_quintic``) or a fixed 4 x 4 pose, world axes.
        Kp, Kv: gains, scalars or shape (m,), [1/s^2] and [1/s].
        frame, axes: the frame and its coordinates (names from x, y, z, rx, ry, rz).
        null_damping: the null-space damping rate, [1/s], >= 0.
    """

    def __init__(
        self,
        arm: Manipulator,
        reference: Any,
        Kp: ArrayLike,
        Kv: ArrayLike,
        frame: str | None = None,
        axes: Any = None,
        null_damping: float = 10.0,
    ) -> None:
        super().__init__(arm, reference, Kp, Kv, frame, axes)
        self.null_damping = check_scalar(null_damping, "null_damping", minimum=0.0)

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        if np.ndim(q) == 2:  # stacked states of simulate_batch: row by row
            return np.array([self(t, qi, qdi) for qi, qdi in zip(q, qd)])
        arm = self.arm
        ts = arm.task_space(q, qd, self.frame, self.axes)
        e, yd_d, ydd_d = self.target.error(t, arm.frame_pose(q, self.frame))
        command = ydd_d + self.Kv * (yd_d - ts.ydot) + self.Kp * e
        tau = ts.J.T @ (ts.M @ command + ts.V + ts.F + ts.G)
        if arm.n > self.target.m:  # the null space: hold it against gravity and friction, damp it
            rest = arm.G(q) + arm.F(qd) - self.null_damping * (arm.M(q) @ qd)
            tau = tau + rest - ts.J.T @ (ts.Jbar.T @ rest)
        return np.asarray(tau, dtype=np.float64)


class TaskSpacePD(_TaskController):
    """Task-space PD with gravity compensation: tau = J^T (Kp e + Kv (yd_d - ydot)) + G(q),
    e = y_d - y (the orientation error log3(R_d R^T), world axes).

    Args:
        arm: the arm whose G(q) is compensated.
        reference: a fixed target (y of shape (m,), or a 4 x 4 pose) or a reference, as for
            :class:`TaskSpaceComputedTorque`.
        Kp, Kv: gains, scalars or shape (m,), [N/m] or [N m/rad], and [N s/m] or [N m s/rad].
        frame, axes: the frame and its coordinates.
    """

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        if np.ndim(q) == 2:  # stacked states of simulate_batch: row by row
            return np.array([self(t, qi, qdi) for qi, qdi in zip(q, qd)])
        arm = self.arm
        J = arm.jacobian(q, self.frame)[self.target.rows]
        e, yd_d, _ = self.target.error(t, arm.frame_pose(q, self.frame))
        f = self.Kp * e + self.Kv * (yd_d - J @ qd)
        return np.asarray(J.T @ f + arm.G(q), dtype=np.float64)


# --- actuated plants (book section 2.6) ----------------------------------------------------------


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

    def current_reference(self, tau: Array) -> Array:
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
        i_ref = self.current_reference(tau)
        for j, index in enumerate(self._current_index):
            if index >= 0:
                v[j] += self.gain * (i_ref[j] - z[index])
        return v
