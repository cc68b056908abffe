"""The arm's forward dynamics in a Data of the caller's: ``arm.acceleration_function(data)``
checks what it is given, as forward_dynamics does; the integrators step through the unchecked
kernel (robodyn.manipulator.acceleration_kernel)."""

from __future__ import annotations

import numpy as np
import pytest

import robodyn as rd

NAN = float("nan")


@pytest.mark.parametrize("make", [rd.arms.elbow, lambda: rd.load("ur5")], ids=["elbow", "ur5"])
def test_the_acceleration_function_is_forward_dynamics_in_its_own_data(make, rng):
    arm = make()
    fd = arm.acceleration_function(arm.create_data())
    for _ in range(3):
        q, qd, tau = rng.uniform(-1, 1, (3, arm.n))
        # M qdd + V + F + G = tau: the inverse dynamics of fd's answer gives tau back
        qdd = fd(q, qd, tau)
        np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qdd), tau, atol=1e-9)
        np.testing.assert_allclose(qdd, arm.forward_dynamics(q.tolist(), qd, tau), rtol=1e-12)


def test_the_acceleration_function_hands_out_fresh_arrays():
    arm = rd.arms.elbow()
    fd = arm.acceleration_function()
    first = fd([0.1, 0.2], [0.0, 0.0], [0.0, 0.0])
    kept = first.copy()
    fd([0.5, -0.3], [1.0, 2.0], [3.0, 4.0])
    np.testing.assert_array_equal(first, kept)


@pytest.mark.parametrize(
    ("arguments", "match"),
    [
        (([0.1, NAN], [0, 0], [0, 0]), "q"),
        (([0.1, 0.2], [0, 0, 0], [0, 0]), "qd"),
        (([0.1, 0.2], [0, 0], "tau"), "tau"),
        ((np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 2))), "q"),
    ],
)
def test_the_acceleration_function_refuses_bad_states_saying_which(arguments, match):
    fd = rd.arms.elbow().acceleration_function()
    with pytest.raises(rd.InputError, match=match):
        fd(*arguments)


@pytest.mark.parametrize(
    "data", ["data", 3, NAN, rd.load("ur5").create_data()], ids=["str", "int", "nan", "ur5"]
)
def test_the_acceleration_function_refuses_a_data_of_another_model(data):
    with pytest.raises(rd.InputError, match="data must be None or a pinocchio.Data"):
        rd.arms.elbow().acceleration_function(data)


def test_a_plants_acceleration_function_is_its_mechanical_parts_and_checks_alike():
    motor = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, Jm=1e-4, gear=50)
    plant = rd.actuated(rd.arms.elbow(), [motor, None])
    fd = plant.acceleration_function(plant.create_data())
    q, qd, tau = np.array([0.3, 0.5]), np.array([0.1, -0.2]), np.array([1.0, 0.5])
    np.testing.assert_allclose(plant.inverse_dynamics(q, qd, fd(q, qd, tau)), tau, atol=1e-9)
    with pytest.raises(rd.InputError, match="tau"):
        fd(q, qd, [1.0, np.inf])
    with pytest.raises(rd.InputError, match="pinocchio.Data"):
        plant.acceleration_function("data")


def test_the_kernel_is_the_same_forward_dynamics_without_checks():
    from robodyn.manipulator import acceleration_kernel

    arm = rd.arms.elbow().with_joint_dynamics(damping=[0.1, 0.2], friction=[0.01, 0.0])
    kernel = acceleration_kernel(arm)
    q, qd, tau = np.array([0.3, 0.5]), np.array([0.1, -0.2]), np.array([1.0, 0.5])
    np.testing.assert_allclose(kernel(q, qd, tau), arm.forward_dynamics(q, qd, tau), rtol=1e-12)
    assert np.isnan(kernel(q, qd, np.array([NAN, 0.0]))).all()  # no check: NaN in, NaN out
