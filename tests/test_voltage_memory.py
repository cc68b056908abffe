"""rd.control.Voltage forwards the memory of a torque law: SlotineLi built on the nominal
elbow's DC-motor plant, run in volts on a plant carrying an unknown payload, tracks ten times
better than computed torque on the same wrong model; its recorded state is the estimate, and a
batch row is the single run. A memoryless law's voltages are the L = 0 inversion."""

import numpy as np
import pytest

import robodyn as rd

LAMBDA, KD, GAMMA = 5.0, 50.0, 10.0
MOTOR = dict(Km=0.5, Kb=0.5, R=1.0, Jm=1e-3, Bm=1e-3, gear=10.0)


@pytest.fixture(scope="module")
def motor():
    return rd.actuators.DCMotor(**MOTOR)


@pytest.fixture(scope="module")
def nominal(motor):
    return rd.actuated(rd.load("elbow"), [motor, motor])


@pytest.fixture(scope="module")
def loaded(motor):
    return rd.actuated(rd.load("elbow").with_payload(1.0), [motor, motor])


@pytest.fixture(scope="module")
def reference():
    return rd.trajectory.sinusoid([0.3, -0.2], [0.8, 0.8], [0.5, 0.8])


def _tracking_error(reference, traj):
    return np.abs(np.array([reference(t)[0] for t in traj.t]) - traj.q).max(axis=1)


@pytest.fixture(scope="module")
def adaptive_run(nominal, loaded, reference):
    law = rd.control.Voltage(nominal, rd.control.SlotineLi(nominal, reference, LAMBDA, KD, GAMMA))
    q0, qd0, _ = reference(0.0)
    return law, rd.simulate(loaded, q0, qd0, 12.0, dt=2e-3, controller=law)


@pytest.mark.slow
def test_voltage_of_slotine_li_tracks_a_loaded_plant_ten_times_better_than_computed_torque(
    nominal, loaded, reference, adaptive_run
):
    _, traj = adaptive_run
    computed = rd.control.Voltage(
        nominal, rd.control.ComputedTorque(nominal, reference, LAMBDA**2, 2 * LAMBDA)
    )
    q0, qd0, _ = reference(0.0)
    wrong = rd.simulate(loaded, q0, qd0, 12.0, dt=2e-3, controller=computed)
    last = slice(-1000, None)  # the last 2 s
    adaptive = _tracking_error(reference, traj)[last].max()
    fixed = _tracking_error(reference, wrong)[last].max()
    assert adaptive < 2e-3
    assert adaptive < fixed / 10


def test_voltage_of_slotine_li_has_its_memory_and_records_the_estimate(nominal, adaptive_run):
    law, traj = adaptive_run
    inner = law.torque_controller
    assert isinstance(law, rd.control.Controller)
    assert law.state_size == inner.state_size == len(nominal.parameter_names())
    assert law.period is None and not law.uses_actuator_state
    assert list(traj.controller_state_names) == list(nominal.parameter_names())
    np.testing.assert_array_equal(traj.controller_state[0], nominal.parameters())
    assert not np.allclose(traj.controller_state[-1], nominal.parameters())  # it learned


def test_voltage_output_is_the_inversion_of_the_laws_output_and_its_derivative_the_laws(
    nominal, adaptive_run
):
    law, traj = adaptive_run
    inner = law.torque_controller
    rng = np.random.default_rng(3)
    per_torque = MOTOR["R"] / (MOTOR["gear"] * MOTOR["Km"])
    for _ in range(3):
        q, qd = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        z = nominal.parameters() * rng.uniform(0.5, 1.5, len(nominal.parameters()))
        t = float(rng.uniform(0, 5))
        tau = inner.output(t, q, qd, z)
        np.testing.assert_allclose(law.output(t, q, qd, z), per_torque * tau, rtol=1e-12)
        np.testing.assert_array_equal(law.derivative(t, q, qd, z), inner.derivative(t, q, qd, z))
        u, zdot = law.evaluate(t, q, qd, z)
        np.testing.assert_allclose(u, per_torque * tau, rtol=1e-12)
        np.testing.assert_array_equal(zdot, inner.derivative(t, q, qd, z))
    np.testing.assert_array_equal(law.initial_state(q, qd), inner.initial_state(q, qd))


def test_voltage_of_a_memoryless_law_is_the_l0_inversion_of_its_torques(loaded, reference):
    computed = rd.control.ComputedTorque(loaded, reference, 25.0, 10.0)
    law = rd.control.Voltage(loaded, computed)
    assert law.state_size == 0
    per_torque = MOTOR["R"] / (MOTOR["gear"] * MOTOR["Km"])

    def by_hand(t, q, qd):  # L = 0: v = R tau / (gear Km), the back-EMF inside tau's model
        return per_torque * computed(t, q, qd)

    q0, qd0, _ = reference(0.0)
    traj = rd.simulate(loaded, q0 + 0.1, qd0, 1.0, dt=1e-3, controller=law)
    hand = rd.simulate(loaded, q0 + 0.1, qd0, 1.0, dt=1e-3, controller=by_hand)
    np.testing.assert_array_equal(traj.q, hand.q)
    np.testing.assert_array_equal(traj.qd, hand.qd)
    assert traj.controller_state.shape[1] == 0


def test_voltage_of_a_law_whose_output_is_garbage_names_the_time(nominal, reference):
    class Broken(rd.control.Controller):
        state_size, state_names = 1, ["x"]

        def output(self, t, q, qd, z, **kwargs):
            return None

    law = rd.control.Voltage(nominal, Broken())
    with pytest.raises(rd.SimulationError, match=r"at t = 0.5 s the torque law returned None"):
        law.output(0.5, np.zeros(2), np.zeros(2), np.zeros(1))


