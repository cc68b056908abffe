"""Controllers with memory (robodyn.control.Controller, PID) in rd.simulate and rd.simulate_batch.

Every expected value comes from the model or from the recorded run itself by an independent
computation (a root of the static balance, a quadrature of the recorded error, a closed-form
exponential), never typed in.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid
from scipy.optimize import fsolve

import robodyn as rd
from robodyn.errors import InputError, SimulationError

Q_REF = np.array([0.4, -0.3])


@pytest.fixture(scope="module")
def elbow() -> rd.Manipulator:
    return rd.load("elbow")


def _pd_rest(arm: rd.Manipulator, Kp: float) -> np.ndarray:
    """Where PD without gravity compensation comes to rest: Kp (q_ref - q) = G(q)."""
    return np.asarray(fsolve(lambda q: Kp * (Q_REF - q) - arm.G(q), Q_REF))


class Decay(rd.control.Controller):
    """No torque; a state z' = -rate z (z(t) = z0 exp(-rate t))."""

    state_size = 2
    state_names = ["a", "b"]

    def __init__(self, rate: float, period: float | None = None) -> None:
        self.rate, self.period = rate, period

    def initial_state(self, q0: np.ndarray, qd0: np.ndarray) -> np.ndarray:
        return np.array([1.0, -2.0])

    def output(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
        return np.zeros(np.shape(q))

    def derivative(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
        return -self.rate * z


def test_pd_leaves_the_static_gravity_error_and_pid_removes_it(elbow: rd.Manipulator) -> None:
    Kp, Kv, Ki = 200.0, 40.0, 400.0
    pd = rd.simulate(elbow, Q_REF, [0, 0], 6.0, controller=rd.control.PD(Kp, Kv, Q_REF))
    rest = _pd_rest(elbow, Kp)
    assert np.abs(rest - Q_REF).max() > 1e-2  # gravity bends a PD noticeably
    np.testing.assert_allclose(pd.q[-1], rest, atol=1e-6)
    pid = rd.control.PID(elbow, Q_REF, Kp, Ki, Kv)
    traj = rd.simulate(elbow, Q_REF, [0, 0], 6.0, controller=pid)
    assert np.abs(traj.q[-1] - Q_REF).max() < 1e-5
    # at rest e = 0 and the integral carries gravity: Ki z = G(q_ref)
    np.testing.assert_allclose(Ki * traj.controller_state[-1], elbow.G(Q_REF), rtol=1e-4)
    assert traj.controller_state_names == ["theta1.integral", "theta2.integral"]


def test_the_recorded_integral_is_the_quadrature_of_the_recorded_error(
    elbow: rd.Manipulator,
) -> None:
    pid = rd.control.PID(elbow, rd.trajectory.quintic([0, 0], Q_REF, 1.0), 100.0, 50.0, 20.0)
    traj = rd.simulate(elbow, [0.1, 0.0], [0, 0], 1.5, controller=pid)
    e = np.array([pid.reference(t)[0] for t in traj.t]) - traj.q
    integral = cumulative_trapezoid(e, traj.t, axis=0, initial=0.0)
    np.testing.assert_allclose(traj.controller_state, integral, atol=1e-7)


def test_a_controller_state_is_integrated_at_rk4_accuracy_and_by_solve_ivp(
    elbow: rd.Manipulator,
) -> None:
    exact = np.exp(-3.0 * np.linspace(0, 1, 101))[:, None] * np.array([1.0, -2.0])
    rk4 = rd.simulate(elbow, Q_REF, [0, 0], 1.0, dt=0.01, controller=Decay(3.0))
    np.testing.assert_allclose(rk4.controller_state, exact, atol=1e-8)
    dop = rd.simulate(elbow, Q_REF, [0, 0], 1.0, dt=0.01, controller=Decay(3.0), method="DOP853")
    np.testing.assert_allclose(dop.controller_state, exact, atol=1e-8)
    np.testing.assert_allclose(dop.q, rk4.q, atol=1e-6)


def test_pid_under_rk4_and_an_adaptive_method_agree(elbow: rd.Manipulator) -> None:
    pid = rd.control.PID(elbow, Q_REF, 100.0, 50.0, 20.0)
    a = rd.simulate(elbow, [0, 0], [0, 0], 1.0, controller=pid)
    b = rd.simulate(elbow, [0, 0], [0, 0], 1.0, controller=pid, method="RK45", rtol=1e-10)
    np.testing.assert_allclose(a.q, b.q, atol=1e-7)
    np.testing.assert_allclose(a.controller_state, b.controller_state, atol=1e-7)


def test_a_sampled_pid_sums_the_error_at_its_samples_and_holds_its_output(
    elbow: rd.Manipulator,
) -> None:
    T = 0.01
    pid = rd.control.PID(elbow, Q_REF, 100.0, 50.0, 20.0, period=T)
    traj = rd.simulate(elbow, [0, 0], [0, 0], 0.5, dt=1e-3, controller=pid)
    samples = np.arange(0, len(traj.t) - 1, 10)
    e = Q_REF - traj.q[samples]
    z = traj.controller_state[samples]
    np.testing.assert_allclose(z[1:], z[:-1] + T * e[:-1], atol=1e-14)
    for k in samples[:-1]:  # held between samples, and the output used z_k
        np.testing.assert_array_equal(traj.u[k : k + 10], np.tile(traj.u[k], (10, 1)))
        expected = pid.output(traj.t[k], traj.q[k], traj.qd[k], traj.controller_state[k])
        np.testing.assert_allclose(traj.u[k], expected, atol=1e-12)


def test_any_continuous_controller_runs_digitally_by_its_period(elbow: rd.Manipulator) -> None:
    traj = rd.simulate(elbow, Q_REF, [0, 0], 1.0, dt=0.01, controller=Decay(3.0, period=0.1))
    z = traj.controller_state[::10]
    np.testing.assert_allclose(z, (1 - 0.3) ** np.arange(11)[:, None] * [1.0, -2.0], atol=1e-12)


def test_pid_anti_windup_keeps_the_integral_inside_its_limit(elbow: rd.Manipulator) -> None:
    limit = 0.05
    far = Q_REF + 1.0
    pid = rd.control.PID(elbow, far, 10.0, 100.0, 5.0, integral_limit=limit)
    traj = rd.simulate(elbow, [0, 0], [0, 0], 2.0, controller=pid)
    step = 1e-3 * np.abs(far - traj.q).max()  # what one step may add past the limit
    assert np.abs(traj.controller_state).max() <= limit + step
    k = len(traj.t) // 2
    clamped = np.clip(traj.controller_state[k], -limit, limit)
    np.testing.assert_allclose(traj.u[k], pid.output(traj.t[k], traj.q[k], traj.qd[k], clamped))
    unlimited = rd.control.PID(elbow, far, 10, 100, 5)
    free = rd.simulate(elbow, [0, 0], [0, 0], 2.0, controller=unlimited)
    assert np.abs(free.controller_state).max() > 2 * limit
    sampled = rd.control.PID(elbow, far, 10.0, 100.0, 5.0, integral_limit=limit, period=0.01)
    traj = rd.simulate(elbow, [0, 0], [0, 0], 2.0, controller=sampled)
    assert np.abs(traj.controller_state).max() <= limit


def test_the_controller_state_is_saved_loaded_and_written_to_csv(
    elbow: rd.Manipulator, tmp_path
) -> None:
    traj = rd.simulate(elbow, [0, 0], [0, 0], 0.2, controller=rd.control.PID(elbow, Q_REF, 1, 2, 3))
    back = rd.Trajectory.load(traj.save(tmp_path / "run.npz"))
    np.testing.assert_array_equal(back.controller_state, traj.controller_state)
    assert back.controller_state_names == traj.controller_state_names
    with traj.to_csv(tmp_path / "run.csv").open() as stream:
        rows = list(csv.reader(stream))
    assert rows[0][-2:] == ["controller_theta1.integral", "controller_theta2.integral"]
    np.testing.assert_allclose(np.array(rows[1:], dtype=float)[:, -2:], traj.controller_state)


def test_a_plain_callable_stays_a_controller_and_records_no_state(elbow: rd.Manipulator) -> None:
    def law(t, q, qd):  # noqa: ANN001, ANN202
        return elbow.G(q) - 5.0 * qd

    traj = rd.simulate(elbow, Q_REF, [0, 0], 0.2, controller=law)
    assert traj.controller_state.shape == (len(traj.t), 0)
    np.testing.assert_allclose(traj.q, np.tile(Q_REF, (len(traj.t), 1)), atol=1e-12)


def test_a_batch_of_pid_runs_equals_simulate_of_each_row(elbow: rd.Manipulator) -> None:
    rng = np.random.default_rng(0)
    Q0 = rng.uniform(-0.5, 0.5, (4, 2))
    Kp = rng.uniform(50, 150, (4, 2))
    pid = rd.control.PID(elbow, Q_REF, Kp, 30.0, 20.0)
    batch = rd.simulate_batch(elbow, Q0, np.zeros((4, 2)), 0.5, controller=pid)
    assert batch.controller_state.shape == (4, len(batch.t), 2)
    for b in range(4):
        one = rd.simulate(
            elbow, Q0[b], [0, 0], 0.5, controller=rd.control.PID(elbow, Q_REF, Kp[b], 30, 20)
        )
        np.testing.assert_allclose(batch.q[b], one.q, atol=1e-12)
        np.testing.assert_allclose(batch.controller_state[b], one.controller_state, atol=1e-12)
        np.testing.assert_allclose(batch.energy[b], one.energy, atol=1e-10)
    sampled = rd.control.PID(elbow, Q_REF, 100.0, 30.0, 20.0, period=0.01)
    batch = rd.simulate_batch(elbow, Q0, np.zeros((4, 2)), 0.3, controller=sampled)
    one = rd.simulate(elbow, Q0[2], [0, 0], 0.3, controller=sampled)
    np.testing.assert_allclose(batch.q[2], one.q, atol=1e-12)
    np.testing.assert_allclose(batch.u[2], one.u, atol=1e-12)


def test_a_batch_of_plants_with_disturbances_equals_simulate_of_each_row(
    elbow: rd.Manipulator,
) -> None:
    motor = rd.actuators.DCMotor(Km=0.5, Kb=0.5, R=1.0, L=0.01, Jm=1e-3, Bm=1e-3, gear=10.0)
    plant = rd.actuated(elbow, [motor, motor])
    rng = np.random.default_rng(1)
    Q0, Z0 = rng.uniform(-0.3, 0.3, (3, 2)), rng.uniform(-1, 1, (3, 2))

    def volts(t, q, qd):  # noqa: ANN001, ANN202
        return 5.0 * (Q_REF - q) - 1.0 * qd

    def push(t):  # noqa: ANN001, ANN202
        return np.array([0.3 * np.sin(5 * t), -0.2])

    batch = rd.simulate_batch(
        plant, Q0, np.zeros((3, 2)), 0.3, controller=volts, actuator_state0=Z0, disturbance=push
    )
    for b in range(3):
        one = rd.simulate(
            plant, Q0[b], [0, 0], 0.3, controller=volts, actuator_state0=Z0[b], disturbance=push
        )
        for key in ("q", "qd", "tau", "u", "actuator_state", "energy"):
            np.testing.assert_allclose(getattr(batch, key)[b], getattr(one, key), atol=1e-10)
        run = batch[b]
        assert run.actuator_state_names == one.actuator_state_names


def test_a_controller_built_on_a_nominal_model_runs_on_another_plant(
    elbow: rd.Manipulator,
) -> None:
    heavy = rd.arms.elbow(m2=2.0)
    control = rd.control.ComputedTorque(elbow, rd.trajectory.quintic([0, 0], Q_REF, 1), 100, 20)
    exact = rd.simulate(elbow, [0, 0], [0, 0], 1.5, controller=control)
    wrong = rd.simulate(heavy, [0, 0], [0, 0], 1.5, controller=control)
    assert np.abs(exact.q[-1] - Q_REF).max() < 1e-6
    assert np.abs(wrong.q[-1] - Q_REF).max() > 1e-3  # the model error shows


class Broken(rd.control.Controller):
    state_size = 1
    state_names = ["z"]

    def __init__(self, part: str, value: object, period: float | None = None) -> None:
        self.part, self.value, self.period = part, value, period

    def output(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
        return self.value if self.part == "output" and t > 0.05 else np.zeros(2)

    def derivative(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
        return self.value if self.part == "derivative" and t > 0.05 else np.zeros(1)

    def update(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
        return self.value if self.part == "update" and t > 0.05 else z


@pytest.mark.parametrize(
    ("part", "period"), [("output", None), ("derivative", None), ("update", 0.01)]
)
@pytest.mark.parametrize("value", [None, [np.nan], np.zeros(3), "x"])
def test_a_bad_controller_output_stops_the_run_naming_the_time(
    elbow: rd.Manipulator, part: str, period: float | None, value: object
) -> None:
    with pytest.raises(SimulationError, match=rf"stopped at t = 0\.0[56].*controller's {part}"):
        rd.simulate(elbow, [0, 0], [0, 0], 0.2, controller=Broken(part, value, period))


def test_a_bad_controller_row_in_a_batch_stops_that_run_only(elbow: rd.Manipulator) -> None:
    class Row(rd.control.PID):
        def derivative(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
            out = super().derivative(t, q, qd, z)
            if t > 0.1:
                out[1] = np.nan
            return out

    batch = rd.simulate_batch(
        elbow, np.zeros((2, 2)), np.zeros((2, 2)), 0.3, controller=Row(elbow, Q_REF, 1, 1, 1)
    )
    assert set(batch.failed) == {1}
    assert np.isfinite(batch.q).all()
    assert np.abs(np.diff(batch.q[0], axis=0)).max() > 0


def test_bad_controller_declarations_are_refused_up_front(elbow: rd.Manipulator) -> None:
    class Names(Decay):
        state_names = ["only one"]

    with pytest.raises(InputError, match="state_names has 1 names for state_size = 2"):
        rd.simulate(elbow, [0, 0], [0, 0], 0.1, controller=Names(1.0))

    class Start(Decay):
        def initial_state(self, q0, qd0):  # noqa: ANN001, ANN202
            return np.zeros(3)

    with pytest.raises(InputError, match=r"initial_state gave shape \(3,\)"):
        rd.simulate(elbow, [0, 0], [0, 0], 0.1, controller=Start(1.0))

    class Reads(Decay):
        uses_actuator_state = True

    with pytest.raises(InputError, match="bare arm: run it on a plant"):
        rd.simulate(elbow, [0, 0], [0, 0], 0.1, controller=Reads(1.0))
    with pytest.raises(InputError, match="whole multiple of the step"):
        rd.simulate(elbow, [0, 0], [0, 0], 0.1, controller=Decay(1.0, period=0.0015))
    with pytest.raises(InputError, match="differs from the controller's period"):
        rd.simulate(elbow, [0, 0], [0, 0], 0.1, controller=Decay(1.0, period=0.01), control_dt=0.02)
    with pytest.raises(InputError, match="callable .* or an rd.control.Controller"):
        rd.simulate(elbow, [0, 0], [0, 0], 0.1, controller=3)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"Ki": np.nan}, "Ki must be finite; got"),
        ({"Ki": -1.0}, "Ki must be >= 0"),
        ({"integral_limit": 0.0}, "integral_limit must be > 0"),
        ({"integral_limit": [1.0, 2.0, 3.0]}, "integral_limit must be a finite scalar"),
        ({"period": -0.1}, "period"),
        ({"period": "fast"}, "period"),
    ],
)
def test_pid_refuses_bad_parameters(elbow: rd.Manipulator, kwargs: dict, match: str) -> None:
    args = {"Kp": 1.0, "Ki": 1.0, "Kv": 1.0, **kwargs}
    with pytest.raises(InputError, match=match):
        rd.control.PID(elbow, Q_REF, **args)


def test_pid_called_directly_checks_the_state_shape(elbow: rd.Manipulator) -> None:
    pid = rd.control.PID(elbow, Q_REF, 1.0, 1.0, 1.0)
    np.testing.assert_allclose(pid(0.0, Q_REF, [0, 0]), [0, 0])
    with pytest.raises(InputError, match="PID got q of shape"):
        pid(0.0, [1.0, 2.0, 3.0], [0, 0, 0])


@pytest.mark.parametrize(
    ("q", "qd", "match"),
    [
        ([np.nan, 0.0], [0.0, 0.0], "got q with NaN or infinity"),
        ([0.0, 0.0], [np.inf, 0.0], "got qd with NaN or infinity"),
        ([0.0, 0.0, 0.0], [0.0, 0.0], r"got q of shape \(3,\); it was built for 2 joints"),
        ([0.0, 0.0], [0.0], r"got qd of shape \(1,\)"),
        (np.zeros((3, 2)), np.zeros((2, 2)), r"q of shape \(3, 2\) and qd of shape \(2, 2\)"),
    ],
)
def test_joint_controllers_called_directly_refuse_bad_states(
    elbow: rd.Manipulator, q: object, qd: object, match: str
) -> None:
    for controller in (
        rd.control.PD(1.0, 1.0, Q_REF),
        rd.control.PDGravity(elbow, 1.0, 1.0, Q_REF),
        rd.control.ComputedTorque(elbow, Q_REF, 1.0, 1.0),
        rd.control.PID(elbow, Q_REF, 1.0, 1.0, 1.0),
    ):
        expected = match
        if isinstance(controller, rd.control.ComputedTorque) and "NaN" in match:
            expected = "NaN or infinity"  # the arm's own check names the joint
        if isinstance(controller, rd.control.ComputedTorque) and "got qd of shape" in match:
            expected = r"qd has shape \(1,\)"  # it broadcasts: the arm's ID refuses it
        with pytest.raises(InputError, match=expected):
            controller(0.0, q, qd)


class OneState(rd.control.Controller):
    """Written for one state only: z[0] and q[1] would broadcast wrongly on (B, n) blocks."""

    state_size = 1
    state_names = ["lag"]

    def output(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
        return np.array([50.0 * (0.3 - q[0]) - 10.0 * qd[0] - z[0], -20.0 * q[1] - 5.0 * qd[1]])

    def derivative(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
        return np.array([q[0] - z[0]])


def test_a_controller_written_for_one_state_runs_row_by_row_in_a_batch(
    elbow: rd.Manipulator,
) -> None:
    rng = np.random.default_rng(3)
    Q0 = rng.uniform(-0.3, 0.3, (3, 2))
    batch = rd.simulate_batch(elbow, Q0, np.zeros((3, 2)), 0.3, controller=OneState())
    for b in range(3):
        one = rd.simulate(elbow, Q0[b], [0, 0], 0.3, controller=OneState())
        np.testing.assert_allclose(batch.q[b], one.q, atol=1e-12)
        np.testing.assert_allclose(batch.controller_state[b], one.controller_state, atol=1e-12)


@pytest.mark.slow
def test_the_pi_current_loop_runs_in_a_batch_as_in_single_runs(elbow: rd.Manipulator) -> None:
    motor = rd.actuators.DCMotor(Km=0.5, Kb=0.5, R=1.0, L=0.01, Jm=1e-3, Bm=1e-3, gear=10.0)
    plant = rd.actuated(elbow, [motor, motor])
    law = rd.control.CurrentLoop(
        plant, rd.control.PDGravity(plant, 50.0, 10.0, Q_REF), gain=5.0, integral_gain=50.0
    )
    Q0 = np.array([[0.0, 0.0], [0.2, -0.1]])
    batch = rd.simulate_batch(plant, Q0, np.zeros((2, 2)), 0.2, dt=1e-4, controller=law)
    for b in range(2):
        one = rd.simulate(plant, Q0[b], [0, 0], 0.2, dt=1e-4, controller=law)
        np.testing.assert_allclose(batch.q[b], one.q, atol=1e-12)
        np.testing.assert_allclose(batch.controller_state[b], one.controller_state, atol=1e-12)
    assert np.abs(batch.controller_state).max() > 0  # the integral moved


@pytest.mark.parametrize("huge", [10**400, -(10**400)])
def test_computed_torque_refuses_integers_too_large_for_a_float(
    elbow: rd.Manipulator, huge: int
) -> None:
    control = rd.control.ComputedTorque(elbow, Q_REF, 1.0, 1.0)
    with pytest.raises(InputError):
        control(0.0, [huge, 0], [0, 0])
    with pytest.raises(InputError):
        control(0.0, [0, 0], [0, huge])


def test_a_controller_with_an_arm_refuses_states_of_another_joint_count():
    arm = rd.load("elbow")
    law = rd.control.PID(arm, [0.0, 0.0], 1.0, 1.0, 1.0)
    with pytest.raises(rd.InputError, match="has 2 joints"):
        law.initial_state(np.zeros(3), np.zeros(3))
    with pytest.raises(rd.InputError, match="2 joints"):
        law.output(0.0, np.zeros(3), np.zeros(3), np.zeros(2))


class _CountingReference:
    def __init__(self, reference):
        self.reference, self.calls = reference, 0

    def __call__(self, t):
        self.calls += 1
        return self.reference(t)


@pytest.mark.parametrize("limit", [None, 0.02])
def test_pid_evaluate_is_output_and_derivative_from_one_reference_call(
    elbow: rd.Manipulator, limit: float | None
) -> None:
    reference = _CountingReference(rd.trajectory.sinusoid([0.3, -0.2], [0.4, 0.5], [0.5, 0.8]))
    pid = rd.control.PID(elbow, reference, 100.0, 50.0, 20.0, integral_limit=limit)
    rng = np.random.default_rng(5)
    for _ in range(4):
        q, qd, z = rng.normal(size=2), rng.normal(size=2), rng.uniform(-0.03, 0.03, 2)
        reference.calls = 0
        u, zdot = pid.evaluate(0.4, q, qd, z)
        assert reference.calls == 1
        np.testing.assert_array_equal(u, pid.output(0.4, q, qd, z))
        np.testing.assert_array_equal(zdot, pid.derivative(0.4, q, qd, z))
