"""State-variable forms of the arm dynamics (Lewis, Dawson & Abdallah, section 2.4).

With the state x = [q; qd], shape (2n,), and the input u = tau, shape (n,):

    xdot = f(x) + g(x) u,   f = [qd; -M^-1 (V + F + G)],   g = [0; M^-1]

The Hamiltonian form uses the generalized momentum p = M(q) qd:

    H(q, p) = p^T M^-1 p / 2 + P(q),   qdot = dH/dp = M^-1 p,
    pdot = -dH/dq + tau - F(qdot) = C(q, qdot)^T qdot - G(q) + tau - F(qdot)

(the last equality because Mdot = C + C^T for the Christoffel-symbol C; no finite differences).
The Manipulator's methods ``state_space``, ``linearize``, ``momentum``, ``hamiltonian`` and
``hamiltonian_dynamics`` delegate here.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from robodyn.checks import as_float_array, refused
from robodyn.errors import SingularInertiaError

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator

Array = NDArray[np.float64]


def split_state(arm: Manipulator, x: ArrayLike) -> tuple[Array, Array]:
    """(q, qd) from x = [q; qd], shape (2n,).

    Raises:
        InputError: x is not a finite vector of shape (2n,).
    """
    x = x if isinstance(x, np.ndarray) and x.dtype == np.float64 else as_float_array(x, "x")
    if x.shape != (2 * arm.n,):
        raise refused(
            "x",
            f"shape ({2 * arm.n},)",
            f"shape {x.shape}",
            f"x has shape {x.shape}, expected ({2 * arm.n},) = [q; qd] for {arm.name}",
        )
    return arm.joints.vector(x[: arm.n], "q"), arm.joints.vector(x[arm.n :], "qd")


def inverse_inertia(arm: Manipulator, q: ArrayLike) -> Array:
    """M(q)^-1, shape (n, n), symmetric.

    Raises:
        SingularInertiaError: M(q) is singular.
    """
    config = arm.joints.config(q, "q")
    Minv = pin.computeMinverse(arm.model, arm.data, config).reshape(arm.n, arm.n)
    Minv = np.triu(Minv) + np.triu(Minv, 1).T  # Pinocchio fills the upper triangle
    if not np.isfinite(Minv).all():
        raise SingularInertiaError.at(arm.name, q)
    return np.asarray(Minv, dtype=np.float64)


def state_space(arm: Manipulator, x: ArrayLike) -> tuple[Array, Array]:
    """(f, g) with xdot = f + g @ u: f shape (2n,), g shape (2n, n); friction is in f."""
    q, qd = split_state(arm, x)
    n = arm.n
    f = np.concatenate([qd, arm.forward_dynamics(q, qd, np.zeros(n))])
    g = np.vstack([np.zeros((n, n)), inverse_inertia(arm, q)])
    return f, g


def linearize(
    arm: Manipulator, q0: ArrayLike, qd0: ArrayLike | None = None, u0: ArrayLike | None = None
) -> tuple[Array, Array]:
    """(A, B), shapes (2n, 2n) and (2n, n): d(xdot) = A dx + B du about (q0, qd0, u0).

    From Pinocchio's analytic ABA derivatives; viscous friction enters A, Coulomb friction
    (constant away from qd = 0) does not.

    Args:
        q0: joint positions, shape (n,).
        qd0: joint velocities, shape (n,); default 0.
        u0: joint torques, shape (n,); default the torque holding the state, ID(q0, qd0, 0),
            so that (q0, qd0) is an equilibrium when qd0 = 0.
    """
    n = arm.n
    qd0 = np.zeros(n) if qd0 is None else arm.joints.vector(qd0, "qd0")
    u0 = arm.inverse_dynamics(q0, qd0, np.zeros(n)) if u0 is None else arm.joints.vector(u0, "u0")
    config = arm.joints.config(q0, "q0")
    tau = u0 - arm.F(qd0)
    dqdd_dq, dqdd_dqd, Minv = pin.computeABADerivatives(arm.model, arm.data, config, qd0, tau)
    dqdd_dq, dqdd_dqd, Minv = (np.array(m).reshape(n, n) for m in (dqdd_dq, dqdd_dqd, Minv))
    if not (np.isfinite(dqdd_dq).all() and np.isfinite(Minv).all()):
        raise SingularInertiaError.at(arm.name, q0)
    Minv = np.triu(Minv) + np.triu(Minv, 1).T
    dqdd_dqd = dqdd_dqd - Minv * arm.damping  # d/dqd of -M^-1 (damping * qd)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [dqdd_dq, dqdd_dqd]])
    B = np.vstack([np.zeros((n, n)), Minv])
    return A, B


def momentum(arm: Manipulator, q: ArrayLike, qd: ArrayLike) -> Array:
    """Generalized momentum p = M(q) qd, shape (n,)."""
    return arm.M(q) @ arm.joints.vector(qd, "qd")


def hamiltonian(arm: Manipulator, q: ArrayLike, p: ArrayLike) -> float:
    """H(q, p) = p^T M^-1 p / 2 + P(q), [J].

    Raises:
        SingularInertiaError: M(q) is singular.
    """
    p = arm.joints.vector(p, "p")
    return 0.5 * float(p @ (inverse_inertia(arm, q) @ p)) + float(arm.potential_energy(q))


def hamiltonian_dynamics(
    arm: Manipulator, q: ArrayLike, p: ArrayLike, tau: ArrayLike
) -> tuple[Array, Array]:
    """(qdot, pdot), each shape (n,): qdot = M^-1 p, pdot = -dH/dq + tau - F(qdot)."""
    p = arm.joints.vector(p, "p")
    tau = arm.joints.vector(tau, "tau")
    qdot = inverse_inertia(arm, q) @ p
    pdot = arm.C(q, qdot).T @ qdot - arm.G(q) + tau - arm.F(qdot)
    return qdot, pdot
