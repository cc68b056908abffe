"""The one run pipeline (robodyn/simulation/run.py): a single run is the batch of one, a batch
row is its single run, and the faults found where the two paths met (issue 23)."""

from __future__ import annotations

import numpy as np
import pytest

import robodyn as rd


class OneStateSampled(rd.control.Controller):
    """A sampled integrator written for one state: its update sums q over all entries (a
    stack of rows would mix the runs), while its output stacks row by row."""

    state_size = 1
    state_names = ["s"]
    period = 0.01

    def __init__(self, arm: rd.Manipulator) -> None:
        self.arm = arm

    def output(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
        return -20.0 * q - 5.0 * qd - z[..., :1]

    def update(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
        return z + self.period * np.array([np.sum(q)])


def test_a_sampled_controller_written_for_one_state_runs_per_row_in_a_batch() -> None:
    arm = rd.arms.elbow(g=0.0)
    Q0 = np.array([[0.3, -0.2], [0.1, 0.4], [-0.2, 0.1]])
    batch = rd.simulate_batch(arm, Q0, np.zeros((3, 2)), 0.3, controller=OneStateSampled(arm))
    for b in range(3):
        one = rd.simulate(arm, Q0[b], [0, 0], 0.3, controller=OneStateSampled(arm))
        np.testing.assert_allclose(batch.q[b], one.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.controller_state[b], one.controller_state, atol=1e-12)


def test_rows_that_agree_at_the_start_are_not_taken_for_a_stacking_controller() -> None:
    # a law written for one state (np.dot of a vector): same q0, different qd0
    arm = rd.arms.elbow(g=0.0)
    gains = np.array([[30.0, 2.0], [1.0, 20.0]])

    def law(t, q, qd):  # noqa: ANN001, ANN202
        return -np.dot(gains, q) - 4.0 * np.asarray(qd)

    Q0 = np.array([[0.2, 0.1], [0.2, 0.1]])
    QD0 = np.array([[0.0, 0.0], [0.5, -0.3]])
    batch = rd.simulate_batch(arm, Q0, QD0, 0.3, controller=law)
    for b in range(2):
        one = rd.simulate(arm, Q0[b], QD0[b], 0.3, controller=law)
        np.testing.assert_allclose(batch.q[b], one.q, rtol=0, atol=1e-12)


def test_a_batch_of_one_is_its_single_run_with_every_record() -> None:
    arm = rd.load("elbow")
    reference = rd.trajectory.quintic([0, 0], [0.4, -0.3], 0.2)
    pid = rd.control.PID(arm, reference, [2000.0, 500.0], 50.0, [100.0, 30.0], period=0.002)
    sensor = rd.Sensor(resolution=1e-4, noise=1e-5, delay=1, seed=3)
    limits = rd.Limits(upper=[0.3, np.inf], effort=[200.0, 200.0], restitution=0.2)
    kwargs = dict(controller=pid, limits=limits, sensor=sensor)

    def push(t):  # noqa: ANN001, ANN202
        return np.array([0.5 * np.sin(9 * t), 0.0])

    one = rd.simulate(arm, [0, 0], [0, 0], 0.3, disturbance=push, **kwargs)
    batch = rd.simulate_batch(arm, [[0, 0]], [[0, 0]], 0.3, disturbance=push, **kwargs)
    row = batch[0]
    for key in ("q", "qd", "qdd", "tau", "u", "energy", "controller_state", "tau_command"):
        np.testing.assert_allclose(getattr(row, key), getattr(one, key), rtol=0, atol=1e-9)
    np.testing.assert_allclose(row.limit_torque, one.limit_torque, atol=1e-9)
    np.testing.assert_allclose(row.q_measured, one.q_measured, atol=0)
    assert np.abs(one.limit_torque[:, 0]).max() > 0  # it rested on the stop


def test_a_plant_batch_row_with_a_disturbance_is_its_single_run() -> None:
    motor = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, L=1e-3, Jm=1e-4, Bm=1e-5, gear=20)
    plant = rd.actuated(rd.load("elbow"), [motor, None])

    def push(t):  # noqa: ANN001, ANN202
        return np.array([[0.2, 0.1], [-0.3, 0.0]]) * np.cos(5 * t)

    Q0 = np.array([[0.1, 0.0], [0.0, 0.2]])
    volts = rd.control.PD([5.0, 20.0], [0.5, 4.0], [0.3, 0.3])
    batch = rd.simulate_batch(plant, Q0, np.zeros((2, 2)), 0.2, controller=volts, disturbance=push)
    for b in range(2):
        one = rd.simulate(
            plant, Q0[b], [0, 0], 0.2, controller=volts, disturbance=lambda t, b=b: push(t)[b]
        )
        np.testing.assert_allclose(batch.q[b], one.q, rtol=0, atol=1e-10)
        np.testing.assert_allclose(batch.actuator_state[b], one.actuator_state, atol=1e-9)
        np.testing.assert_allclose(batch.energy[b], one.energy, atol=1e-9)


class Huge(rd.control.Controller):
    state_size = 10**6

    def output(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
        return np.zeros(2)


def test_a_run_too_large_to_record_is_refused_before_it_runs() -> None:
    with pytest.raises(rd.InputError, match=r"values a run may record"):
        rd.simulate(rd.arms.elbow(), [0, 0], [0, 0], 1.0, controller=Huge())


class BadStart(rd.control.Controller):
    state_size = 2

    def __init__(self, z0: object) -> None:
        self.z0 = z0

    def initial_state(self, q0, qd0):  # noqa: ANN001, ANN201
        return self.z0

    def output(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
        return np.zeros(2)


@pytest.mark.parametrize("z0", [[np.nan, 0.0], [0.0, np.inf], [1e60, 0.0]])
def test_a_non_finite_initial_state_says_so_not_a_wrong_shape(z0: list[float]) -> None:
    with pytest.raises(rd.InputError, match=r"NaN, infinity") as info:
        rd.simulate(rd.arms.elbow(), [0, 0], [0, 0], 0.1, controller=BadStart(z0))
    assert "shape (2,)" not in str(info.value.got)
    with pytest.raises(rd.InputError, match=r"gave shape \(3,\)"):
        rd.simulate(rd.arms.elbow(), [0, 0], [0, 0], 0.1, controller=BadStart([0.0, 0.0, 0.0]))


def test_a_user_law_refilling_one_array_is_recorded_per_step() -> None:
    out = np.zeros(2)

    def law(t, q, qd):  # noqa: ANN001, ANN202
        out[:] = -10.0 * np.asarray(q) - np.asarray(qd)
        return out

    traj = rd.simulate(rd.arms.elbow(g=0.0), [0.3, 0.1], [0, 0], 0.05, controller=law)
    expected = -10.0 * traj.q - traj.qd
    np.testing.assert_allclose(traj.tau, expected, atol=1e-12)


def test_a_pid_subclass_overriding_derivative_is_run_with_it() -> None:
    arm = rd.arms.elbow()

    class Halved(rd.control.PID):
        def derivative(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
            return 0.5 * super().derivative(t, q, qd, z)

    q_ref = np.array([0.4, -0.2])
    full = rd.simulate(arm, [0, 0], [0, 0], 0.2, controller=rd.control.PID(arm, q_ref, 50, 20, 10))
    half = rd.simulate(arm, [0, 0], [0, 0], 0.2, controller=Halved(arm, q_ref, 50, 20, 10))
    dt = np.diff(half.t)[:, None]
    # z' = e / 2: the recorded integral is half the quadrature of the recorded error
    e = q_ref - half.q
    integral = np.vstack([np.zeros(2), np.cumsum(0.5 * (e[1:] + e[:-1]) * dt, axis=0)])
    np.testing.assert_allclose(half.controller_state, 0.5 * integral, atol=2e-6)
    assert not np.allclose(half.controller_state, full.controller_state)


class NotAPair(rd.control.Controller):
    state_size = 2

    def __init__(self, answer: object) -> None:
        self.answer = answer

    def output(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
        return -np.asarray(q)

    def evaluate(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
        return self.answer


@pytest.mark.parametrize("answer", [(np.zeros(2), np.zeros(2), 1), np.zeros(2), None])
def test_an_evaluate_that_returns_no_pair_stops_the_run_saying_so(answer: object) -> None:
    with pytest.raises(rd.SimulationError, match=r"evaluate returned .*expected a pair"):
        rd.simulate(rd.arms.elbow(), [0, 0], [0, 0], 0.1, controller=NotAPair(answer))
    with pytest.raises(rd.SimulationError, match=r"evaluate returned .*expected a pair"):
        rd.simulate_batch(
            rd.arms.elbow(), np.zeros((2, 2)), np.zeros((2, 2)), 0.1, controller=NotAPair(answer)
        )


def test_per_run_gains_for_another_batch_size_are_an_input_error() -> None:
    arm = rd.arms.elbow()
    pid = rd.control.PID(arm, [0.4, -0.3], Kp=np.ones((3, 2)), Ki=1.0, Kv=1.0)
    with pytest.raises(rd.InputError, match=r"stacked rows of 2 runs"):
        rd.simulate_batch(arm, [[0, 0], [0.1, 0]], np.zeros((2, 2)), 0.1, controller=pid)


class Refusing(rd.control.Controller):
    """A PID with per-run gains (stacked rows) that refuses any state with q1 > 0.3 after t0."""

    state_size = 2

    def __init__(self, arm: rd.Manipulator, Kp: np.ndarray, after: float, rows: bool) -> None:
        self.pid = rd.control.PID(arm, [0.4, -0.3], Kp=Kp, Ki=10.0, Kv=20.0)
        self.after, self.takes_rows = after, rows

    def evaluate(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
        if t >= self.after and (np.atleast_2d(q)[:, 0] > 0.3).any():
            raise rd.RobodynError("refuse a row")
        return self.pid.evaluate(t, q, qd, z)

    def output(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
        return self.evaluate(t, q, qd, z)[0]


@pytest.mark.parametrize("after", [0.0, 0.05])
def test_a_stacked_law_refusing_one_row_stops_that_run_alone(after: float) -> None:
    arm = rd.arms.elbow()
    Kp = np.array([[100.0, 100.0], [300.0, 300.0], [50.0, 50.0]])
    Q0 = np.array([[0.0, 0.0], [0.35, 0.2], [0.2, 0.1]])
    batch = rd.simulate_batch(arm, Q0, Q0 * 0, 0.2, controller=Refusing(arm, Kp, after, True))
    assert list(batch.failed) == [1]
    for b in (0, 2):
        one = rd.simulate(arm, Q0[b], [0, 0], 0.2, controller=Refusing(arm, Kp[b], after, False))
        np.testing.assert_allclose(batch.q[b], one.q, rtol=0, atol=1e-12)
    per_row = rd.simulate_batch(arm, Q0, Q0 * 0, 0.2, controller=Refusing(arm, Kp[0], after, False))
    assert list(per_row.failed) == [1]  # the same runs stop whatever the declaration


def test_a_controller_period_that_is_no_multiple_of_the_step_is_named_as_such() -> None:
    class Digital(rd.control.Controller):
        period = 0.0015

        def output(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
            return np.zeros(2)

    with pytest.raises(rd.InputError, match=r"Digital\.period = 0\.0015 s must be a whole") as info:
        rd.simulate(rd.arms.elbow(), [0, 0], [0, 0], 0.1, controller=Digital())
    assert info.value.argument == "Digital.period"


def test_per_run_gains_in_a_single_run_point_to_simulate_batch() -> None:
    arm = rd.arms.elbow()
    pd = rd.control.PD(np.ones((2, 2)), np.ones((2, 2)), [0.3, 0.2])
    with pytest.raises(rd.SimulationError, match=r"per-run gains \(B, n\) are for"):
        rd.simulate(arm, [0, 0], [0, 0], 0.1, controller=pd)
    with pytest.raises(rd.InputError, match=r"integral_limit must be") as info:
        rd.control.PID(arm, [0, 0], 1.0, 1.0, 1.0, integral_limit=-1.0)
    assert "gain" not in str(info.value)
