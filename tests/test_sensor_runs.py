"""rd.Sensor in rd.simulate: what a sampled controller sees (quantized, noisy, delayed q;
velocities from encoder differences) against the true run it records."""

import numpy as np
import pytest

import robodyn as rd
from robodyn.errors import InputError

UR5_GOAL = np.array([0.5, -1.0, 1.0, 0.3, 0.2, 0.1])


class Recorder:
    """A sampled PD that keeps what it was shown (t, q, qd)."""

    def __init__(self, arm: rd.Manipulator, goal) -> None:
        self.arm, self.goal, self.seen = arm, np.asarray(goal, float), []

    def __call__(self, t, q, qd):
        self.seen.append((t, np.array(q), np.array(qd)))
        return self.arm.G(q) + 100.0 * (self.goal - q) - 20.0 * qd


def run(sensor, duration=0.3, control_dt=2e-3, arm=None):
    arm = arm or rd.load("elbow")
    law = Recorder(arm, [0.8, -0.5])
    traj = rd.simulate(
        arm, [0, 0], [0, 0], duration, controller=law, control_dt=control_dt, sensor=sensor
    )
    return traj, law


def test_quantized_measurements_are_multiples_of_the_resolution_within_half_a_step() -> None:
    resolution = 2 * np.pi / 2**10
    traj, law = run(rd.Sensor(resolution=resolution))
    steps = traj.q_measured / resolution
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    assert np.abs(traj.q_measured - traj.q[(np.arange(len(traj)) // 2) * 2]).max() <= resolution / 2
    # the controller saw exactly what was recorded, at its samples
    for t, q, _ in law.seen:
        k = int(round(t / 1e-3))
        np.testing.assert_array_equal(q, traj.q_measured[k])


def test_velocity_is_the_difference_of_successive_measurements() -> None:
    traj, law = run(rd.Sensor(resolution=1e-3), control_dt=2e-3)
    for (_, q0, _), (_, q1, qd1) in zip(law.seen, law.seen[1:]):
        np.testing.assert_allclose(qd1, (q1 - q0) / 2e-3, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(law.seen[0][2], [0.0, 0.0])  # a drive starting from rest
    truth, exact = run(rd.Sensor(resolution=1e-3, true_velocity=True), control_dt=2e-3)
    t, q, qd = exact.seen[10]
    np.testing.assert_array_equal(qd, truth.qd[int(round(t / 1e-3))])


@pytest.mark.parametrize("delay", [1, 3])
def test_a_delay_of_k_samples_shows_the_state_k_samples_old(delay) -> None:
    traj, law = run(rd.Sensor(delay=delay), control_dt=2e-3)
    hold = 2
    for t, q, _ in law.seen:
        c = int(round(t / 2e-3))
        old = max(c - delay, 0) * hold
        np.testing.assert_array_equal(q, traj.q[old])


def test_noise_has_the_standard_deviation_asked_and_the_seed_reproduces_it() -> None:
    sigma = 1e-3
    arm = rd.load("elbow")
    still = rd.control.PDGravity(arm, 1.0, 1.0, [0.0, 0.0])

    def noisy(seed: int) -> rd.Trajectory:
        sensor = rd.Sensor(noise=sigma, seed=seed)
        return rd.simulate(
            arm, [0, 0], [0, 0], 4.0, controller=still, control_dt=1e-3, sensor=sensor
        )

    traj = noisy(7)
    error = (traj.q_measured - traj.q).ravel()
    N = error.size
    assert abs(error.std() - sigma) < 5 * sigma / np.sqrt(2 * N)
    assert abs(error.mean()) < 5 * sigma / np.sqrt(N)
    again = noisy(7)
    np.testing.assert_array_equal(again.q, traj.q)
    np.testing.assert_array_equal(again.q_measured, traj.q_measured)
    assert not np.array_equal(noisy(8).q_measured, traj.q_measured)


def test_pd_on_encoder_differences_at_1_khz_stays_stable_on_ur5() -> None:
    arm = rd.load("ur5")
    law, _, _ = rd.control.demo.demo_controller(arm, "pd-gravity", np.zeros(6), UR5_GOAL, 3.0)
    sensor = rd.Sensor(resolution=2 * np.pi / 2**14)
    traj = rd.simulate(
        arm,
        np.zeros(6),
        np.zeros(6),
        3.0,
        controller=law,
        control_dt=1e-3,
        sensor=sensor,
        limits=rd.Limits.from_arm(arm),
    )
    assert np.abs(traj.q[-1] - UR5_GOAL).max() < 2e-2
    assert np.abs(traj.qd[-500:]).max() < 0.5  # no growing oscillation


def test_computed_torque_tracks_worse_as_the_encoder_coarsens() -> None:
    arm = rd.load("ur5")
    reference = rd.trajectory.quintic(np.zeros(6), UR5_GOAL, 1.0)
    law = rd.control.ComputedTorque(arm, reference, 100.0, 20.0)
    errors = []
    for bits in (18, 14, 12):
        traj = rd.simulate(
            arm,
            np.zeros(6),
            np.zeros(6),
            1.5,
            controller=law,
            control_dt=1e-3,
            sensor=rd.Sensor(resolution=2 * np.pi / 2**bits),
        )
        desired = np.array([reference(t)[0] for t in traj.t])
        errors.append(np.abs(traj.q - desired).max())
    assert errors[0] < errors[1] < errors[2]


def test_a_sensor_without_sampled_control_is_refused() -> None:
    arm = rd.load("elbow")
    with pytest.raises(InputError, match="sampled control"):
        rd.simulate(
            arm,
            [0, 0],
            [0, 0],
            0.1,
            controller=lambda t, q, qd: -qd,
            sensor=rd.Sensor(resolution=1e-3),
        )
    with pytest.raises(InputError, match="rd.Sensor"):
        rd.simulate(
            arm,
            [0, 0],
            [0, 0],
            0.1,
            controller=lambda t, q, qd: -qd,
            control_dt=1e-3,
            sensor={"resolution": 1e-3},
        )
    with pytest.raises(InputError, match="entries"):
        rd.simulate(
            arm,
            [0, 0],
            [0, 0],
            0.1,
            controller=lambda t, q, qd: -qd,
            control_dt=1e-3,
            sensor=rd.Sensor(resolution=[1e-3, 1e-3, 1e-3]),
        )


def test_a_controller_with_memory_updates_on_what_it_saw_and_the_state_stays_true() -> None:
    arm = rd.load("elbow")
    law = rd.control.PID(arm, [0.5, -0.3], 100.0, 50.0, 20.0, period=1e-3)
    traj = rd.simulate(arm, [0, 0], [0, 0], 0.5, controller=law, sensor=rd.Sensor(delay=5))
    ideal = rd.simulate(arm, [0, 0], [0, 0], 0.5, controller=law)
    assert not np.array_equal(traj.q, ideal.q)  # the delay changed the run
    # the integral state integrates the error the controller saw, not the true one
    seen_error = np.array([0.5, -0.3]) - traj.q_measured
    integral = np.cumsum(seen_error[:-1], axis=0) * 1e-3
    np.testing.assert_allclose(traj.controller_state[1:], integral, atol=1e-12)
