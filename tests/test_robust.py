"""The robust law (rd.control.Robust): its torque against the arm's own M, C, G; its ultimate
bound on the elbow with a mass the model does not know; its Lyapunov function along runs (the
physics as the oracle); where a run leaves the bound's assumption; its errors."""

import numpy as np
import pytest

import robodyn as rd
from robodyn.control.robust import Robust
from robodyn.errors import InputError

NOMINAL = rd.load("elbow")
TRUE = rd.arms.elbow(m2=2)
REFERENCE = rd.trajectory.sinusoid([0.0, 0.0], [0.5, 0.5], 0.5)
SPEED, ACCELERATION = 3.0, 12.0  # what the runs below stay within (checked)


@pytest.fixture(scope="module")
def rho():
    return Robust.bound_from(NOMINAL, TRUE, speed=SPEED, acceleration=ACCELERATION)


def _run(controller, plant, q0, duration=4.0, qd0=(0.0, 0.0), dt=1e-3):
    return rd.simulate(plant, q0, qd0, duration, dt=dt, controller=controller)


def _signals(controller, traj):
    """e, s, qd_r, qdd_r per sample, each (N, n)."""
    e = np.array([controller.reference(t)[0] for t in traj.t]) - traj.q
    parts = [controller.references(t, q, qd) for t, q, qd in zip(traj.t, traj.q, traj.qd)]
    qd_r, qdd_r, s = (np.array(p) for p in zip(*parts))
    return e, s, qd_r, qdd_r


def test_robust_torque_is_the_passivity_law_minus_the_saturated_switching_term():
    rng = np.random.default_rng(0)
    rho, epsilon = 3.0, 0.2
    controller = Robust(NOMINAL, REFERENCE, [4.0, 6.0], [10.0, 20.0], rho, boundary_layer=epsilon)
    for _ in range(10):
        t, q, qd = rng.uniform(0, 2), rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
        q_d, qd_d, qdd_d = REFERENCE(t)
        Lambda, Kd = np.array([4.0, 6.0]), np.array([10.0, 20.0])
        qd_r = qd_d + Lambda * (q_d - q)
        qdd_r = qdd_d + Lambda * (qd_d - qd)
        s = qd - qd_r
        sat = s / epsilon if np.linalg.norm(s) <= epsilon else s / np.linalg.norm(s)
        expected = (
            NOMINAL.M(q) @ qdd_r + NOMINAL.C(q, qd) @ qd_r + NOMINAL.G(q) - Kd * s - rho * sat
        )
        np.testing.assert_allclose(controller(t, q, qd), expected, rtol=1e-10, atol=1e-10)


@pytest.mark.slow
def test_robust_keeps_the_elbow_error_inside_its_ultimate_bound_under_its_design_mismatch(
    rho,
):
    controller = Robust(NOMINAL, REFERENCE, 5.0, 20.0, rho, boundary_layer=0.5)
    traj = _run(controller, TRUE, [0.1, -0.05])
    report = controller.check(traj, TRUE)
    assert report.ok, str(report)
    e, s, qd_r, qdd_r = _signals(controller, traj)
    # the assumptions bound_from was given held along the run
    assert np.linalg.norm(traj.qd, axis=1).max() <= SPEED
    assert np.linalg.norm(qd_r, axis=1).max() <= SPEED
    assert np.linalg.norm(qdd_r, axis=1).max() <= ACCELERATION
    bound = controller.ultimate_bound(TRUE)
    steady = traj.t >= 3.0
    assert np.linalg.norm(s[steady], axis=1).max() <= bound["s"]
    assert np.linalg.norm(e[steady], axis=1).max() <= bound["e"]
    assert bound["delta"] <= controller.epsilon
    assert bound["rate"] * 1e-3 < 2.78  # the step resolves the layer (see robodyn.control.robust)


def test_robust_ultimate_bound_shrinks_with_the_boundary_layer(rho):
    wide = Robust(NOMINAL, REFERENCE, 5.0, 20.0, rho, boundary_layer=0.5).ultimate_bound(TRUE)
    thin = Robust(NOMINAL, REFERENCE, 5.0, 20.0, rho, boundary_layer=0.1).ultimate_bound(TRUE)
    assert thin["s"] < wide["s"] and thin["e"] < wide["e"]
    assert np.isclose(wide["e"] * 5.0, wide["s"])
    assert np.isclose(wide["s"], np.sqrt(wide["m2"] / wide["m1"]) * wide["delta"])


