"""rd.simulate_batch with limits= and sensor=: every row is the single rd.simulate run of that
row with the same limits or sensor (to RK4's accuracy where impacts split the batch's steps),
and the records obey the physics (|tau| <= effort, a resting stop carries the weight, the
sensor's noise has its standard deviation)."""

from __future__ import annotations

import numpy as np
import pytest

import robodyn as rd

# the cylindrical arm: theta about the vertical, h the vertical slide in [0, 2] m, r radial
Q0 = np.array([[0.0, 0.3, 0.5], [0.2, 1.0, 0.8], [0.0, 1.9, 0.4], [0.1, 0.7, 0.6]])
QD0 = np.array([[1.5, 0.0, 0.0], [-2.0, 0.0, 0.1], [1.0, 0.0, 0.0], [2.5, 7.0, -0.2]])
DURATION = 0.5
#: PD gains the ur5 follows stably with control every 2 ms (its wrist is light)
KP = np.array([100.0, 100.0, 50.0, 2.5, 2.5, 2.5])
KV = np.array([20.0, 20.0, 10.0, 0.6, 0.6, 0.6])
# row 0 and 1 fall onto h = 0, row 2 falls freely all along (h stays above 0.67 m), row 3 is
# thrown up into h = 2 (gravity draws it off that stop) and falls back


@pytest.fixture(scope="module")
def cylindrical() -> rd.Manipulator:
    return rd.load("cylindrical")


