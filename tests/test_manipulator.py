"""Manipulator: identities of the dynamics on seeded random states, friction, outputs, errors."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_state

import robodyn as rd

SAMPLES = 20


def _mdot(arm, q, qd, h=1e-6):
    """dM/dt along qd by central differences."""
    return (arm.M(q + h * qd) - arm.M(q - h * qd)) / (2 * h)


def test_mass_matrix_is_symmetric_positive_definite(arm, rng):
    for _ in range(SAMPLES):
        q, _, _ = random_state(arm, rng)
        M = arm.M(q)
        assert M.shape == (arm.n, arm.n)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0


def _energy_gradient(energy, q, h=1e-6):
    """dE/dq by central differences."""
    return np.array([(energy(q + h * e) - energy(q - h * e)) / (2 * h) for e in np.eye(len(q))])


def _lagrangian_velocity_terms(arm, q, qd):
    """V from the kinetic energy alone (Lagrange): d/dt(dT/dqd) - dT/dq at qdd = 0, that is
    Mdot qd - dT/dq, with Mdot and dT/dq by finite differences of M and T."""
    return _mdot(arm, q, qd) @ qd - _energy_gradient(lambda x: arm.kinetic_energy(x, qd), q)


def test_inverse_dynamics_at_rest_is_the_gradient_of_the_potential_energy(arm, rng):
    zero = np.zeros(arm.n)
    for _ in range(SAMPLES):
        q, _, _ = random_state(arm, rng)
        G = _energy_gradient(arm.potential_energy, q)
        scale = 1 + np.abs(G).max()
        np.testing.assert_allclose(arm.inverse_dynamics(q, zero, zero), G, atol=1e-6 * scale)
        np.testing.assert_allclose(arm.G(q), G, atol=1e-6 * scale)


def test_coriolis_vector_is_lagranges_velocity_terms_of_the_kinetic_energy(arm, rng):
    for _ in range(SAMPLES):
        q, qd, _ = random_state(arm, rng)
        expected = _lagrangian_velocity_terms(arm, q, qd)
        scale = 1 + np.abs(expected).max() + np.abs(arm.M(q)).max() * (qd @ qd)
        np.testing.assert_allclose(arm.V(q, qd), expected, atol=1e-6 * scale)


def test_coriolis_matrix_reproduces_the_coriolis_vector(arm, rng):
    for _ in range(SAMPLES):
        q, qd, _ = random_state(arm, rng)
        np.testing.assert_allclose(arm.C(q, qd) @ qd, arm.V(q, qd), atol=1e-10)


def test_mdot_minus_two_c_is_skew_symmetric(arm, rng):
    for _ in range(SAMPLES):
        q, qd, _ = random_state(arm, rng)
        S = _mdot(arm, q, qd) - 2 * arm.C(q, qd)
        scale = 1.0 + np.abs(arm.C(q, qd)).max()
        assert abs(qd @ S @ qd) < 1e-6 * scale * (qd @ qd)
        np.testing.assert_allclose(S + S.T, 0.0, atol=1e-6 * scale)


def test_forward_dynamics_inverts_inverse_dynamics(arm, rng):
    for _ in range(SAMPLES):
        q, qd, qdd = random_state(arm, rng)
        tau = arm.inverse_dynamics(q, qd, qdd)
        np.testing.assert_allclose(arm.forward_dynamics(q, qd, tau), qdd, atol=1e-8)


def test_inverse_dynamics_is_lagranges_equation_of_the_energies(arm, rng):
    """RNEA against M qdd + (Mdot qd - dT/dq) + dP/dq + F, every term from the energies (CRBA,
    kinetic and potential energy) and friction from the URDF's <dynamics> tags."""
    tags = {j.name: j for j in arm.parsed_urdf.joints}
    damping = np.array([tags[name].damping for name in arm.joint_names])
    coulomb = np.array([tags[name].friction for name in arm.joint_names])
    for _ in range(5):
        q, qd, qdd = random_state(arm, rng)
        expected = (
            arm.M(q) @ qdd
            + _lagrangian_velocity_terms(arm, q, qd)
            + _energy_gradient(arm.potential_energy, q)
            + damping * qd
            + coulomb * np.sign(qd)
        )
        scale = 1 + np.abs(expected).max() + np.abs(arm.M(q)).max() * (1 + qd @ qd)
        np.testing.assert_allclose(
            arm.inverse_dynamics(q, qd, qdd), expected, atol=1e-6 * scale, rtol=0
        )


