"""A batch of variants of one arm (issue 24): rd.simulate_batch([arm_1, ..., arm_B], ...), row b
of arm b, each row equal to rd.simulate of its arm."""

from __future__ import annotations

import numpy as np
import pytest

import robodyn as rd


@pytest.mark.parametrize("name", ["elbow", "ur5"])
def test_rows_of_distinct_payloads_are_their_single_runs(name: str) -> None:
    arm = rd.load(name)
    masses = [0.0, 0.5, 1.0, 2.5]
    arms = [arm.with_payload(m) for m in masses]
    rng = np.random.default_rng(0)
    Q0 = rng.uniform(-0.3, 0.3, (4, arm.n))
    reference = rd.trajectory.quintic(np.zeros(arm.n), np.full(arm.n, 0.4), 0.2)
    law = rd.control.ComputedTorque(arm, reference, 100.0, 20.0)  # the nominal model

    def push(t):  # noqa: ANN001, ANN202
        return np.outer(np.arange(4) * 0.1, np.ones(arm.n)) * np.sin(7 * t)

    batch = rd.simulate_batch(arms, Q0, np.zeros_like(Q0), 0.2, controller=law, disturbance=push)
    for b, variant in enumerate(arms):
        one = rd.simulate(
            variant,
            Q0[b],
            np.zeros(arm.n),
            0.2,
            controller=law,
            disturbance=lambda t, b=b: push(t)[b],
        )
        np.testing.assert_allclose(batch.q[b], one.q, rtol=0, atol=1e-10)
        np.testing.assert_allclose(batch.qdd[b], one.qdd, rtol=0, atol=1e-8)
        np.testing.assert_allclose(batch.energy[b], one.energy, rtol=0, atol=1e-9)
    # the payload shows: heavier rows lag the nominal law's reference more
    errors = np.abs(batch.q[:, -1] - reference(0.2)[0]).max(axis=1)
    assert errors[0] < errors[-1]


def test_rows_of_distinct_plants_and_joint_dynamics_are_their_single_runs() -> None:
    motor = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, L=1e-3, Jm=1e-4, Bm=1e-5, gear=20)
    arm = rd.load("elbow")
    plants = [
        rd.actuated(arm.with_joint_dynamics(damping=[d, 0.0]), [motor, None]) for d in (0.0, 0.3)
    ]
    plants.append(rd.actuated(arm.with_payload(1.0), [motor, None]))
    volts = rd.control.PD([5.0, 20.0], [0.5, 4.0], [0.3, 0.3])
    Q0 = np.array([[0.1, 0.0], [0.0, 0.2], [0.2, 0.1]])
    batch = rd.simulate_batch(plants, Q0, np.zeros((3, 2)), 0.2, controller=volts)
    for b, plant in enumerate(plants):
        one = rd.simulate(plant, Q0[b], [0, 0], 0.2, controller=volts)
        np.testing.assert_allclose(batch.q[b], one.q, rtol=0, atol=1e-10)
        np.testing.assert_allclose(batch.actuator_state[b], one.actuator_state, atol=1e-9)
        np.testing.assert_allclose(batch.tau[b], one.tau, atol=1e-9)
        np.testing.assert_allclose(batch.energy[b], one.energy, atol=1e-9)


def test_a_batch_of_arms_is_refused_where_it_cannot_be_run() -> None:
    elbow, polar = rd.load("elbow"), rd.load("polar")
    zeros = np.zeros((2, 2))
    with pytest.raises(rd.InputError, match="one structure"):
        rd.simulate_batch([elbow, polar], zeros, zeros, 0.1)
    with pytest.raises(rd.InputError, match="3 rows for 2 arms"):
        rd.simulate_batch([elbow, elbow.with_payload(1.0)], np.zeros((3, 2)), np.zeros((3, 2)), 0.1)
    with pytest.raises(rd.InputError, match="an empty list"):
        rd.simulate_batch([], zeros, zeros, 0.1)
    with pytest.raises(rd.InputError):
        rd.simulate_batch([elbow, "elbow"], zeros, zeros, 0.1)


def test_effort_and_velocity_limits_apply_to_each_variant_row_as_to_its_single_run() -> None:
    arm = rd.load("elbow")
    arms = [arm.with_payload(m) for m in (0.0, 1.5)]
    limits = rd.Limits(effort=[30.0, 8.0], velocity=[1.0, 1.0])
    law = rd.control.PDGravity(arm, 400.0, 40.0, [0.8, -0.5])
    Q0 = np.zeros((2, 2))
    with pytest.warns(rd.RobodynWarning, match="velocity limits"):
        batch = rd.simulate_batch(arms, Q0, Q0, 0.3, controller=law, limits=limits)
    for b, variant in enumerate(arms):
        with pytest.warns(rd.RobodynWarning, match="velocity limits"):
            one = rd.simulate(variant, Q0[b], Q0[b], 0.3, controller=law, limits=limits)
        np.testing.assert_allclose(batch.q[b], one.q, rtol=0, atol=1e-10)
        np.testing.assert_allclose(batch.tau[b], one.tau, rtol=0, atol=1e-9)
        np.testing.assert_allclose(batch.tau_command[b], one.tau_command, rtol=0, atol=1e-9)
        assert np.abs(one.tau[:, 0]).max() == pytest.approx(30.0)  # the clip acted


def test_a_list_of_arms_takes_one_start_for_all_of_them():
    """Q0 and QD0 of shape (n,) with a list of B arms: every row starts there (B from the
    list), each row its own arm's single run; a wrong row count names B."""
    arms = [rd.arms.elbow().with_payload(m) for m in (0.0, 0.5, 1.5)]
    q0, qd0 = np.array([0.1, 0.2]), np.array([0.0, 0.3])
    batch = rd.simulate_batch(arms, q0, qd0, 0.05)
    for b, arm in enumerate(arms):
        single = rd.simulate(arm, q0, qd0, 0.05)
        np.testing.assert_allclose(batch.q[b], single.q, rtol=0, atol=1e-12)
    with pytest.raises(rd.InputError, match="2 rows for 3 arms"):
        rd.simulate_batch(arms, np.zeros((2, 2)), qd0, 0.05)
    one = rd.simulate_batch(arms[0], np.zeros((2, 2)), qd0, 0.05)  # QD0 (n,) for every row
    assert one.q.shape[0] == 2


@pytest.mark.parametrize("ragged", [[[], [0]], [[0.0, 0.1], [0.2]]])
def test_ragged_starts_are_an_input_error(ragged):
    """CI's garbage replay: np.ndim of a ragged list raises ValueError in numpy 2."""
    arms = [rd.arms.elbow(), rd.arms.elbow().with_payload(1.0)]
    for Q0, QD0 in ((ragged, np.zeros((2, 2))), (np.zeros((2, 2)), ragged)):
        with pytest.raises(rd.InputError):
            rd.simulate_batch(arms, Q0, QD0, 0.05)
        with pytest.raises(rd.InputError):
            rd.simulate_batch(arms[0], Q0, QD0, 0.05)
