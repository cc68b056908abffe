"""Controllers (robodyn.control) and references (robodyn.trajectory)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_state

import robodyn as rd
from robodyn import control, trajectory


def test_pd_is_kp_e_minus_kv_qd_for_a_set_point():
    pd = control.PD([2.0, 3.0], 0.5, [1.0, -1.0])
    np.testing.assert_allclose(
        pd(0.0, np.array([0.5, 0.0]), np.array([1.0, 2.0])), [2.0 * 0.5 - 0.5, 3.0 * -1.0 - 1.0]
    )


def test_pd_tracks_a_reference_with_its_velocity():
    ref = trajectory.quintic([0.0], [1.0], 1.0)
    pd = control.PD(4.0, 2.0, ref)
    q_d, qd_d, _ = ref(0.5)
    np.testing.assert_allclose(pd(0.5, np.zeros(1), np.zeros(1)), 4.0 * q_d + 2.0 * qd_d)


def test_pd_gravity_adds_g(arm, rng):
    q, qd, target = random_state(arm, rng)
    pd = control.PD(3.0, 1.0, target, n=arm.n)
    np.testing.assert_allclose(
        control.PDGravity(arm, 3.0, 1.0, target)(0.0, q, qd), pd(0.0, q, qd) + arm.G(q)
    )


def test_computed_torque_is_the_feedback_linearizing_law(arm, rng):
    q, qd, q_d = random_state(arm, rng)
    ref = trajectory.sinusoid(q_d, 0.1, 0.5)
    Kp, Kv = rng.uniform(10, 100, arm.n), rng.uniform(1, 10, arm.n)
    ct = control.ComputedTorque(arm, ref, Kp, Kv)
    t = 0.3
    qd_ref, qdv_ref, qdd_ref = ref(t)
    command = qdd_ref + Kv * (qdv_ref - qd) + Kp * (qd_ref - q)
    expected = arm.M(q) @ command + arm.V(q, qd) + arm.F(qd) + arm.G(q)
    np.testing.assert_allclose(ct(t, q, qd), expected, atol=1e-9)


def test_computed_torque_makes_the_closed_loop_linear(arm, rng):
    """On the exact model, the acceleration under computed torque is qdd_d + Kv e' + Kp e."""
    q, qd, q_d = random_state(arm, rng)
    ct = control.ComputedTorque(arm, q_d, 25.0, 10.0)
    qdd = arm.forward_dynamics(q, qd, ct(0.0, q, qd))
    np.testing.assert_allclose(qdd, 25.0 * (q_d - q) - 10.0 * qd, atol=1e-8)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(Kp=[1.0, 2.0, 3.0]), r"Kp must be a finite scalar, shape \(2,\)"),
        (dict(Kv=-1.0), "Kv must be >= 0"),
        (dict(Kp=np.nan), "Kp must be finite; got"),
        (dict(q_ref=[0.0]), r"q_ref has shape \(1,\), expected \(2,\)"),
    ],
)
def test_controllers_reject_bad_gains_and_set_points(kwargs, match):
    args = dict(Kp=1.0, Kv=1.0, q_ref=[0.0, 0.0])
    args.update(kwargs)
    with pytest.raises(rd.InputError, match=match):
        control.PDGravity(rd.arms.elbow(), **args)


# --- references -----------------------------------------------------------------------------


def _derivative(f, t, h=1e-6):
    return (np.asarray(f(t + h)) - np.asarray(f(t - h))) / (2 * h)


def test_quintic_is_rest_to_rest():
    ref = trajectory.quintic([0.0, 1.0], [2.0, -1.0], 2.0)
    for t, end in ((0.0, [0.0, 1.0]), (2.0, [2.0, -1.0]), (-1.0, [0.0, 1.0]), (5.0, [2.0, -1.0])):
        q, qd, qdd = ref(t)
        np.testing.assert_allclose(q, end)
        np.testing.assert_allclose(qd, 0.0, atol=1e-12)
        np.testing.assert_allclose(qdd, 0.0, atol=1e-12)
    np.testing.assert_allclose(ref(1.0)[0], [1.0, 0.0])  # symmetric: halfway at half time


@pytest.mark.parametrize(
    "ref",
    [
        trajectory.quintic([0.0, 1.0], [2.0, -1.0], 2.0),
        trajectory.sinusoid([0.0, 1.0], [0.3, 0.1], [0.5, 2.0], [0.0, 1.0]),
        trajectory.via_points([0.0, 1.0, 2.5], [[0.0, 0.0], [1.0, -0.5], [0.2, 0.4]]),
    ],
)
def test_reference_velocities_and_accelerations_are_derivatives(ref):
    for t in (0.3, 0.9, 1.7):
        q, qd, qdd = ref(t)
        np.testing.assert_allclose(_derivative(lambda s: ref(s)[0], t), qd, atol=1e-6)
        np.testing.assert_allclose(_derivative(lambda s: ref(s)[1], t), qdd, atol=1e-5)