@pytest.mark.parametrize("restitution", [0.0, 0.5])
def test_every_row_of_a_batch_with_stops_is_its_single_run(cylindrical, restitution):
    arm, dt = cylindrical, 1e-2  # a coarse step: RK4's error is well above round-off
    limits = rd.Limits.from_arm(arm, restitution=restitution)
    batch = rd.simulate_batch(arm, Q0, QD0, DURATION, dt, limits=limits)
    assert batch.failed == {}
    for b in range(len(Q0)):
        single = rd.simulate(arm, Q0[b], QD0[b], DURATION, dt, limits=limits)
        finer = rd.simulate(arm, Q0[b], QD0[b], DURATION, dt / 2, limits=limits)
        # the batch splits all rows' steps at each row's impact: another RK4 solution, which
        # differs from the single run by no more than RK4's own error (single vs dt / 2)
        error_q = np.abs(finer.q[::2] - single.q).max()
        error_qd = np.abs(finer.qd[::2] - single.qd).max()
        assert 0 < error_q < 1e-8 and error_qd < 1e-8
        row = batch[b]
        np.testing.assert_allclose(row.q, single.q, rtol=0, atol=error_q + 1e-12)
        np.testing.assert_allclose(row.qd, single.qd, rtol=0, atol=error_qd + 1e-12)
        np.testing.assert_allclose(row.tau, single.tau, rtol=0, atol=1e-9)
        np.testing.assert_allclose(row.limit_torque, single.limit_torque, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(row.tau_command, single.tau_command)
        assert ((row.q >= limits.lower) & (row.q <= limits.upper)).all()
    h, hd = batch.q[:, :, 1], batch.qd[:, :, 1]
    assert h[0, -1] == h[1, -1] == 0.0 if restitution == 0 else h[:2].min() < 0.01  # landed
    assert (hd[:2] > 0).any() == (restitution > 0)  # and bounced if they may
    assert h[2].min() > 0.6 and h[3].max() < 2.0  # row 2 never touches; row 3 leaves the top
    assert not batch.limit_torque[2].any() and not batch.limit_torque[3].any()


def test_a_row_resting_on_its_stop_carries_the_weight(cylindrical):
    arm = cylindrical
    limits = rd.Limits.from_arm(arm, restitution=0.0)
    batch = rd.simulate_batch(arm, Q0[:2], QD0[:2], DURATION, 1e-3, limits=limits)
    for b in range(2):
        resting = batch.q[b, :, 1] == 0.0
        assert resting[-1] and resting.sum() > 10
        assert (batch.qd[b, resting, 1] == 0.0).all()
        # at rest on h = 0 with no input, the stop pushes the whole weight G_h(q) up
        weight = np.array([arm.G(q)[1] for q in batch.q[b, resting]])
        np.testing.assert_allclose(batch.limit_torque[b, resting, 1], weight, rtol=1e-9)
        assert (batch.limit_torque[b, ~resting] == 0.0).all()
        assert not batch.limit_torque[b, :, [0, 2]].any()


def test_effort_clipping_rows_equal_single_runs_and_stay_within_effort():
    arm = rd.load("ur5")
    rng = np.random.default_rng(4)
    Q = rng.uniform(-1.0, 1.0, (3, arm.n))
    QD = rng.uniform(-0.5, 0.5, (3, arm.n))
    effort = np.array([30.0, 30.0, 20.0, 2.0, 2.0, 2.0])
    limits = rd.Limits(effort=effort)
    pd = rd.control.PD(KP * 20, KV * 5, np.zeros(arm.n))  # big gains, stable unclipped
    batch = rd.simulate_batch(arm, Q, QD, 0.5, 1e-3, pd, limits=limits)
    assert batch.failed == {}
    assert (np.abs(batch.tau) <= effort).all()
    saturated = np.abs(batch.tau_command) > effort
    assert saturated.mean() > 0.3  # the gains ask for more than the motors give
    bound = np.broadcast_to(effort, saturated.shape)[saturated]
    np.testing.assert_array_equal(
        batch.tau[saturated], np.sign(batch.tau_command)[saturated] * bound
    )
    np.testing.assert_array_equal(batch.tau[~saturated], batch.tau_command[~saturated])
    for b in range(len(Q)):
        single = rd.simulate(arm, Q[b], QD[b], 0.5, 1e-3, pd, limits=limits)
        np.testing.assert_allclose(batch[b].q, single.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch[b].qd, single.qd, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch[b].tau, single.tau, rtol=0, atol=1e-9)
        np.testing.assert_allclose(batch[b].tau_command, single.tau_command, rtol=0, atol=1e-9)
        assert not batch.limit_torque[b].any()


@pytest.mark.parametrize(
    "sensor",
    [rd.Sensor(resolution=1e-3), rd.Sensor(delay=3), rd.Sensor(resolution=2e-3, delay=1)],
    ids=["resolution", "delay", "both"],
)
def test_sensor_rows_without_noise_equal_single_runs(sensor):
    arm = rd.load("ur5")
    rng = np.random.default_rng(5)
    Q = rng.uniform(-1.0, 1.0, (3, arm.n))
    QD = np.zeros((3, arm.n))
    pd = rd.control.PD(KP, KV, np.zeros(arm.n))
    batch = rd.simulate_batch(arm, Q, QD, 0.1, 1e-3, pd, control_dt=2e-3, sensor=sensor)
    assert batch.failed == {}
    for b in range(len(Q)):
        single = rd.simulate(arm, Q[b], QD[b], 0.1, 1e-3, pd, control_dt=2e-3, sensor=sensor)
        np.testing.assert_allclose(batch[b].q, single.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch[b].tau, single.tau, rtol=0, atol=1e-9)
        np.testing.assert_allclose(batch[b].q_measured, single.q_measured, rtol=0, atol=1e-12)
    assert not np.array_equal(batch.q_measured, batch.q)  # the sensor is seen


def test_sensor_noise_is_reproducible_independent_per_row_and_of_its_deviation():
    arm = rd.load("ur5")
    B, sigma = 8, 1e-3
    Q = np.tile(np.linspace(-0.5, 0.5, arm.n), (B, 1))  # the same start in every row
    pd = rd.control.PD(KP, KV, np.zeros(arm.n))
    run = lambda seed: rd.simulate_batch(  # noqa: E731
        arm,
        Q,
        np.zeros((B, arm.n)),
        0.2,
        1e-3,
        pd,
        control_dt=1e-3,
        sensor=rd.Sensor(noise=sigma, seed=seed),
    )
    first, again, other = run(3), run(3), run(4)
    assert first.failed == {}
    for key in ("q", "qd", "tau", "q_measured"):
        np.testing.assert_array_equal(getattr(first, key), getattr(again, key))
    assert not np.array_equal(first.q_measured, other.q_measured)
    noise = first.q_measured - first.q  # control at every step: each sample is measured
    samples = noise.size
    assert abs(noise.std() / sigma - 1) < 4 / np.sqrt(2 * samples)
    assert abs(noise.mean()) < 4 * sigma / np.sqrt(samples)
    rows = noise.reshape(B, -1)
    correlation = np.corrcoef(rows)[np.triu_indices(B, 1)]
    assert np.abs(correlation).max() < 4 / np.sqrt(rows.shape[1])  # independent per row
    assert not np.array_equal(first.q[0], first.q[1])  # the same start, different noise


def test_save_and_load_keep_the_realistic_records(cylindrical, tmp_path):
    arm = cylindrical
    limits = rd.Limits.from_arm(arm, restitution=0.0)
    limits = rd.Limits(limits.lower, limits.upper, effort=[5.0, 5.0, 5.0])
    pd = rd.control.PD(50.0, 5.0, np.array([0.0, 1.0, 0.5]))
    batch = rd.simulate_batch(
        arm,
        Q0,
        QD0,
        0.3,
        1e-3,
        pd,
        control_dt=2e-3,
        limits=limits,
        sensor=rd.Sensor(resolution=1e-3, noise=1e-4, seed=1),
    )
    assert batch.limit_torque.any() and not np.array_equal(batch.tau, batch.tau_command)
    loaded = rd.BatchTrajectory.load(batch.save(tmp_path / "b.npz"))
    for key in ("q", "tau", "tau_command", "limit_torque", "q_measured"):
        np.testing.assert_array_equal(getattr(loaded, key), getattr(batch, key))
        np.testing.assert_array_equal(getattr(loaded[1], key), getattr(batch, key)[1])


def test_without_limits_or_sensor_the_records_default_as_a_trajectory():
    arm = rd.load("ur5")
    Q = np.zeros((2, arm.n))
    batch = rd.simulate_batch(arm, Q, Q, 0.01, 1e-3, rd.control.PD(10.0, 1.0, np.ones(arm.n)))
    assert batch.tau_command.shape == batch.limit_torque.shape == batch.q.shape
    np.testing.assert_array_equal(batch.tau_command, batch.tau)
    np.testing.assert_array_equal(batch.q_measured, batch.q)
    assert not batch.limit_torque.any()


def test_bad_limits_and_a_run_beyond_a_stop_are_refused(cylindrical):
    arm = cylindrical
    with pytest.raises(rd.InputError, match="limits must be an rd.Limits"):
        rd.simulate_batch(arm, Q0, QD0, 0.1, limits={"upper": 2.0})
    beyond = Q0.copy()
    beyond[2, 1] = 2.5
    with pytest.raises(rd.InputError, match=r"run 2: q0\[1\] = 2.5 is beyond its stop at 2"):
        rd.simulate_batch(arm, beyond, QD0, 0.1, limits=rd.Limits.from_arm(arm))
    with pytest.raises(rd.InputError, match="sensor must be an rd.Sensor"):
        rd.simulate_batch(arm, Q0, QD0, 0.1, control_dt=1e-3, sensor=1e-3)
    with pytest.raises(rd.InputError, match="a sensor needs sampled control"):
        rd.simulate_batch(arm, Q0, QD0, 0.1, sensor=rd.Sensor(resolution=1e-3))
    with pytest.raises(rd.InputError, match="Limits"):
        rd.simulate_batch(arm, Q0, QD0, 0.1, limits=rd.Limits(effort=[1.0, 2.0]))


def test_a_disturbance_per_row_reaches_each_rows_stop_reaction(cylindrical):
    arm = cylindrical
    limits = rd.Limits.from_arm(arm, restitution=0.0)
    push = np.array([[0.0, -5.0, 0.0], [0.0, 3.0, 0.0]])  # down onto the stop, up (< weight)
    batch = rd.simulate_batch(
        arm, Q0[:2], QD0[:2], DURATION, 1e-3, disturbance=lambda t: push, limits=limits
    )
    for b in range(2):
        single = rd.simulate(
            arm, Q0[b], QD0[b], DURATION, 1e-3, disturbance=lambda t, b=b: push[b], limits=limits
        )
        np.testing.assert_allclose(batch[b].q, single.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch[b].limit_torque, single.limit_torque, rtol=0, atol=1e-9)
        resting = batch.q[b, :, 1] == 0.0
        assert resting[-1]
        weight = np.array([arm.G(q)[1] for q in batch.q[b, resting]])
        # at rest the stop holds the weight less the push: lambda + push = G_h
        np.testing.assert_allclose(
            batch.limit_torque[b, resting, 1] + push[b, 1], weight, rtol=1e-9
        )


def test_a_failed_row_stops_alone_and_the_others_keep_their_single_runs(cylindrical):
    arm = cylindrical
    limits = rd.Limits.from_arm(arm, restitution=0.0)

    def controller(t, Q, QD):
        tau = np.zeros_like(Q)
        if t >= 0.4:
            tau[0] = np.nan  # run 0 (resting on its stop by then) fails
        return tau

    controller.takes_rows = True  # stacked: tau[0] is run 0's row

    batch = rd.simulate_batch(arm, Q0, QD0, DURATION, 1e-3, controller, limits=limits)
    assert list(batch.failed) == [0] and "NaN" in batch.failed[0][1]
    stopped = batch.t > batch.failed[0][0]
    assert not batch.limit_torque[0, stopped].any()  # a stopped run feels no stop
    assert batch.limit_torque[0, ~stopped, 1].max() > 0
    for b in (1, 2, 3):
        single = rd.simulate(arm, Q0[b], QD0[b], DURATION, 1e-3, limits=limits)
        np.testing.assert_allclose(batch[b].q, single.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch[b].limit_torque, single.limit_torque, rtol=0, atol=1e-9)


@pytest.mark.slow
def test_a_plant_batch_with_stops_is_its_single_runs():
    motor = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, L=1e-3, Jm=1e-4, Bm=1e-5, gear=20)
    plant = rd.actuated(rd.load("cylindrical"), [None, motor, None])
    limits = rd.Limits.from_arm(plant)
    volts = np.array([0.0, 2.0, 0.0])  # the motor drives h down onto its stop
    batch = rd.simulate_batch(
        plant, Q0[:2], QD0[:2], 0.6, 2e-4, lambda t, Q, QD: -volts + 0 * Q, limits=limits
    )
    assert batch.failed == {}
    for b in range(2):
        single = rd.simulate(
            plant, Q0[b], QD0[b], 0.6, 2e-4, lambda t, q, qd: -volts, limits=limits
        )
        np.testing.assert_allclose(batch[b].q, single.q, rtol=0, atol=1e-9)
        np.testing.assert_allclose(
            batch[b].actuator_state, single.actuator_state, rtol=0, atol=1e-9
        )
        np.testing.assert_allclose(batch[b].limit_torque, single.limit_torque, rtol=0, atol=1e-7)
        np.testing.assert_array_equal(batch[b].tau_command, batch[b].tau)  # a plant's
        assert single.limit_torque[-1, 1] > 0.0  # resting on h = 0 at the end


def test_many_rows_hitting_their_stops_in_one_step_each_bounce_as_alone(cylindrical):
    # 40 runs landing within the same step: each impact splits the step of all rows, so the
    # step holds 40 impacts; every run must still bounce with its restitution
    arm, B = cylindrical, 40
    limits = rd.Limits.from_arm(arm, restitution=0.5)
    Q = np.tile([0.0, 0.3, 0.5], (B, 1))
    Q[:, 1] += np.linspace(0.0, 1e-3, B)
    batch = rd.simulate_batch(arm, Q, np.zeros((B, 3)), 0.4, 1e-2, limits=limits)
    for b in range(B):
        single = rd.simulate(arm, Q[b], np.zeros(3), 0.4, 1e-2, limits=limits)
        np.testing.assert_allclose(batch[b].q, single.q, rtol=0, atol=1e-9)
