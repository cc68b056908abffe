"""A plant is the Manipulator of its mechanical part: the arm's methods with the actuators'
inertia and damping, stacked rows alike; and its own actuator members, checked and unchecked."""

from __future__ import annotations

import math

import numpy as np
import pytest

import robodyn as rd
from robodyn.actuators import DCMotor, Plant

MOTOR = dict(Km=0.05, Kb=0.05, R=2.0, Jm=2e-5, Bm=1e-5, gear=10.0)


def _plant() -> Plant:
    return rd.actuated(rd.arms.elbow(), [DCMotor(**MOTOR, L=1e-3), DCMotor(**MOTOR)])


def test_a_plant_is_the_manipulator_of_its_mechanical_part(rng):
    """M gains the reflected rotor inertias gear^2 Jm on its diagonal, F the motors' damping
    (gear^2 Bm, plus the back-EMF gear^2 Km Kb / R without inductance); the rest is the arm's."""
    plant, arm = _plant(), rd.arms.elbow()
    g, Km, Kb, R = MOTOR["gear"], MOTOR["Km"], MOTOR["Kb"], MOTOR["R"]
    reflected = g**2 * MOTOR["Jm"]
    damping = g**2 * MOTOR["Bm"] + np.array([0.0, g**2 * Km * Kb / R])
    q, qd, qdd = rng.normal(size=(3, 2))
    assert isinstance(plant, rd.Manipulator) and plant.arm.n == plant.n == 2
    np.testing.assert_allclose(plant.M(q), arm.M(q) + reflected * np.eye(2), rtol=1e-12)
    np.testing.assert_allclose(plant.F(qd), arm.F(qd) + damping * qd, rtol=1e-12)
    np.testing.assert_allclose(plant.G(q), arm.G(q), rtol=1e-12)
    np.testing.assert_allclose(plant.V(q, qd), arm.V(q, qd), rtol=1e-12)
    tau = plant.M(q) @ qdd + plant.V(q, qd) + plant.F(qd) + plant.G(q)
    np.testing.assert_allclose(plant.inverse_dynamics(q, qd, qdd), tau, rtol=1e-10)
    np.testing.assert_allclose(plant.forward_dynamics(q, qd, tau), qdd, rtol=1e-9, atol=1e-12)
    mechanics = plant.mechanics
    assert type(mechanics) is rd.Manipulator
    rebuilt = rd.Manipulator.from_description(plant.description)
    np.testing.assert_allclose(rebuilt.M(q), plant.M(q), rtol=1e-12)
    np.testing.assert_allclose(mechanics.F(qd), plant.F(qd), rtol=1e-12)
    assert not hasattr(plant, "equivalent") and not hasattr(plant, "inviscid")


def test_a_plants_variants_are_plants_with_the_same_actuators(rng):
    plant = _plant()
    q, qd = rng.normal(size=(2, 2))
    damped = plant.with_joint_dynamics(damping=[0.5, 0.0])
    assert isinstance(damped, Plant) and damped.actuators == plant.actuators
    np.testing.assert_allclose(damped.arm.damping, [0.5, 0.0])
    np.testing.assert_allclose(damped.F(qd), plant.F(qd) + np.array([0.5, 0.0]) * qd)
    np.testing.assert_allclose(damped.M(q), plant.M(q), rtol=1e-12)


@pytest.mark.parametrize(
    "call",
    [
        lambda p: rd.actuated(p, [None, None]),
        lambda p: rd.identify(
            p, np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 2))
        ),
        lambda p: rd.symbolic.derive(p),
        lambda p: rd.control.TaskSpaceComputedTorque(
            p, rd.trajectory.pose_quintic(np.eye(4), np.eye(4), 1.0), 1.0, 1.0
        ),
    ],
)
def test_where_a_bare_arm_is_needed_a_plant_is_refused(call):
    with pytest.raises(rd.InputError, match="needs an arm"):
        call(_plant())


def test_a_plant_refuses_the_arm_members_its_actuators_make_wrong():
    plant = _plant()
    with pytest.raises(rd.RobodynError, match=r"x = \[q; qd; z\].*plant.dynamics"):
        plant.state_space(np.zeros(4))
    with pytest.raises(rd.RobodynError, match="rd.actuated"):
        Plant.from_description(plant.description)
    f, g = plant.mechanics.state_space(np.zeros(4))  # the mechanical part's, in torques
    np.testing.assert_allclose(g[2:], np.linalg.inv(plant.M([0, 0])), rtol=1e-12)