def test_via_points_pass_through_the_points_and_rest_at_the_ends():
    points = np.array([[0.0, 0.0], [1.0, -0.5], [0.2, 0.4]])
    ref = trajectory.via_points([0.0, 1.0, 2.5], points)
    np.testing.assert_allclose(ref(1.0)[0], points[1])
    np.testing.assert_allclose(ref(2.5)[0], points[2])
    np.testing.assert_allclose(ref(0.0)[1], 0.0, atol=1e-12)
    np.testing.assert_allclose(ref(2.5)[1], 0.0, atol=1e-12)


def test_hold_stays_put():
    q, qd, qdd = trajectory.hold([0.5, 1.5])(7.0)
    np.testing.assert_array_equal(q, [0.5, 1.5])
    assert not qd.any() and not qdd.any()


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (
            lambda: trajectory.quintic([0, 0], [1, 1], 0.0),
            "duration must be a finite time >= 1e-09",
        ),
        (
            lambda: trajectory.quintic([0, 0], [1], 1.0),
            r"q1 must be a finite vector of shape \(2,\)",
        ),
        (lambda: trajectory.quintic(["a"], [1], 1.0), "q0 must hold real numbers"),
        (lambda: trajectory.via_points([0, 1], [[0, 0]]), r"points must have shape"),
        (lambda: trajectory.via_points([1, 0], [[0], [1]]), "times must increase strictly"),
    ],
)
def test_references_reject_bad_input(make, match):
    with pytest.raises(rd.InputError, match=match):
        make()


@pytest.mark.parametrize(
    "make",
    [
        lambda: control.PD("x", 1.0, [0.0, 0.0]),
        lambda: control.PDGravity(rd.arms.elbow(), [[1.0, 2.0], [3.0]], 1.0, [0.0, 0.0]),
        lambda: trajectory.via_points([0.0, 1.0], [["a"], ["b"]]),
        lambda: trajectory.quintic([1j], [0.0], 1.0),
        lambda: rd.arms.elbow().state_space(["a", "b", "c", "d"]),
        lambda: rd.arms.elbow().state_space([[1.0, 2.0], [3.0]]),
    ],
)
def test_non_numbers_anywhere_are_an_input_error(make):
    with pytest.raises(rd.InputError, match="must hold real numbers"):
        make()


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (
            lambda: rd.trajectory.quintic([0.0], [1.0], 1e-200),
            "duration must be a finite time >= 1e-09",
        ),
        (
            lambda: rd.trajectory.sinusoid([0.0, 0.0], [1.0, 2.0, 3.0], 1.0),
            r"amplitude must be a scalar or shape \(2,\)",
        ),
        (
            lambda: rd.trajectory.sinusoid([0.0, 0.0], 1.0, [1.0, 2.0, 3.0]),
            r"frequency must be a scalar or shape \(2,\)",
        ),
        (
            lambda: rd.trajectory.via_points([0.0, 1.0], [[0.0, np.nan], [1.0, 1.0]]),
            "points hold NaN",
        ),
        (lambda: rd.trajectory.via_points([0.0, np.inf], [[0.0], [1.0]]), "times must be"),
    ],
)
def test_references_refuse_what_they_cannot_follow(make, match):
    with pytest.raises(rd.InputError, match=match):
        make()


def test_a_pd_built_for_two_joints_refuses_three():
    pd = rd.control.PD(1.0, 1.0, [0.0, 0.0])
    with pytest.raises(rd.InputError, match=r"PD got q of shape \(3,\); it was built for 2 joints"):
        pd(0.0, np.zeros(3), np.zeros(3))
    pdg = rd.control.PDGravity(rd.arms.elbow(), 1.0, 1.0, [0.0, 0.0])
    with pytest.raises(rd.InputError, match="PDGravity got q of shape"):
        pdg(0.0, np.zeros(3), np.zeros(3))


@pytest.mark.parametrize("kind", ["computed-torque", "pd", "pd-gravity", "none"])
def test_the_demonstration_controllers_reach_the_goal(kind):
    arm = rd.arms.elbow()
    q0, q1 = np.zeros(2), np.array([1.0, -0.75])
    controller, reference, _ = rd.control.demo_controller(arm, kind, q0, q1, 3.0)
    traj = rd.simulate(arm, q0, np.zeros(2), 3.0, controller=controller)
    if kind == "none":
        assert controller is None and reference is None
    elif kind == "pd":  # no gravity compensation: a steady-state error remains
        assert 1e-3 < np.abs(traj.q[-1] - q1).max() < 0.5
    elif kind == "computed-torque":  # exact model from e(0) = 0: e'' + Kv e' + Kp e = 0 keeps 0
        q_d = np.array([reference(t)[0] for t in traj.t])
        assert np.abs(traj.q - q_d).max() < 1e-8
    else:  # PD + G: V = qd^T M qd / 2 + e^T Kp e / 2 is a Lyapunov function, dV/dt = -qd^T Kv qd
        e = q1 - traj.q
        V = [
            0.5 * qd @ arm.M(q) @ qd + 0.5 * ei @ (controller.Kp * ei)
            for q, qd, ei in zip(traj.q, traj.qd, e)
        ]
        assert (np.diff(V) <= 1e-9 * V[0]).all() and V[-1] < 1e-4 * V[0]
    with pytest.raises(rd.InputError, match="controller 'lqr' is unknown"):
        rd.control.demo_controller(arm, "lqr", q0, q1, 3.0)