@pytest.mark.parametrize("name", ["polar", "elbow", "cylindrical"])
def test_textbook_inverse_dynamics_is_the_books_closed_form(name, rng):
    """RNEA on the textbook arms against M, V, G of robodyn.symbolic.textbook (Lagrange on
    the book's energies), with friction from the arm's constructor arguments."""
    from closed_forms import closed_form

    damping, coulomb = [0.3, 0.2, 0.1][: {"cylindrical": 3}.get(name, 2)], 0.25
    arm = getattr(rd.arms, name)(damping=damping, friction=coulomb)
    M, _, V, G, _, _ = closed_form(name)
    params = {"polar": (1.0, 9.81), "elbow": (1.0, 1.0, 1.0, 1.0, 9.81)}.get(
        name, (1.0, 1.0, 1.0, 9.81)
    )
    for _ in range(SAMPLES):
        q, qd, qdd = random_state(arm, rng)
        expected = (
            np.array(M(q, qd, params), dtype=float) @ qdd
            + np.ravel(V(q, qd, params))
            + np.ravel(G(q, qd, params))
            + np.array(damping) * qd
            + coulomb * np.sign(qd)
        )
        np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qdd), expected, atol=1e-9)


def test_kinetic_energy_is_half_qd_m_qd_and_potential_energy_gradient_is_g(arm, rng):
    h = 1e-6
    for _ in range(5):
        q, qd, _ = random_state(arm, rng)
        assert arm.kinetic_energy(q, qd) == pytest.approx(0.5 * qd @ arm.M(q) @ qd, rel=1e-12)
        grad = [
            (arm.potential_energy(q + h * e) - arm.potential_energy(q - h * e)) / (2 * h)
            for e in np.eye(arm.n)
        ]
        np.testing.assert_allclose(grad, arm.G(q), atol=1e-6 * (1 + np.abs(arm.G(q)).max()))


def test_outputs_are_fresh_float64_arrays(arm, rng):
    q, qd, qdd = random_state(arm, rng)
    calls = {
        "M": lambda x: arm.M(x),
        "V": lambda x: arm.V(x, qd),
        "C": lambda x: arm.C(x, qd),
        "G": lambda x: arm.G(x),
        "ID": lambda x: arm.inverse_dynamics(x, qd, qdd),
        "FD": lambda x: arm.forward_dynamics(x, qd, qdd),
    }
    for name, call in calls.items():
        first = call(q)
        kept = first.copy()
        call(q + 0.1)
        assert first.dtype == np.float64, name
        np.testing.assert_array_equal(first, kept, err_msg=f"{name} handed out a shared buffer")
    assert arm.F(qd).dtype == np.float64


def test_inputs_are_not_modified(arm, rng):
    q, qd, qdd = random_state(arm, rng)
    before = [x.copy() for x in (q, qd, qdd)]
    arm.inverse_dynamics(q, qd, qdd)
    arm.forward_dynamics(q, qd, qdd)
    arm.F(qd)
    for x, y in zip((q, qd, qdd), before):
        np.testing.assert_array_equal(x, y)


def test_vectors_may_be_lists_tuples_or_int_arrays():
    arm = rd.arms.elbow()
    expected = arm.M(np.array([1.0, 0.0]))
    for q in (
        [1, 0],
        (1.0, 0.0),
        np.array([1, 0]),
        np.array([1.0, 0.0], dtype=np.float32),
        np.array([1.0, 9.0, 0.0])[::2],
    ):
        np.testing.assert_allclose(arm.M(q), expected)


# --- friction -------------------------------------------------------------------------------


def test_friction_is_viscous_plus_coulomb_from_the_urdf():
    arm = rd.arms.elbow(damping=[0.5, 0.2], friction=[1.0, 0.3])
    np.testing.assert_allclose(arm.F([2.0, -3.0]), [0.5 * 2 + 1.0, -0.2 * 3 - 0.3])


def test_friction_at_rest_is_zero():
    arm = rd.arms.elbow(damping=0.5, friction=1.0)
    np.testing.assert_array_equal(arm.F([0.0, 0.0]), [0.0, 0.0])
    np.testing.assert_allclose(arm.F([0.0, 1e-9]), [0.0, 1.0 + 0.5e-9])


