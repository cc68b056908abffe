"""PassivityBased: the law against the dynamics it is written in, its Lyapunov function along
simulated runs (non-increasing, and its derivative the proof's), tracking, stacked states,
bad arguments."""

import numpy as np
import pytest

import robodyn as rd
from robodyn.errors import InputError

LAMBDA, KD = 5.0, 20.0


@pytest.fixture(scope="module")
def elbow():
    return rd.load("elbow")


@pytest.fixture(scope="module")
def reference():
    return rd.trajectory.sinusoid([0.3, -0.2], [0.5, 0.4], [0.5, 0.7])


@pytest.fixture(scope="module")
def run(elbow, reference):
    controller = rd.control.PassivityBased(elbow, reference, LAMBDA, KD)
    traj = rd.simulate(elbow, [0.6, 0.1], [0.0, 0.0], 6.0, dt=1e-3, controller=controller)
    return controller, traj


def _errors(reference, traj):
    desired = [reference(t) for t in traj.t]
    e = np.array([d[0] for d in desired]) - traj.q
    e_dot = np.array([d[1] for d in desired]) - traj.qd
    return e, e_dot


def test_passivity_based_torque_is_the_model_at_the_reference_minus_damping_on_s(elbow):
    rng = np.random.default_rng(0)
    reference = rd.trajectory.sinusoid(rng.normal(size=2), rng.normal(size=2), [0.4, 0.9])
    Lambda, Kd = np.array([3.0, 7.0]), np.array([11.0, 13.0])
    controller = rd.control.PassivityBased(elbow, reference, Lambda, Kd)
    for t in rng.uniform(0, 3, 5):
        q, qd = rng.normal(size=2), rng.normal(size=2)
        q_d, qd_d, qdd_d = reference(t)
        qd_r = qd_d + Lambda * (q_d - q)
        qdd_r = qdd_d + Lambda * (qd_d - qd)
        s = qd - qd_r
        expected = elbow.M(q) @ qdd_r + elbow.C(q, qd) @ qd_r + elbow.G(q) + elbow.F(qd) - Kd * s
        np.testing.assert_allclose(controller(t, q, qd), expected, rtol=1e-10, atol=1e-10)


@pytest.mark.slow
def test_passivity_based_tracks_the_elbows_sinusoid_from_an_offset_start(reference, run):
    _, traj = run
    e, _ = _errors(reference, traj)
    assert np.abs(e[0]).max() == pytest.approx(0.3)
    assert np.abs(e[-1]).max() < 1e-6


def test_passivity_based_lyapunov_function_never_increases_along_a_run(run):
    controller, traj = run
    V = np.array([controller.lyapunov(t, q, qd, None) for t, q, qd in zip(traj.t, traj.q, traj.qd)])
    assert V[0] > 1.0
    assert np.diff(V).max() <= 1e-9 * V[0]
    assert V[-1] < 1e-12 * V[0]


def test_passivity_based_lyapunov_derivative_is_minus_the_proofs_quadratic_form(reference, run):
    controller, traj = run
    V = np.array([controller.lyapunov(t, q, qd, None) for t, q, qd in zip(traj.t, traj.q, traj.qd)])
    e, e_dot = _errors(reference, traj)
    dt = traj.t[1] - traj.t[0]
    measured = (V[2:] - V[:-2]) / (2 * dt)  # central differences along the run
    proof = -(KD * e_dot**2 + LAMBDA * KD * LAMBDA * e**2).sum(axis=1)[1:-1]
    early = slice(0, 1000)  # where V is large enough for differences to mean something
    np.testing.assert_allclose(measured[early], proof[early], rtol=1e-3, atol=1e-6)


