"""State-variable forms: f + g u, linearization, the Hamiltonian form."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_state

import robodyn as rd


def test_state_space_reproduces_forward_dynamics(arm, rng):
    for _ in range(10):
        q, qd, u = random_state(arm, rng)
        f, g = arm.state_space(np.concatenate([q, qd]))
        assert f.shape == (2 * arm.n,) and g.shape == (2 * arm.n, arm.n)
        xdot = f + g @ u
        np.testing.assert_allclose(xdot[: arm.n], qd)
        np.testing.assert_allclose(xdot[arm.n :], arm.forward_dynamics(q, qd, u), atol=1e-9)


def test_input_matrix_is_the_inverse_inertia(arm, rng):
    q, qd, _ = random_state(arm, rng)
    _, g = arm.state_space(np.concatenate([q, qd]))
    np.testing.assert_allclose(g[arm.n :] @ arm.M(q), np.eye(arm.n), atol=1e-9)
    np.testing.assert_array_equal(g[: arm.n], 0.0)


def _xdot(arm, x, u):
    f, g = arm.state_space(x)
    return f + g @ u


def test_linearization_agrees_with_finite_differences(arm, rng):
    _check_linearization(arm, rng)


@pytest.mark.parametrize(
    "damping, friction", [([0.3, 0.1], 0.0), (0.0, [0.2, 0.5]), ([0.3, 0.1], [0.2, 0.5])]
)
def test_linearization_with_viscous_and_coulomb_friction_agrees_with_finite_differences(
    rng, damping, friction
):
    """Away from qd = 0 Coulomb friction is constant (its derivative is zero) and viscous
    friction linear: finite differences of xdot see both."""
    arm = rd.arms.elbow(damping=damping, friction=friction)
    assert arm.F([1.0, -1.0]).any()
    _check_linearization(arm, rng)


def _check_linearization(arm, rng):
    q, qd, u = random_state(arm, rng)
    qd = np.where(np.abs(qd) < 0.1, 0.5, qd)  # keep sign(qd) fixed within the differences
    x = np.concatenate([q, qd])
    A, B = arm.linearize(q, qd, u)
    h = 1e-6
    A_fd = np.column_stack(
        [(_xdot(arm, x + h * e, u) - _xdot(arm, x - h * e, u)) / (2 * h) for e in np.eye(2 * arm.n)]
    )
    B_fd = np.column_stack(
        [(_xdot(arm, x, u + h * e) - _xdot(arm, x, u - h * e)) / (2 * h) for e in np.eye(arm.n)]
    )
    scale = 1 + np.abs(A_fd).max()
    np.testing.assert_allclose(A, A_fd, atol=1e-5 * scale)
    np.testing.assert_allclose(B, B_fd, atol=1e-5 * (1 + np.abs(B_fd).max()))


def test_linearization_defaults_to_the_holding_torque():
    arm = rd.arms.elbow()
    q0 = np.array([0.4, -0.3])
    A, B = arm.linearize(q0)
    A_explicit, _ = arm.linearize(q0, np.zeros(2), arm.G(q0))
    np.testing.assert_allclose(A, A_explicit)
    f, _ = arm.state_space(np.concatenate([q0, [0, 0]]))
    np.testing.assert_allclose(f[2:] + (B[2:] @ arm.G(q0)), 0.0, atol=1e-12)  # an equilibrium


def test_linearized_hanging_pendulum_oscillates_at_its_natural_frequency():
    """The elbow arm hanging straight down, linearized: its slowest mode is a double
    pendulum's, omega^2 = (g / a) (2 - sqrt 2) for equal masses and lengths."""
    arm = rd.arms.elbow()
    A, _ = arm.linearize([-np.pi / 2, 0.0])
    omega = np.sort(np.abs(np.linalg.eigvals(A).imag))
    np.testing.assert_allclose(omega[0] ** 2, 9.81 * (2 - np.sqrt(2)), rtol=1e-9)
    np.testing.assert_allclose(omega[-1] ** 2, 9.81 * (2 + np.sqrt(2)), rtol=1e-9)