@pytest.mark.parametrize(
    ("name", "arguments"),
    [
        ("M", ("Q",)),
        ("G", ("Q",)),
        ("V", ("Q", "QD")),
        ("C", ("Q", "QD")),
        ("F", ("QD",)),
        ("kinetic_energy", ("Q", "QD")),
        ("potential_energy", ("Q",)),
        ("inverse_dynamics", ("Q", "QD", "QD")),
        ("forward_dynamics", ("Q", "QD", "QD")),
        ("frame_pose", ("Q",)),
        ("jacobian", ("Q",)),
        ("regressor", ("Q", "QD", "QD")),
    ],
)
def test_plant_methods_take_stacked_rows_as_the_rows_one_by_one(name, arguments, rng):
    plant = _plant()
    blocks = {"Q": rng.normal(size=(4, 2)), "QD": rng.normal(size=(4, 2))}
    method = getattr(plant, name)
    stacked = np.asarray(method(*(blocks[a] for a in arguments)))
    rows = np.array([method(*(blocks[a][i] for a in arguments)) for i in range(4)])
    assert stacked.shape == rows.shape
    np.testing.assert_allclose(stacked, rows, rtol=1e-12, atol=1e-12)


def test_the_plants_kinetic_energy_counts_the_rotors_on_stacked_rows(rng):
    plant = _plant()
    Q, QD = rng.normal(size=(3, 2)), rng.normal(size=(3, 2))
    T = plant.kinetic_energy(Q, QD)
    reflected = MOTOR["gear"] ** 2 * MOTOR["Jm"]
    expected = plant.arm.kinetic_energy(Q, QD) + 0.5 * reflected * (QD**2).sum(axis=1)
    np.testing.assert_allclose(T, expected, rtol=1e-12)


def test_with_payload_keeps_the_actuators_and_weighs_the_payload():
    plant = _plant().with_payload(1.0)
    assert isinstance(plant, Plant) and plant.actuators == _plant().actuators
    heavier = rd.actuated(rd.arms.elbow(m2=2.0), list(plant.actuators))
    q = np.array([0.3, 0.5])
    np.testing.assert_allclose(plant.G(q), heavier.G(q), atol=1e-12)
    np.testing.assert_allclose(plant.M(q), heavier.M(q), atol=1e-12)


def test_dynamics_energy_and_power_take_stacked_rows_as_the_rows_one_by_one(rng):
    plant = _plant()
    X, U = rng.normal(size=(4, 5)), rng.normal(size=(4, 2))
    np.testing.assert_allclose(plant.dynamics(X, U), [plant.dynamics(x, u) for x, u in zip(X, U)])
    np.testing.assert_allclose(plant.energy(X), [plant.energy(x) for x in X], rtol=1e-12)
    delivered, lost = plant.power(X, U)
    np.testing.assert_allclose(
        np.column_stack([delivered, lost]), [plant.power(x, u) for x, u in zip(X, U)]
    )


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (
            lambda p: p.dynamics(np.zeros((3, 5)), np.zeros((4, 2))),
            r"dynamics: u has shape \(4, 2\), expected shape \(3, 2\)",
        ),
        (
            lambda p: p.dynamics(np.zeros((3, 4)), np.zeros((3, 2))),
            r"dynamics: x has shape \(3, 4\), expected shape \(N, 5\)",
        ),
        (lambda p: p.energy(np.full((3, 5), np.nan)), "energy: x row 0 holds NaN"),
        (lambda p: p.power(np.zeros(5), np.zeros((3, 2))), r"power: x has shape \(5,\)"),
        (lambda p: p.linearize(np.zeros((3, 2))), "stacked states .* are not taken here"),
        (lambda p: p.holding(np.zeros((3, 2))), "stacked states .* are not taken here"),
    ],
)
def test_plant_methods_say_which_stacked_rows_they_take(call, match):
    with pytest.raises(rd.InputError, match=match):
        call(_plant())


# --- the plant's actuator members: checked for users, unchecked kernels for the integrators ----


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda p: p.actuator_torques([0, np.nan], [0.0], [0, 0]), "qd holds NaN"),
        (lambda p: p.actuator_torques([0, 0], [0.0, 1.0], [0, 0]), r"z has shape \(2,\)"),
        (lambda p: p.actuator_derivative([0, 0], [0.0], "uu"), "u must hold real numbers"),
        (lambda p: p.actuator_derivative(np.zeros((3, 2)), [0.0], [0, 0]), r"qd has shape \(3, 2"),
        (lambda p: p.joint_torques([0, 0], [np.inf], [0, 0]), "z holds NaN, infinity"),
        (lambda p: p.joint_torques(None, [0.0], [0, 0]), "qd must hold real numbers, got None"),
        (
            lambda p: p.joint_torques_of(np.zeros((3, 2)), np.zeros((2, 1)), np.zeros((3, 2))),
            r"joint_torques_of: Z has shape \(2, 1\), expected shape \(3, 1\)",
        ),
        (
            lambda p: p.joint_torques_of(np.zeros((3, 2)), np.zeros((3, 1)), [[np.nan] * 2] * 3),
            "joint_torques_of: U row 0 holds NaN",
        ),
        (lambda p: p.actuator_energies([[1.0, 2.0]]), r"actuator_energies: Z has shape \(1, 2\)"),
        (lambda p: p.actuator_energies([[np.nan]]), "actuator_energies: Z row 0 holds NaN"),
    ],
)
def test_the_plants_actuator_members_refuse_garbage_saying_what_came(call, match):
    with pytest.raises(rd.InputError, match=match):
        call(_plant())


