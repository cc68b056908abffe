"""Same shape everywhere: a Plant offers what a Manipulator offers with the same signatures,
forwards every argument, and takes stacked rows alike."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

import robodyn as rd
from robodyn.actuators import DCMotor, Plant

MOTOR = dict(Km=0.05, Kb=0.05, R=2.0, Jm=2e-5, Bm=1e-5, gear=10.0)
#: Manipulator members a plant does not offer, and why
NOT_OFFERED = {
    "state_space": "a plant's state has the actuator states too: Plant.dynamics(x, u)",
    "data": "the mechanical part's own Data (plant.equivalent.data)",
    "parsed_urdf": "the arm's (plant.arm.parsed_urdf)",
    "description": "the arm's (plant.arm.description)",
    "from_description": "build the arm from its description, then rd.actuated(arm, actuators)",
}


def _public(cls: type) -> list[str]:
    return [name for name in vars(cls) if not name.startswith("_")]


def _plant() -> Plant:
    return rd.actuated(rd.arms.elbow(), [DCMotor(**MOTOR, L=1e-3), DCMotor(**MOTOR)])


@pytest.mark.parametrize("name", _public(rd.Manipulator))
def test_a_plant_offers_each_manipulator_member_with_the_same_signature(name):
    member = inspect.getattr_static(rd.Manipulator, name)
    if name in NOT_OFFERED:
        return
    assert hasattr(Plant, name), f"Plant lacks {name}"
    if not callable(member) or isinstance(member, property):
        assert isinstance(inspect.getattr_static(Plant, name), property) or hasattr(_plant(), name)
        return
    arm_parameters = list(inspect.signature(getattr(rd.Manipulator, name)).parameters.values())
    plant_parameters = list(inspect.signature(getattr(Plant, name)).parameters.values())
    # the Manipulator's parameters first, alike (names, kinds, defaults); a plant may add
    # keyword-only ones (linearize's z0)
    assert plant_parameters[: len(arm_parameters)] == arm_parameters
    assert all(p.kind is p.KEYWORD_ONLY for p in plant_parameters[len(arm_parameters) :])


def test_task_space_forwards_expressed_in():
    plant = _plant()
    arm = plant.equivalent
    T_wc = np.eye(4)
    T_wc[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]  # a camera turned 90 deg about y
    q, qd = np.array([0.3, 0.5]), np.array([0.1, -0.2])
    ts = plant.task_space(q, qd, expressed_in=T_wc)
    expected = arm.task_space(q, qd, expressed_in=T_wc)
    np.testing.assert_allclose(ts.J, expected.J)
    assert not np.allclose(ts.J, plant.task_space(q, qd).J)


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
        (lambda p: p.dynamics(np.zeros((3, 5)), np.zeros((4, 2))), r"with N = 3 .*\(4, 2\)"),
        (lambda p: p.dynamics(np.zeros((3, 4)), np.zeros((3, 2))), r"x must be .*\(N, 5\)"),
        (lambda p: p.energy(np.full((3, 5), np.nan)), "finite block"),
        (lambda p: p.power(np.zeros(5), np.zeros((3, 2))), r"x must be .*got shape \(5,\)"),
        (lambda p: p.linearize(np.zeros((3, 2))), "stacked states .* are not taken here"),
        (lambda p: p.holding(np.zeros((3, 2))), "stacked states .* are not taken here"),
    ],
)
def test_plant_methods_say_which_stacked_rows_they_take(call, match):
    with pytest.raises(rd.InputError, match=match):
        call(_plant())