def test_momentum_and_hamiltonian_are_m_qd_and_t_plus_p(arm, rng):
    for _ in range(5):
        q, qd, _ = random_state(arm, rng)
        p = arm.momentum(q, qd)
        np.testing.assert_allclose(p, arm.M(q) @ qd)
        expected = arm.kinetic_energy(q, qd) + arm.potential_energy(q)
        assert arm.hamiltonian(q, p) == pytest.approx(expected, rel=1e-10, abs=1e-10)


def test_hamiltonian_dynamics_agree_with_the_lagrangian_form(arm, rng):
    h = 1e-6
    for _ in range(5):
        q, qd, tau = random_state(arm, rng)
        p = arm.momentum(q, qd)
        qdot, pdot = arm.hamiltonian_dynamics(q, p, tau)
        np.testing.assert_allclose(qdot, qd, atol=1e-9)
        # pdot = d/dt (M qd) along the Lagrangian motion qdd = FD(q, qd, tau)
        qdd = arm.forward_dynamics(q, qd, tau)
        p_plus = arm.momentum(q + h * qd, qd + h * qdd)
        p_minus = arm.momentum(q - h * qd, qd - h * qdd)
        np.testing.assert_allclose(
            pdot, (p_plus - p_minus) / (2 * h), atol=1e-5 * (1 + np.abs(pdot).max())
        )


def test_hamiltonian_dynamics_are_the_gradients_of_h(arm, rng):
    h = 1e-6
    q, qd, _ = random_state(arm, rng)
    p = arm.momentum(q, qd)
    zero = np.zeros(arm.n)
    qdot, pdot = arm.hamiltonian_dynamics(q, p, zero)
    dH_dq = [
        (arm.hamiltonian(q + h * e, p) - arm.hamiltonian(q - h * e, p)) / (2 * h)
        for e in np.eye(arm.n)
    ]
    dH_dp = [
        (arm.hamiltonian(q, p + h * e) - arm.hamiltonian(q, p - h * e)) / (2 * h)
        for e in np.eye(arm.n)
    ]
    np.testing.assert_allclose(qdot, dH_dp, atol=1e-6 * (1 + np.abs(qdot).max()))
    np.testing.assert_allclose(
        pdot, -np.array(dH_dq) - arm.F(qdot), atol=1e-5 * (1 + np.abs(pdot).max())
    )


def test_state_must_have_2n_entries():
    with pytest.raises(rd.InputError, match=r"x has shape \(3,\), expected \(4,\) = \[q; qd\]"):
        rd.arms.elbow().state_space([0.0, 0.0, 0.0])


def test_state_space_rejects_a_singular_inertia():
    with pytest.raises(rd.SingularInertiaError, match="singular"):
        rd.arms.polar().state_space([0.3, 0.0, 0.0, 0.0])


def test_linearize_rejects_a_singular_inertia():
    with pytest.raises(rd.SingularInertiaError, match="singular"):
        rd.arms.polar().linearize([0.3, 0.0])


def test_the_hamiltonian_at_a_singular_inertia_is_a_singular_inertia_error():
    polar = rd.arms.polar()
    for call in (
        lambda: polar.hamiltonian([0.3, 0.0], [1.0, 0.0]),
        lambda: polar.hamiltonian_dynamics([0.3, 0.0], [1.0, 0.0], [0.0, 0.0]),
        lambda: polar.state_space([0.3, 0.0, 0.0, 0.0]),
    ):
        with pytest.raises(rd.SingularInertiaError, match="M\\(q\\) of polar is singular"):
            call()


def test_the_hamiltonian_equals_the_energy_and_its_flow_the_dynamics(arm, rng):
    q, qd, tau = random_state(arm, rng)
    p = arm.momentum(q, qd)
    assert arm.hamiltonian(q, p) == pytest.approx(
        arm.kinetic_energy(q, qd) + arm.potential_energy(q), rel=1e-10, abs=1e-12
    )
    qdot, pdot = arm.hamiltonian_dynamics(q, p, tau)
    np.testing.assert_allclose(qdot, qd, atol=1e-9 * (1 + np.abs(qd).max()))