def test_passivity_based_lyapunov_of_given_parameters_uses_their_inertia(elbow, reference):
    heavy = rd.arms.elbow(m2=2)
    controller = rd.control.PassivityBased(elbow, reference, LAMBDA, KD)
    twin = rd.control.PassivityBased(heavy, reference, LAMBDA, KD)
    rng = np.random.default_rng(1)
    for _ in range(3):
        q, qd = rng.normal(size=2), rng.normal(size=2)
        mine = controller.lyapunov(0.3, q, qd, None, parameters=elbow.parameters())
        assert mine == pytest.approx(controller.lyapunov(0.3, q, qd, None), rel=1e-12)
        theirs = controller.lyapunov(0.3, q, qd, None, parameters=heavy.parameters())
        assert theirs == pytest.approx(twin.lyapunov(0.3, q, qd, None), rel=1e-12)


def test_passivity_based_stacked_states_answer_as_each_row(elbow, reference):
    rng = np.random.default_rng(2)
    Q, QD = rng.normal(size=(4, 2)), rng.normal(size=(4, 2))
    controller = rd.control.PassivityBased(elbow, reference, [4.0, 6.0], 15.0)
    np.testing.assert_allclose(
        controller(0.7, Q, QD), [controller(0.7, q, qd) for q, qd in zip(Q, QD)], rtol=1e-12
    )
    np.testing.assert_allclose(
        controller.lyapunov(0.7, Q, QD, None),
        [controller.lyapunov(0.7, q, qd, None) for q, qd in zip(Q, QD)],
        rtol=1e-12,
    )
    batch = rd.simulate_batch(elbow, Q[:2], QD[:2], 0.2, controller=controller)
    for b in range(2):
        alone = rd.simulate(elbow, Q[b], QD[b], 0.2, controller=controller)
        np.testing.assert_allclose(batch.q[b], alone.q, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize(
    ("Lambda", "Kd", "match"),
    [
        (np.nan, 1.0, "Lambda must be finite; got"),
        (1.0, -2.0, "Kd must be >= 0"),
        ([1.0, 2.0, 3.0], 1.0, r"Lambda must be .* shape \(2,\)"),
        (1.0, [[1.0, 2.0, 3.0]], r"Kd must be .*got shape \(1, 3\)"),
    ],
)
def test_passivity_based_rejects_bad_gains(elbow, reference, Lambda, Kd, match):
    with pytest.raises(InputError, match=match):
        rd.control.PassivityBased(elbow, reference, Lambda, Kd)


def test_passivity_based_rejects_what_is_no_arm_and_a_reference_of_other_size(reference):
    with pytest.raises(InputError, match="PassivityBased needs an arm"):
        rd.control.PassivityBased("elbow", reference, 1.0, 1.0)
    with pytest.raises(InputError, match="reference"):
        rd.control.PassivityBased(rd.load("ur5"), reference, 1.0, 1.0)


def test_passivity_based_lyapunov_rejects_parameters_of_wrong_size_and_bad_states(elbow, reference):
    controller = rd.control.PassivityBased(elbow, reference, 1.0, 1.0)
    with pytest.raises(InputError, match="parameters"):
        controller.lyapunov(0.0, [0, 0], [0, 0], None, parameters=np.ones(3))
    with pytest.raises(InputError, match="NaN"):
        controller(0.0, [np.nan, 0.0], [0.0, 0.0])
    with pytest.raises(InputError, match="q of shape"):
        controller(0.0, [0.0, 0.0, 0.0], [0.0, 0.0])


@pytest.mark.slow
def test_passivity_based_on_a_plant_of_dc_motors_tracks_through_their_voltages(reference):
    motor = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, L=0.0, gear=50)
    plant = rd.actuated(rd.load("elbow"), [motor, motor])
    law = rd.control.Voltage(plant, rd.control.PassivityBased(plant, reference, LAMBDA, KD))
    traj = rd.simulate(plant, [0.6, 0.1], [0.0, 0.0], 6.0, dt=1e-3, controller=law)
    e, _ = _errors(reference, traj)
    assert np.abs(e[-1]).max() < 1e-6