def test_friction_enters_inverse_and_forward_dynamics(rng):
    """The torque a rough arm needs beyond a smooth one is the constructor's damping and
    Coulomb friction; its forward dynamics gives qdd = M^-1 (tau - the smooth arm's tau) with
    M from CRBA, not from ID."""
    damping, coulomb = np.array([0.4, 0.1]), np.array([0.2, 0.7])
    rough = rd.arms.polar(damping=damping, friction=coulomb)
    smooth = rd.arms.polar()
    for _ in range(10):
        q, qd, qdd = random_state(rough, rng)
        tau = rough.inverse_dynamics(q, qd, qdd)
        friction = damping * qd + coulomb * np.sign(qd)
        np.testing.assert_allclose(tau - smooth.inverse_dynamics(q, qd, qdd), friction)
        bias = smooth.inverse_dynamics(q, qd, np.zeros(2))
        expected = np.linalg.solve(smooth.M(q), tau - friction - bias)
        np.testing.assert_allclose(rough.forward_dynamics(q, qd, tau), expected, atol=1e-9)


def test_friction_dissipates(rng):
    arm = rd.arms.cylindrical(damping=0.3, friction=0.2)
    for _ in range(10):
        qd = rng.standard_normal(3)
        assert qd @ arm.F(qd) > 0


def test_panda_friction_comes_from_its_urdf_dynamics_tags():
    from lxml import etree

    arm = rd.load("panda")
    root = etree.fromstring(arm.urdf.encode())
    damping = {
        j.get("name"): float(j.find("dynamics").get("damping", 0))
        for j in root.iter("joint")
        if j.find("dynamics") is not None
    }
    np.testing.assert_array_equal(arm.damping, [damping[name] for name in arm.joint_names])
    assert arm.damping.any()


# --- continuous joints ----------------------------------------------------------------------


def test_continuous_joint_takes_its_angle():
    arm = rd.load("double_pendulum_continuous")
    assert arm.joint_types == ["continuous", "continuous"]
    assert arm.model.nq == 4 and arm.n == 2
    q = np.array([0.3, -1.2])
    np.testing.assert_allclose(arm.from_pinocchio(arm.to_pinocchio(q)), q)
    np.testing.assert_allclose(arm.M(q), arm.M(q + 2 * np.pi), atol=1e-12)
    lower, upper = arm.position_limits
    assert np.isinf(lower).all() and np.isinf(upper).all()


# --- errors ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def ur5():
    return rd.load("ur5")


def test_mass_matrix_rejects_q_of_wrong_length(ur5):
    with pytest.raises(
        rd.InputError,
        match=r"q has shape \(5,\), expected shape \(6,\) for ur5 "
        r"\(joints: shoulder_pan_joint",
    ):
        ur5.M(np.zeros(5))


def test_column_vectors_are_rejected_with_the_expected_shape(ur5):
    with pytest.raises(rd.InputError, match=r"qd has shape \(6, 1\), expected shape \(6,\)"):
        ur5.V(np.zeros(6), np.zeros((6, 1)))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_inputs_are_rejected_naming_the_joint(ur5, bad):
    qd = np.zeros(6)
    qd[2] = bad
    with pytest.raises(rd.InputError, match="qd holds NaN or infinity at joint elbow_joint"):
        ur5.inverse_dynamics(np.zeros(6), qd, np.zeros(6))


def test_large_inputs_below_the_bound_are_accepted_and_finite(ur5):
    q = np.full(6, 1e40)
    assert np.isfinite(ur5.G(q)).all() and np.isfinite(ur5.V(q, q)).all()


@pytest.mark.parametrize("big", [1e200, 1e308, 10**400])
def test_inputs_that_would_overflow_are_an_input_error_naming_them(big):
    polar = rd.arms.polar()
    with pytest.raises(
        rd.InputError, match="qd (= .* is too large .*norm <= 1e\\+50|holds a number too large)"
    ):
        polar.V([0.3, 1.0], [0.0, big])
    with pytest.raises(rd.InputError, match="q (= .* is too large|holds a number too large)"):
        polar.M([0.3, big])


