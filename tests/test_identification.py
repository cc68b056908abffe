"""The regressor, the parameters and least-squares identification."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_state

import robodyn as rd


def _samples(arm, rng, count):
    states = [random_state(arm, rng) for _ in range(count)]
    q, qd, qdd = (np.array(x) for x in zip(*states))
    qd, qdd = 2 * qd, 5 * qdd
    tau = np.array([arm.inverse_dynamics(*s) for s in zip(q, qd, qdd)])
    return q, qd, qdd, tau


def test_regressor_times_parameters_is_inverse_dynamics(arm, rng):
    phi = arm.parameters()
    assert phi.shape == (13 * arm.n,) and len(arm.parameter_names()) == phi.size
    for _ in range(10):
        q, qd, qdd = random_state(arm, rng)
        W = arm.regressor(q, qd, qdd)
        assert W.shape == (arm.n, phi.size)
        np.testing.assert_allclose(W @ phi, arm.inverse_dynamics(q, qd, qdd), atol=1e-10)


def test_regressor_includes_friction(rng):
    arm = rd.arms.polar(damping=[0.3, 0.2], friction=[0.5, 0.1])
    names = arm.parameter_names()
    phi = arm.parameters()
    assert phi[names.index("theta.damping")] == 0.3 and phi[names.index("r.friction")] == 0.1
    q, qd, qdd = random_state(arm, rng)
    np.testing.assert_allclose(arm.regressor(q, qd, qdd) @ phi, arm.inverse_dynamics(q, qd, qdd))


def test_parameters_of_the_elbow_arm_are_its_point_masses():
    arm = rd.arms.elbow(m1=2.0, m2=0.5, a1=0.7, a2=1.1)
    phi = dict(zip(arm.parameter_names(), arm.parameters()))
    assert phi["link1.m"] == 2.0 and phi["link2.m"] == 0.5
    assert phi["link1.mcx"] == pytest.approx(2.0 * 0.7) and phi["link2.mcx"] == pytest.approx(0.55)
    assert phi["link2.Izz"] == pytest.approx(0.5 * 1.1**2)  # about the joint axis


def test_identification_from_noiseless_samples_predicts_fresh_torques(arm, rng):
    q, qd, qdd, tau = _samples(arm, rng, 12 * arm.n + 10)
    result = rd.identify(arm, q, qd, qdd, tau)
    assert result.residual_rms < 1e-9 and result.parameters.shape == arm.parameters().shape
    fresh_q, fresh_qd, fresh_qdd, fresh_tau = _samples(arm, rng, 20)
    for s, expected in zip(zip(fresh_q, fresh_qd, fresh_qdd), fresh_tau):
        predicted = arm.regressor(*s) @ result.parameters
        np.testing.assert_allclose(predicted, expected, atol=1e-8 * (1 + np.abs(expected).max()))
    # the base parameters are the true ones, combined
    np.testing.assert_allclose(
        result.base_matrix @ arm.parameters(), result.base_parameters, rtol=1e-7, atol=1e-9
    )


def test_elbow_base_parameters_are_the_textbook_combinations(rng):
    arm = rd.arms.elbow(m1=1.5, m2=0.5, a1=1.0, a2=1.0)
    result = rd.identify(arm, *_samples(arm, rng, 40))
    assert result.rank == 11  # 6 inertial + 2 friction x 2 joints + the armature of joint 2
    assert "link1.mcx + link2.m" in result.base_names


def test_identification_from_noisy_samples_degrades_gracefully(rng):
    arm = rd.load("ur5")
    q, qd, qdd, tau = _samples(arm, rng, 300)
    sigma = 0.05
    noisy = tau + sigma * rng.standard_normal(tau.shape)
    result = rd.identify(arm, q, qd, qdd, noisy)
    assert 0.8 * sigma < result.residual_rms < 1.1 * sigma
    fresh = _samples(arm, rng, 50)
    errors = np.array([arm.regressor(*s) @ result.parameters - t for *s, t in zip(*fresh)])
    assert np.sqrt(np.mean(errors**2)) < sigma  # better than one measurement


def test_identification_rejects_too_few_samples(rng):
    arm = rd.arms.elbow()
    with pytest.raises(rd.RobodynError, match=r"needs at least 6 samples \(11 identifiable"):
        rd.identify(arm, *_samples(arm, rng, 3))


def test_identification_rejects_samples_that_do_not_excite_the_arm(rng):
    arm = rd.arms.elbow()
    q, qd, qdd, tau = _samples(arm, rng, 40)
    qd[:] = qd[0]  # every sample at the same velocity: friction and Coriolis terms mix
    q[:] = q[0]
    qdd[:, 1] = 0.0
    with pytest.raises(rd.RobodynError, match="do not excite elbow enough"):
        rd.identify(arm, q, qd, qdd, tau)


@pytest.mark.parametrize(
    ("shapes", "match"),
    [
        (dict(q=(10, 3)), r"q has shape \(10, 3\), expected \(N, 2\)"),
        (dict(tau=(9, 2)), "same number of rows"),
        (dict(qd=(10,)), r"qd has shape \(10,\), expected \(N, 2\)"),
        (dict(q=(0, 2), qd=(0, 2), qdd=(0, 2), tau=(0, 2)), r"q has shape \(0, 2\)"),
    ],
)
def test_identification_rejects_mismatched_shapes(shapes, match):
    arm = rd.arms.elbow()
    arrays = {name: np.zeros(shapes.get(name, (10, 2))) for name in ("q", "qd", "qdd", "tau")}
    with pytest.raises(rd.InputError, match=match):
        rd.identify(arm, **arrays)


def test_identification_rejects_nan():
    arm = rd.arms.elbow()
    arrays = {name: np.ones((10, 2)) for name in ("q", "qd", "qdd", "tau")}
    arrays["tau"][3, 1] = np.nan
    with pytest.raises(rd.InputError, match="tau holds NaN"):
        rd.identify(arm, **arrays)


def test_regressor_rejects_bad_vectors():
    with pytest.raises(rd.InputError, match=r"qdd has shape \(3,\)"):
        rd.arms.elbow().regressor([0, 0], [0, 0], [0, 0, 0])


def test_identification_rejects_non_numbers():
    arm = rd.arms.elbow()
    arrays = {name: np.ones((10, 2)) for name in ("q", "qd", "qdd")}
    with pytest.raises(rd.InputError, match=r"tau must hold real numbers, got \[\['a', 'b'\]"):
        rd.identify(arm, **arrays, tau=[["a", "b"]] * 10)


@pytest.mark.parametrize("max_condition", ["x", float("nan"), -1.0, None, True])
def test_identification_rejects_a_bad_max_condition(rng, max_condition):
    arm = rd.arms.elbow()
    q, qd, qdd = (rng.standard_normal((20, 2)) for _ in range(3))
    tau = np.array([arm.inverse_dynamics(*s) for s in zip(q, qd, qdd)])
    with pytest.raises(rd.InputError, match="max_condition must be a finite number >= 1"):
        rd.identify(arm, q, qd, qdd, tau, max_condition=max_condition)