def test_robust_lyapunov_is_half_s_M_s_of_the_given_parameters():
    rng = np.random.default_rng(1)
    controller = Robust(NOMINAL, REFERENCE, 5.0, 10.0, 1.0)
    for _ in range(5):
        t, q, qd = rng.uniform(0, 2), rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
        _, _, s = controller.references(t, q, qd)
        for arm, parameters in ((TRUE, TRUE.parameters()), (NOMINAL, None)):
            V = controller.lyapunov(t, q, qd, np.zeros(0), parameters)
            assert np.isclose(V, 0.5 * s @ arm.M(q) @ s, rtol=1e-10)


def test_robust_lyapunov_decreases_along_runs_outside_the_boundary_layer(rho):
    controller = Robust(NOMINAL, REFERENCE, 5.0, 2.0, rho, boundary_layer=0.5)
    traj = _run(controller, TRUE, [0.0, 0.0], duration=0.1, qd0=(2.0, -2.0), dt=1e-4)
    assert controller.check(traj, TRUE).ok
    theta = TRUE.parameters()
    V = np.array(
        [controller.lyapunov(t, q, qd, [], theta) for t, q, qd in zip(traj.t, traj.q, traj.qd)]
    )
    _, s, _, _ = _signals(controller, traj)
    size = np.linalg.norm(s, axis=1)
    outside = (size[:-1] > controller.epsilon) & (size[1:] > controller.epsilon)
    assert outside.sum() > 50  # the run starts well outside the layer
    rate = np.diff(V) / np.diff(traj.t)
    # V' <= -Kd_min ||s||^2 outside the layer (the midpoint of each step, up to its error)
    middle = 0.5 * (size[:-1] ** 2 + size[1:] ** 2)
    assert (rate[outside] <= -controller.Kd.min() * middle[outside] * 0.99).all()


def test_robust_check_reports_a_run_whose_mismatch_exceeds_the_bound():
    heavy = rd.arms.elbow(m2=3)
    controller = Robust(NOMINAL, REFERENCE, 5.0, 20.0, 20.0, boundary_layer=0.1)
    traj = _run(controller, heavy, [0.1, -0.05], duration=1.0)
    report = controller.check(traj, heavy)
    assert not report.ok
    assert report.exceeded > 0 and report.worst_ratio > 1.0
    assert report.first_time is not None
    assert "does not apply" in str(report)
    # the same run checked against the model it was built on: no error to bound
    assert controller.check(traj, NOMINAL).ok


def test_robust_takes_a_bound_that_is_a_function_of_the_state(rho):
    def bound(t, q, qd):
        return rho * (1.0 + 0.0 * float(qd @ qd))

    controller = Robust(NOMINAL, REFERENCE, 5.0, 20.0, bound, boundary_layer=0.5)
    fixed = Robust(NOMINAL, REFERENCE, 5.0, 20.0, rho, boundary_layer=0.5)
    q, qd = np.array([0.3, 0.1]), np.array([0.2, -0.4])
    np.testing.assert_allclose(controller(0.2, q, qd), fixed(0.2, q, qd))
    assert controller.ultimate_bound(TRUE, rho=rho) == fixed.ultimate_bound(TRUE)


def test_robust_rejects_gains_that_are_not_positive():
    with pytest.raises(InputError, match="Lambda must be > 0"):
        Robust(NOMINAL, REFERENCE, [1.0, 0.0], 1.0, 1.0)
    with pytest.raises(InputError, match="Kd must be >= 0"):
        Robust(NOMINAL, REFERENCE, 1.0, -1.0, 1.0)
    with pytest.raises(InputError, match="Kd must be > 0"):
        Robust(NOMINAL, REFERENCE, 1.0, 0.0, 1.0)


def test_robust_rejects_a_bad_bound_or_boundary_layer():
    with pytest.raises(InputError, match="bound"):
        Robust(NOMINAL, REFERENCE, 1.0, 1.0, -1.0)
    with pytest.raises(InputError, match="bound"):
        Robust(NOMINAL, REFERENCE, 1.0, 1.0, "big")
    with pytest.raises(InputError, match="boundary_layer"):
        Robust(NOMINAL, REFERENCE, 1.0, 1.0, 1.0, boundary_layer=0.0)
    with pytest.raises(InputError, match="rho"):
        Robust(NOMINAL, REFERENCE, 1.0, 1.0, lambda a: 1.0)


def test_robust_names_a_bound_function_that_gives_no_number():
    controller = Robust(NOMINAL, REFERENCE, 1.0, 1.0, lambda t, q, qd: float("nan"))
    with pytest.raises(InputError, match="the bound function gave nan"):
        controller(0.0, [0.0, 0.0], [0.0, 0.0])


def test_robust_ultimate_bound_needs_rho_for_a_function_bound_and_only_then():
    with pytest.raises(InputError, match="pass rho="):
        Robust(NOMINAL, REFERENCE, 1.0, 1.0, lambda t, q, qd: 1.0).ultimate_bound()
    with pytest.raises(InputError, match="pass rho only for a function bound"):
        Robust(NOMINAL, REFERENCE, 1.0, 1.0, 1.0).ultimate_bound(rho=2.0)