def test_the_plants_actuator_members_follow_the_motors_closed_forms(rng):
    """theta1's motor has inductance (i a state), theta2's none (i = (v - Kb gear qd) / R):
    the joints receive gear Km i - gear^2 Bm qd, tau_a adds the damping the plant puts in F,
    the inductance stores L i^2 / 2."""
    plant, g, Km, Kb, R, Bm = (
        _plant(),
        MOTOR["gear"],
        MOTOR["Km"],
        MOTOR["Kb"],
        MOTOR["R"],
        MOTOR["Bm"],
    )
    QD, Z, U = rng.uniform(-2, 2, (5, 2)), rng.uniform(-2, 2, (5, 1)), rng.uniform(-9, 9, (5, 2))
    i = np.column_stack([Z[:, 0], (U[:, 1] - Kb * g * QD[:, 1]) / R])
    expected = g * Km * i - g**2 * Bm * QD
    np.testing.assert_allclose(plant.joint_torques_of(QD, Z, U), expected, rtol=1e-12)
    for qd, z, u, tau in zip(QD, Z, U, expected):
        np.testing.assert_allclose(plant.joint_torques(qd.tolist(), z, u), tau, rtol=1e-12)
        tau_a = plant.actuator_torques(qd, z, u)
        np.testing.assert_allclose(tau_a, tau + (plant.damping - plant.arm.damping) * qd)
        di = (u[0] - R * z[0] - Kb * g * qd[0]) / 1e-3
        np.testing.assert_allclose(plant.actuator_derivative(qd, z, u), [di], rtol=1e-12)
    np.testing.assert_allclose(plant.actuator_energies(Z), 0.5 * 1e-3 * Z[:, 0] ** 2)
    assert plant.actuator_energies(Z[0]).shape == (1,)  # one sample as a vector


def test_a_plant_member_says_so_when_a_user_actuator_breaks_down_at_the_sample():
    from robodyn.actuators import Actuator

    class Fuse(Actuator):  # a torque source that gives NaN beyond 10 (a model that ends there)
        def torque(self, qd, z, u):
            return float(u) if abs(u) <= 10 else math.nan

    plant = rd.actuated(rd.arms.elbow(), [Fuse(), None])
    np.testing.assert_allclose(plant.joint_torques([0, 0], [], [3.0, 1.0]), [3.0, 1.0])
    with pytest.raises(rd.RobodynError, match="actuator_torques of elbow is not finite there"):
        plant.actuator_torques([0, 0], [], [30.0, 1.0])
    with pytest.raises(rd.RobodynError, match="joint_torques_of of elbow is not finite"):
        plant.joint_torques_of([[0, 0]], np.zeros((1, 0)), [[30.0, 1.0]])


def test_the_simulation_steps_through_the_plants_unchecked_kernels(monkeypatch):
    """The integrators' path calls none of the checked members (robodyn.simulation uses
    plant_kernels), and the kernels give the checked members' values."""
    from robodyn.actuators.plant import plant_kernels

    plant = _plant()
    unchecked = plant_kernels(plant)
    qd, z, u = np.array([0.3, -0.2]), np.array([0.5]), np.array([1.0, 2.0])
    np.testing.assert_array_equal(unchecked.torques(qd, z, u), plant.actuator_torques(qd, z, u))
    np.testing.assert_array_equal(
        unchecked.derivative(qd, z, u), plant.actuator_derivative(qd, z, u)
    )
    for name in (
        "actuator_torques",
        "actuator_derivative",
        "joint_torques_of",
        "actuator_energies",
    ):
        monkeypatch.setattr(Plant, name, lambda *a, name=name: pytest.fail(f"{name} called"))
    monkeypatch.setattr(rd.Manipulator, "acceleration_function", lambda *a: pytest.fail("fd"))
    traj = rd.simulate(plant, [0.1, 0.2], [0, 0], 0.01, controller=lambda t, q, qd: [1.0, 0.5])
    batch = rd.simulate_batch(plant, [[0.1, 0.2]] * 2, [[0, 0]] * 2, 0.01)
    assert np.isfinite(traj.tau).all() and np.isfinite(batch.tau).all()


def test_stacked_states_beyond_1e50_are_refused_not_infinite_energy():
    motor = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, L=2e-3, Jm=1e-4, Bm=1e-5, gear=50)
    plant = rd.actuated(rd.load("elbow"), [motor, None])
    X = np.zeros((3, plant.state_size))
    X[2, -1] = 1e300  # a current whose 1/2 L i^2 overflows
    with pytest.raises(rd.InputError, match=r"energy: x row 2 holds .* beyond 1e\+50"):
        plant.energy(X)