@pytest.mark.parametrize("bad", [["a"] * 6, "abcdef", [1j] * 6, None, [[1, 2], [3]], object()])
def test_non_numbers_are_rejected(ur5, bad):
    with pytest.raises(rd.InputError, match="q (must hold real numbers|has)"):
        ur5.G(bad)


def test_tau_of_wrong_length_is_named(ur5):
    with pytest.raises(rd.InputError, match="tau has shape"):
        ur5.forward_dynamics(np.zeros(6), np.zeros(6), np.zeros(7))


def test_input_error_keeps_the_offending_values(ur5):
    with pytest.raises(rd.InputError) as info:
        ur5.M([0.0] * 3)
    assert (info.value.argument, info.value.expected, info.value.got) == (
        "q",
        "shape (6,)",
        "shape (3,)",
    )


def test_forward_dynamics_rejects_a_singular_mass_matrix():
    arm = rd.arms.polar()
    with pytest.raises(rd.SingularInertiaError, match=r"M\(q\) of polar is singular at q"):
        arm.forward_dynamics([0.3, 0.0], [0.0, 0.0], [0.0, 0.0])


def test_singular_error_keeps_q():
    with pytest.raises(rd.SingularInertiaError) as info:
        rd.arms.polar().forward_dynamics([0.3, 0.0], [0.0, 0.0], [0.0, 0.0])
    np.testing.assert_array_equal(info.value.q, [0.3, 0.0])


def test_from_pinocchio_rejects_wrong_length():
    arm = rd.load("double_pendulum_continuous")
    with pytest.raises(
        rd.InputError, match=r"config has shape \(2,\), expected finite numbers of shape \(4,\)"
    ):
        arm.from_pinocchio([0.0, 0.0])


def test_gravity_must_be_finite_and_non_negative():
    with pytest.raises(rd.InputError, match="gravity must be a finite number >= 0"):
        rd.load("elbow", gravity=float("nan"))


def test_repr_names_the_robot_and_its_joints(ur5):
    assert repr(ur5).startswith("Manipulator('ur5', n=6, joints=['shoulder_pan_joint'")


def test_a_one_joint_arm_keeps_matrix_shapes():
    arm = rd.from_urdf_string(
        '<robot name="one"><link name="base"/><link name="l"><inertial><mass value="1"/>'
        '<origin xyz="0.5 0 0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>'
        '</inertial></link><joint name="j" type="revolute"><parent link="base"/>'
        '<child link="l"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    q = np.array([0.3])
    assert arm.M(q).shape == (1, 1) and arm.C(q, q).shape == (1, 1)
    assert arm.V(q, q).shape == arm.G(q).shape == arm.F(q).shape == (1,)
    assert arm.regressor(q, q, q).shape == (1, 13)
    np.testing.assert_allclose(arm.M(q), [[0.25]])


@pytest.mark.parametrize(
    ("damping", "coulomb"),
    [
        ([0.0, 0.0], [0.0, 0.0]),
        ([0.3, 0.0], [0.0, 0.0]),
        ([0.0, 0.0], [0.0, 0.2]),
        ([0.3, 0.1], [0.5, 0.2]),
    ],
)
def test_friction_is_viscous_plus_coulomb_in_f_id_fd_and_rows(damping, coulomb, rng):
    """F = damping qd + coulomb sign(qd), and what ID adds to the frictionless arm's torque."""
    plain = rd.arms.elbow()
    arm = plain.with_joint_dynamics(damping=damping, friction=coulomb)
    Q, QD, QDD = (rng.uniform(-1, 1, (5, 2)) for _ in range(3))
    QD[0, 1] = 0.0  # sign(0) = 0
    expected = np.array(damping) * QD + np.array(coulomb) * np.sign(QD)
    np.testing.assert_array_equal(arm.F(QD), expected)
    for q, qd, qdd, F in zip(Q, QD, QDD, expected):
        np.testing.assert_array_equal(arm.F(qd), F)
        tau = arm.inverse_dynamics(q, qd, qdd)
        np.testing.assert_allclose(tau - plain.inverse_dynamics(q, qd, qdd), F, atol=1e-12)
        np.testing.assert_allclose(arm.forward_dynamics(q, qd, tau), qdd, atol=1e-9)
    np.testing.assert_allclose(
        arm.inverse_dynamics(Q, QD, QDD) - plain.inverse_dynamics(Q, QD, QDD), expected, atol=1e-12
    )