def test_robust_lyapunov_rejects_parameters_of_another_layout():
    controller = Robust(NOMINAL, REFERENCE, 1.0, 1.0, 1.0)
    with pytest.raises(InputError, match=r"parameters must be finite numbers of shape \(26,\)"):
        controller.lyapunov(0.0, [0.0, 0.0], [0.0, 0.0], [], np.ones(3))
    with pytest.raises(InputError, match="parameters must be finite"):
        controller.lyapunov(0.0, [0.0, 0.0], [0.0, 0.0], [], np.full(26, np.nan))


def test_robust_check_rejects_another_arms_run_or_parameters():
    controller = Robust(NOMINAL, REFERENCE, 1.0, 1.0, 1.0)
    ur5 = rd.load("ur5")
    traj = rd.simulate(ur5, np.zeros(6), np.zeros(6), 0.01)
    with pytest.raises(InputError, match="trajectory must be an rd.Trajectory of 2 joints"):
        controller.check(traj, NOMINAL)
    with pytest.raises(InputError, match="the plant's parameters must be finite numbers"):
        controller.check(_run(controller, NOMINAL, [0.0, 0.0], 0.01), ur5)
    with pytest.raises(InputError, match="trajectory must be"):
        controller.check("not a run", NOMINAL)


def test_robust_bound_from_rejects_other_arms_and_negative_ranges():
    with pytest.raises(InputError, match="nominal has 2 joints and true has 6"):
        Robust.bound_from(NOMINAL, rd.load("ur5"), speed=1.0, acceleration=1.0)
    with pytest.raises(InputError, match="speed"):
        Robust.bound_from(NOMINAL, TRUE, speed=-1.0, acceleration=1.0)
    with pytest.raises(InputError, match="acceleration"):
        Robust.bound_from(NOMINAL, TRUE, speed=1.0, acceleration=float("inf"))


def test_robust_bound_from_covers_the_measured_mismatch_on_sampled_states():
    """rho bounds ||Y (theta - theta_0)|| on random states within the speed and acceleration."""
    rng = np.random.default_rng(2)
    rho = Robust.bound_from(NOMINAL, TRUE, speed=SPEED, acceleration=ACCELERATION)
    delta = TRUE.parameters() - NOMINAL.parameters()
    for _ in range(200):
        q = rng.uniform(-np.pi, np.pi, 2)
        qd, qd_r, qdd_r = (v / np.linalg.norm(v) for v in rng.standard_normal((3, 2)))
        Y = NOMINAL.reference_regressor(q, SPEED * qd, SPEED * qd_r, ACCELERATION * qdd_r)
        assert np.linalg.norm(Y @ delta) <= rho


@pytest.mark.slow
def test_robust_keeps_its_bound_on_a_plant_of_a_dc_motor_with_the_unknown_mass():
    motor = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, gear=50, Jm=1e-5)
    nominal, true = (rd.actuated(arm, [motor, None]) for arm in (NOMINAL, TRUE))
    rho = Robust.bound_from(nominal, true, speed=SPEED, acceleration=ACCELERATION)
    controller = Robust(nominal, REFERENCE, 5.0, 20.0, rho, boundary_layer=0.5)
    traj = _run(controller, true, [0.1, -0.05])
    assert controller.check(traj, true).ok
    e, s, _, _ = _signals(controller, traj)
    bound = controller.ultimate_bound(true)
    steady = traj.t >= 3.0
    assert np.linalg.norm(s[steady], axis=1).max() <= bound["s"]
    assert np.linalg.norm(e[steady], axis=1).max() <= bound["e"]


def test_robust_check_measures_the_model_error_from_the_two_arms_dynamics():
    """||Y (theta - theta_0)|| = ||(M_t - M_0) qdd_r + (C_t - C_0) qd_r + G_t - G_0|| (F = 0)."""
    controller = Robust(NOMINAL, REFERENCE, 5.0, 20.0, 50.0, boundary_layer=0.5)
    traj = _run(controller, TRUE, [0.1, -0.05], duration=0.2)
    report = controller.check(traj, TRUE)
    _, _, qd_r, qdd_r = _signals(controller, traj)
    for k in range(0, len(traj.t), 20):
        q, qd = traj.q[k], traj.qd[k]
        error = sum(
            sign * (arm.M(q) @ qdd_r[k] + arm.C(q, qd) @ qd_r[k] + arm.G(q))
            for sign, arm in ((1.0, TRUE), (-1.0, NOMINAL))
        )
        assert np.isclose(report.mismatch[k], np.linalg.norm(error), rtol=1e-9, atol=1e-9)
    assert (report.rho == 50.0).all() and report.samples == len(traj.t)