@pytest.fixture(scope="module")
def inductive():
    motor = rd.actuators.DCMotor(**MOTOR, L=1e-2)
    return (
        rd.actuated(rd.load("elbow"), [motor, motor]),
        rd.actuated(rd.load("elbow").with_payload(1.0), [motor, motor]),
    )


@pytest.mark.slow
def test_current_loop_of_slotine_li_tracks_a_loaded_inductive_plant_ten_times_better(
    inductive, reference
):
    nominal, loaded = inductive
    adaptive = rd.control.SlotineLi(nominal, reference, LAMBDA, KD, GAMMA)
    computed = rd.control.ComputedTorque(nominal, reference, LAMBDA**2, 2 * LAMBDA)
    q0, qd0, _ = reference(0.0)
    errors, runs = [], []
    for law in (adaptive, computed):
        loop = rd.control.CurrentLoop(nominal, law, 20.0, 5.0)
        traj = rd.simulate(loaded, q0, qd0, 12.0, dt=1e-3, controller=loop)
        errors.append(_tracking_error(reference, traj)[-2000:].max())
        runs.append(traj)
    assert errors[0] < 2e-3
    assert errors[0] < errors[1] / 10
    names = list(nominal.parameter_names()) + ["theta1.i_error", "theta2.i_error"]
    assert list(runs[0].controller_state_names) == names
    np.testing.assert_array_equal(runs[0].controller_state[0, :-2], nominal.parameters())
    np.testing.assert_array_equal(runs[0].controller_state[0, -2:], 0.0)


def test_current_loop_of_a_law_with_memory_stacks_its_derivative_on_the_laws(inductive, reference):
    nominal, _ = inductive
    law = rd.control.SlotineLi(nominal, reference, LAMBDA, KD, GAMMA)
    loop = rd.control.CurrentLoop(nominal, law, 20.0, 5.0)
    plain = rd.control.CurrentLoop(nominal, lambda t, q, qd: law.output(t, q, qd, z), 20.0, 5.0)
    rng = np.random.default_rng(5)
    z = nominal.parameters() * rng.uniform(0.5, 1.5, len(nominal.parameters()))
    q, qd, s, xi = (rng.uniform(-1, 1, 2) for _ in range(4))
    zz = np.concatenate((z, xi))
    np.testing.assert_array_equal(
        loop.derivative(0.3, q, qd, zz, s=s)[:-2], law.derivative(0.3, q, qd, z)
    )
    np.testing.assert_allclose(
        loop.derivative(0.3, q, qd, zz, s=s)[-2:], plain.derivative(0.3, q, qd, xi, s=s)
    )
    np.testing.assert_allclose(loop.output(0.3, q, qd, zz, s=s), plain.output(0.3, q, qd, xi, s=s))


@pytest.mark.parametrize("kind", ["Voltage", "CurrentLoop"])
def test_a_batch_row_of_slotine_li_in_volts_equals_the_single_run(
    kind, nominal, loaded, inductive, reference
):
    if kind == "CurrentLoop":
        nominal, loaded = inductive
    law = rd.control.SlotineLi(nominal, reference, LAMBDA, KD, GAMMA)
    volts = getattr(rd.control, kind)(nominal, law)
    Q0, QD0 = np.array([[0.3, -0.2], [0.5, 0.1]]), np.zeros((2, 2))
    batch = rd.simulate_batch(loaded, Q0, QD0, 0.1, dt=1e-3, controller=volts)
    for b in range(2):
        alone = rd.simulate(loaded, Q0[b], QD0[b], 0.1, dt=1e-3, controller=volts)
        np.testing.assert_allclose(batch.q[b], alone.q, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(
            batch.controller_state[b], alone.controller_state, rtol=1e-10, atol=1e-12
        )


def test_current_loop_refuses_a_sampled_torque_law_with_memory(inductive, reference):
    nominal, _ = inductive
    pid = rd.control.PID(nominal, [0.1, 0.2], 5.0, 1.0, 1.0, period=1e-3)
    with pytest.raises(rd.InputError, match=r"CurrentLoop is continuous.*PID.*period = 0.001"):
        rd.control.CurrentLoop(nominal, pid)


class _Digital(rd.control.Controller):
    """A stateless digital torque law: sampled every 10 ms, no memory."""

    period = 0.01

    def output(self, t, q, qd, z, **kwargs):
        return 30.0 * (np.array([0.4, -0.3]) - q) - 5.0 * qd + np.sin(40.0 * t)


class _DigitalSensing(_Digital):
    uses_actuator_state = True  # it reads the currents


def test_voltage_of_a_stateless_digital_law_keeps_its_period_and_actuator_state_use(nominal):
    law = rd.control.Voltage(nominal, _DigitalSensing())
    assert law.period == 0.01 and law.uses_actuator_state is True and law.state_size == 0
    assert rd.control.Voltage(nominal, _Digital()).uses_actuator_state is False


def test_voltage_of_a_stateless_digital_law_holds_its_inputs_between_samples(nominal):
    law = rd.control.Voltage(nominal, _Digital())
    traj = rd.simulate(nominal, [0.1, 0.2], [0.0, 0.0], 0.1, dt=1e-3, controller=law)
    held = traj.u[:-1].reshape(10, 10, 2)  # ten samples of 10 ms, 1 ms steps
    np.testing.assert_array_equal(held, np.broadcast_to(held[:, :1], held.shape))
    assert np.abs(np.diff(held[:, 0], axis=0)).max() > 0.1  # it moves from sample to sample
