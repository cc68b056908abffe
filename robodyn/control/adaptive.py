"""Adaptive control (Slotine-Li): the passivity-based law on an estimate theta_hat that the
controller learns while it tracks.

    tau = Y(q, qd, qd_r, qdd_r) theta_hat - Kd s,        theta_hat' = -Gamma Y^T s,

with e, qd_r, qdd_r and s as in :mod:`robodyn.control.passivity`. On a plant whose true
parameters are theta, M s_dot + C s + Kd s = Y theta_tilde (theta_tilde = theta_hat - theta),
and V = 1/2 s^T M s + 1/2 theta_tilde^T Gamma^-1 theta_tilde has V_dot = -s^T Kd s <= 0: s
goes to zero (Barbalat), and with it e and e_dot; theta_hat stays bounded but need not reach
theta.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from robodyn.checks import as_float_array, check_bool, check_scalar, checked_vector, refused
from robodyn.control.base import Array, check_period, checked_memory, checked_protocol, joint_states
from robodyn.control.sliding import (
    SlidingLaw,
    finite_result,
    inertia_matrix,
    quadratic,
    sliding,
    true_parameters,
)

if TYPE_CHECKING:
    from robodyn.actuators.plant import Plant
    from robodyn.manipulator import Manipulator

#: Entries per body in ``arm.parameters()`` (m, m c, the inertia at the joint frame), and per
#: joint after them (damping, friction, armature).
_BODY, _JOINT = 10, 3


class SlotineLi(SlidingLaw):
    """Slotine-Li adaptive control (see the module). Its state is theta_hat, shape (p,), named
    by ``arm.parameter_names()``, starting at ``arm.parameters()`` of the arm it was built on
    (the nominal model) or at ``estimate``.

    With ``projection=True`` the law uses the estimate made physically consistent, P(theta_hat)
    (:meth:`consistent`): each body's 4 x 4 pseudo-inertia with its negative eigenvalues set to
    0 (so its mass is >= 0 and its inertia about the COM positive semi-definite and within the
    triangle inequality), damping, friction and armature clamped to >= 0; and the state's
    masses, damping, friction and armature stop at zero (the update is held there while it
    pushes on, like PID's anti-windup; a continuous state may pass zero by the last integrator
    step's increment). The Lyapunov argument of the module is the one without projection; with
    it, what is guaranteed is that the estimate the law uses is physical.

    Args:
        arm: the nominal model (an arm, or a plant: then tau is what its actuators add).
        reference: ``reference(t) -> (q_d, qd_d, qdd_d)``, or a set point of shape (n,).
        Lambda: the sliding surface's slope, scalar or shape (n,), [1/s].
        Kd: the damping on s, scalar or shape (n,), [N m s/rad] or [N s/m].
        Gamma: the adaptation gain, a scalar > 0, shape (p,) > 0 or (p, p) symmetric positive
            definite, [theta^2 / (N m rad)] per entry (each theta in its own units).
        estimate: the initial theta_hat, shape (p,); None: ``arm.parameters()``.
        projection: keep the estimate physically consistent (see above).
        period: None (continuous: theta_hat' integrated with the arm) or the sample period
            [s] of a digital law (the estimate steps by forward Euler at the samples).
    """

    def __init__(
        self,
        arm: Manipulator | Plant,
        reference: Any,
        Lambda: ArrayLike,
        Kd: ArrayLike,
        Gamma: ArrayLike,
        estimate: ArrayLike | None = None,
        *,
        projection: bool = False,
        period: float | None = None,
    ) -> None:
        super().__init__(arm, reference, Lambda, Kd)
        self.period = check_period(period)
        self.state_names = arm.parameter_names()
        self.state_size = p = len(self.state_names)
        self.Gamma = _adaptation_gain(Gamma, p)
        theta0 = arm.parameters() if estimate is None else estimate
        self.estimate = checked_vector(theta0, "estimate", p)
        self.projection = check_bool(projection, "projection")
        self._floor = _nonnegative_entries(arm.n)

    def initial_state(self, q0: Array, qd0: Array) -> Array:
        """theta_hat at the start, shape (p,), whatever the start (q0, qd0, shape (n,)).

        Raises:
            InputError: q0 or qd0 not finite or not of shape (n,).
        """
        checked_protocol(self, 0.0, q0, qd0)
        q0, _ = joint_states(self, q0, qd0, self.arm.n)
        if q0.ndim != 1:
            raise refused(
                "q0",
                f"shape ({self.arm.n},)",
                f"shape {q0.shape}",
                f"SlotineLi.initial_state takes one start, q0 and qd0 of shape ({self.arm.n},);"
                f" got shape {q0.shape}",
            )
        return np.array(self.estimate, dtype=np.float64)

    def evaluate(self, t: float, q: Any, qd: Any, z: Any, **kwargs: Any) -> tuple[Array, Array]:
        """(tau, theta_hat'), shapes (n,) and (p,) (or (B, n) and (B, p)), from one Y."""
        return self._both(t, q, qd, z)

    def _both(self, t: float, q: Any, qd: Any, z: Any) -> tuple[Array, Array]:
        q, qd, _, qd_r, qdd_r, s = sliding(self, t, q, qd)
        z = checked_memory(self, z, q)
        Y = self.arm.reference_regressor(q, qd, qd_r, qdd_r)
        theta = self.consistent(z) if self.projection else z
        tau = np.einsum("...ij,...j->...i", Y, theta) - self.Kd * s
        Yts = np.einsum("...ij,...i->...j", Y, s)
        zdot = -(Yts * self.Gamma if self.Gamma.ndim == 1 else Yts @ self.Gamma.T)
        if self.projection:
            held = self._floor & (z <= 0.0) & (zdot < 0.0)
            zdot = np.where(held, 0.0, zdot)
        tau, zdot = finite_result(self, t, tau, "torque"), np.asarray(zdot, dtype=np.float64)
        return tau, finite_result(self, t, zdot, "estimate's derivative")

    def output(self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any) -> Array:
        """tau = Y theta_hat - Kd s, shape (n,) or (B, n)."""
        return self._both(t, q, qd, z)[0]

    def derivative(self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any) -> Array:
        """theta_hat' = -Gamma Y^T s, shape (p,) or (B, p)."""
        return self._both(t, q, qd, z)[1]

    def update(self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any) -> Array:
        """theta_hat at the next sample of a sampled run, z + period theta_hat' (forward Euler),
        shape (p,) or (B, p).

        Raises:
            InputError: ``period`` is None (a run's ``control_dt`` does not reach the update:
                build it with ``period=control_dt``), or bad states or z.
        """
        if self.period is None:
            raise refused(
                "period",
                "the sample period [s]",
                "None",
                "SlotineLi sampled (control_dt=) updates its estimate by z + period "
                "theta_hat', and its period is None: the estimate would stay at its start; "
                "build it with its sample period: SlotineLi(..., period=control_dt)",
            )
        zdot = self._both(t, q, qd, z)[1]  # z checked there
        return np.asarray(np.asarray(z, dtype=np.float64) + self.period * zdot, dtype=np.float64)

    def consistent(self, theta: Any) -> Array:
        """P(theta), the physically consistent parameters nearest in the sense of the class
        docstring (shape (p,) or (B, p))."""
        theta = as_float_array(theta, "theta")
        if theta.ndim == 2:
            rows = [self.consistent(row) for row in theta]
            return np.array(rows).reshape(len(theta), self.state_size)
        theta = checked_vector(theta, "theta", self.state_size)
        n = self.arm.n
        bodies = [_consistent_body(theta[_BODY * i : _BODY * (i + 1)]) for i in range(n)]
        joint = np.maximum(theta[_BODY * n :], 0.0)
        return np.concatenate([*bodies, joint])

    def lyapunov(self, t: float, q: Any, qd: Any, z: Any, parameters: Any = None) -> Array:
        """V = 1/2 s^T M s + 1/2 theta_tilde^T Gamma^-1 theta_tilde, theta_tilde = z - theta,
        M that of the true parameters theta (float, or shape (B,) for stacked states).

        Args:
            z: theta_hat, shape (p,) or (B, p).
            parameters: the true parameters theta, shape (p,) (the plant's ``.parameters()``).

        Raises:
            InputError: parameters missing or not of shape (p,).
        """
        if parameters is None:
            raise refused(
                "parameters",
                f"shape ({self.state_size},)",
                "None",
                "SlotineLi.lyapunov needs the true parameters (parameters=plant.parameters(), "
                f"shape ({self.state_size},)): its V measures the estimate's error",
            )
        check_scalar(t, "t", what="time", maximum=1e9)
        theta = true_parameters(self.arm, parameters)
        q, qd, _, _, _, s = sliding(self, t, q, qd)
        z = checked_memory(self, z, q)
        M = inertia_matrix(self.arm, q, theta)
        tilde = z - theta
        scaled = (
            tilde / self.Gamma if self.Gamma.ndim == 1 else np.linalg.solve(self.Gamma, tilde.T).T
        )
        V = quadratic(s, M) + 0.5 * np.sum(tilde * scaled, axis=-1)
        return finite_result(self, t, V, "Lyapunov function")

    def payload_mass(self, z: Any) -> Array:
        """The payload mass [kg] the estimate z (theta_hat, shape (p,) or (B, p)) has added to
        the tool body: its mass minus the nominal model's (float, or shape (B,)). The tool body
        is the one ``arm.with_payload`` loads: the body the tool frame is fixed to (panda's
        link7, not the fingers after it in ``arm.parameter_names()``). A run's estimate at its
        end: ``law.payload_mass(traj.controller_state[-1])``."""
        z = as_float_array(z, "z")
        if z.shape[-1:] != (self.state_size,) or z.ndim > 2:
            raise refused(
                "z",
                f"shape ({self.state_size},) or (B, {self.state_size})",
                f"shape {z.shape}",
                f"z must be theta_hat of shape ({self.state_size},) or (B, {self.state_size});"
                f" got shape {z.shape}",
            )
        if not np.isfinite(z).all():
            raise refused(
                "z",
                "finite values",
                "NaN or infinity",
                "z must be a finite theta_hat; got NaN or infinity",
            )
        model = self.arm.model
        body = model.frames[self.arm.frame_index(None)].parentJoint - 1  # joint 0: the world
        tool = _BODY * body  # the body's mass is its first inertial parameter
        return np.asarray(z[..., tool] - self.arm.parameters()[tool], dtype=np.float64)


def _adaptation_gain(Gamma: ArrayLike, p: int) -> Array:
    """Gamma as shape (p,) (diagonal) or (p, p) (symmetric positive definite).

    Raises:
        InputError: another shape, not finite, not positive (definite) or not symmetric.
    """
    value = as_float_array(Gamma, "Gamma")
    if value.ndim == 0:
        value = np.full(p, float(value))
    if value.shape not in ((p,), (p, p)) or not np.isfinite(value).all():
        raise refused(
            "Gamma",
            f"scalar, ({p},) or ({p}, {p})",
            f"shape {value.shape}",
            f"Gamma must be a finite scalar, shape ({p},) or ({p}, {p}); got shape {value.shape}"
            f"{'' if np.isfinite(value).all() else ' with NaN or infinity'}",
        )
    if value.ndim == 1:
        definite = bool((value > 0).all())
    else:
        symmetric = np.allclose(value, value.T, rtol=1e-12, atol=1e-12 * np.abs(value).max())
        definite = symmetric and bool((np.linalg.eigvalsh(value) > 0).all())
    if not definite:
        raise refused(
            "Gamma",
            "positive definite",
            "not positive definite",
            "Gamma must be positive definite (a scalar > 0, entries > 0, or a symmetric "
            "matrix with eigenvalues > 0): the adaptation would diverge otherwise",
        )
    return value


def _nonnegative_entries(n: int) -> Array:
    """Which entries of theta must stay >= 0: each body's mass, and every joint parameter."""
    floor = np.zeros(_BODY * n + _JOINT * n, dtype=bool)
    floor[: _BODY * n : _BODY] = True
    floor[_BODY * n :] = True
    return floor


def _consistent_body(pi: Array) -> Array:
    """One body's (m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz at its frame) made physically
    consistent: its pseudo-inertia J = [[S, m c], [m c^T, m]] (S = tr(I)/2 1 - I, the second
    moment of its mass at its frame) with negative eigenvalues set to 0. J >= 0 holds exactly
    for the parameters of a real body (m >= 0, inertia about the COM positive semi-definite
    and satisfying the triangle inequality; Wensing, Kim and Slotine 2017), and the clamp is
    the nearest such J in the Frobenius norm, continuous in pi (no division by m)."""
    xx, xy, yy, xz, yz, zz = pi[4:]
    inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    J = np.zeros((4, 4))
    J[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    J[:3, 3] = J[3, :3] = pi[1:4]
    J[3, 3] = pi[0]
    w, V = np.linalg.eigh(J)
    J = (V * np.maximum(w, 0.0)) @ V.T
    S = J[:3, :3]
    inertia = np.trace(S) * np.eye(3) - S
    return np.array(
        [
            J[3, 3],
            *J[:3, 3],
            inertia[0, 0],
            inertia[0, 1],
            inertia[1, 1],
            inertia[0, 2],
            inertia[1, 2],
            inertia[2, 2],
        ]
    )
