"""Stacked states: every dynamics and kinematics method on (N, n) blocks equals its row-by-row
single calls; bad rows are named; payloads and threads."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_state

import robodyn as rd

N = 23


def _blocks(arm, rng):
    rows = [random_state(arm, rng) for _ in range(N)]
    return tuple(np.array(x) for x in zip(*rows))


def test_stacked_calls_equal_single_calls(arm, rng):
    Q, QD, QDD = _blocks(arm, rng)
    TAU = np.array([arm.inverse_dynamics(*s) for s in zip(Q, QD, QDD)])
    pairs = {
        "M": (arm.M(Q), [arm.M(q) for q in Q]),
        "V": (arm.V(Q, QD), [arm.V(q, v) for q, v in zip(Q, QD)]),
        "C": (arm.C(Q, QD), [arm.C(q, v) for q, v in zip(Q, QD)]),
        "G": (arm.G(Q), [arm.G(q) for q in Q]),
        "F": (arm.F(QD), [arm.F(v) for v in QD]),
        "ID": (arm.inverse_dynamics(Q, QD, QDD), TAU),
        "FD": (
            arm.forward_dynamics(Q, QD, TAU),
            [arm.forward_dynamics(*s) for s in zip(Q, QD, TAU)],
        ),
        "T": (arm.kinetic_energy(Q, QD), [arm.kinetic_energy(q, v) for q, v in zip(Q, QD)]),
        "P": (arm.potential_energy(Q), [arm.potential_energy(q) for q in Q]),
        "J": (arm.jacobian(Q), [arm.jacobian(q) for q in Q]),
        "pose": (arm.frame_pose(Q), [arm.frame_pose(q) for q in Q]),
        "W": (arm.regressor(Q, QD, QDD), [arm.regressor(*s) for s in zip(Q, QD, QDD)]),
    }
    for name, (stacked, single) in pairs.items():
        single = np.array(single)
        assert stacked.shape == single.shape, name
        scale = 1 + np.abs(single).max()
        np.testing.assert_allclose(stacked, single, atol=1e-12 * scale, rtol=0, err_msg=name)
    np.testing.assert_allclose(
        arm.forward_dynamics(Q, QD, TAU), QDD, atol=1e-8 * (1 + np.abs(QDD).max())
    )


def test_a_bad_row_is_named_by_its_index(rng):
    arm = rd.load("ur5")
    Q, QD, QDD = _blocks(arm, rng)
    Q[17, 2] = np.nan
    with pytest.raises(rd.InputError, match="q row 17 holds NaN") as info:
        arm.inverse_dynamics(Q, QD, QDD)
    assert "1 bad row of 23" in str(info.value)
    QD[4] = 1e60
    with pytest.raises(rd.InputError, match="qd row 4 holds NaN, infinity or a value beyond"):
        arm.V(Q[:10], QD[:10])
    with pytest.raises(rd.InputError, match=r"qd has shape \(5, 6\), expected shape \(23, 6\)"):
        arm.V(np.zeros((23, 6)), np.zeros((5, 6)))


def test_a_singular_row_of_forward_dynamics_is_named():
    polar = rd.arms.polar()
    Q = np.array([[0.3, 1.0], [0.3, 0.0], [0.1, 0.5]])
    with pytest.raises(rd.SingularInertiaError, match="row 1: M\\(q\\) of polar is singular"):
        polar.forward_dynamics(Q, np.zeros((3, 2)), np.zeros((3, 2)))


def test_methods_without_stacks_say_so():
    elbow = rd.arms.elbow()
    Q = np.zeros((3, 2))
    with pytest.raises(rd.InputError, match="q0 has shape \\(3, 2\\): stacked states .* not taken"):
        elbow.linearize(Q)
    with pytest.raises(rd.InputError, match="q has shape \\(3, 2\\): stacked states .* not taken"):
        elbow.task_space(Q, Q)


def _single_rows(arm, name, args, extra=()):
    """The method on each row of its stacked arguments, stacked the way rows are."""
    method = getattr(arm, name)
    results = [method(*row, *extra) for row in zip(*args)]
    if isinstance(results[0], tuple):
        return tuple(np.array(part) for part in zip(*results))
    return np.array(results)


def test_every_state_method_takes_stacked_rows_like_its_single_calls(arm, rng):
    """State methods beyond the dynamics: the same leading axis, the same rows."""
    Q, QD, QDD = _blocks(arm, rng)
    calls = {
        "momentum": (Q, QD),
        "hamiltonian": (Q, QD),
        "hamiltonian_dynamics": (Q, QD, QDD),
        "state_space": (np.hstack([Q, QD]),),
        "jacobian_dot_qd": (Q, QD),
        "to_pinocchio": (Q,),
        "from_pinocchio": (np.array([arm.to_pinocchio(q) for q in Q]),),
    }
    if arm.n:
        calls["manipulability"] = (Q,)
    for name, args in calls.items():
        stacked = getattr(arm, name)(*args)
        single = _single_rows(arm, name, args)
        pairs = zip(stacked, single) if isinstance(single, tuple) else [(stacked, single)]
        for got, expected in pairs:
            assert got.shape == expected.shape and got.shape[0] == N, name
            np.testing.assert_allclose(got, expected, atol=1e-12 * (1 + np.abs(expected).max()))


def test_stacked_kinematics_pass_the_frame_on(rng):
    arm = rd.load("ur5")
    Q, QD, _ = _blocks(arm, rng)
    frame = arm.frames[-4]
    for name, args in (("jacobian", (Q,)), ("frame_pose", (Q,)), ("jacobian_dot_qd", (Q, QD))):
        np.testing.assert_allclose(
            getattr(arm, name)(*args, frame=frame), _single_rows(arm, name, args, (frame,))
        )
    np.testing.assert_allclose(
        arm.manipulability(Q, axes=["x", "z"]),
        [arm.manipulability(q, axes=["x", "z"]) for q in Q],
    )


def test_stacked_manipulability_of_the_elbow_is_its_closed_form(rng):
    """a1 a2 |sin(theta2)| (Lewis, Dawson & Abdallah): from the kinematics, not J itself."""
    Q = rng.uniform(-np.pi, np.pi, (N, 2))
    np.testing.assert_allclose(rd.arms.elbow().manipulability(Q), np.abs(np.sin(Q[:, 1])))


def test_a_stacked_argument_next_to_a_single_one_is_refused():
    elbow = rd.arms.elbow()
    with pytest.raises(rd.InputError, match=r"q has shape \(2,\), expected shape \(N, 2\)"):
        elbow.momentum([0.1, 0.2], np.zeros((4, 2)))
    with pytest.raises(rd.InputError, match=r"qd has shape \(2,\), expected shape \(4, 2\)"):
        elbow.momentum(np.zeros((4, 2)), [0.1, 0.2])
    with pytest.raises(rd.InputError, match=r"x has shape \(4, 3\), expected \(4,\) = \[q; qd\]"):
        elbow.state_space(np.zeros((4, 3)))
    with pytest.raises(rd.InputError, match=r"config has shape \(4, 3\), expected finite"):
        elbow.from_pinocchio(np.zeros((4, 3)))


def test_keywords_and_defaults_reach_the_stacked_methods(rng):
    elbow = rd.arms.elbow()
    Q, QD, QDD = _blocks(elbow, rng)
    np.testing.assert_array_equal(
        elbow.inverse_dynamics(q=Q, qd=QD, qdd=QDD), elbow.inverse_dynamics(Q, QD, QDD)
    )
    np.testing.assert_array_equal(elbow.jacobian(q=Q[0]), elbow.jacobian(Q[0], None))


def test_threads_do_not_change_results(rng):
    arm = rd.load("panda")
    Q, QD, QDD = _blocks(arm, rng)
    one = arm.inverse_dynamics(Q, QD, QDD)
    previous = rd.set_threads(2)
    try:
        np.testing.assert_array_equal(arm.inverse_dynamics(Q, QD, QDD), one)
    finally:
        rd.set_threads(previous)
    with pytest.raises(rd.InputError, match="count must be an integer in \\[1, 256\\]"):
        rd.set_threads(0)


def test_a_payload_at_the_tool_weighs_what_it_should(rng):
    """The payload's gravity torque is J_v^T (m g) at the tool, from the arm's own Jacobian."""
    for name in ("elbow", "ur5"):
        arm = rd.load(name)
        loaded = arm.with_payload(2.0)
        q, qd, qdd = random_state(arm, rng)
        weight = np.array([0.0, 0.0, 2.0 * 9.81])
        np.testing.assert_allclose(
            loaded.G(q) - arm.G(q), arm.jacobian(q)[:3].T @ weight, atol=1e-9
        )
        Jv = arm.jacobian(q)[:3]
        np.testing.assert_allclose(loaded.M(q) - arm.M(q), 2.0 * Jv.T @ Jv, atol=1e-9)
    offset = rd.load("ur5").with_payload(1.0, com=(0.0, 0.0, 0.1))
    assert offset.parameters()[50] != rd.load("ur5").parameters()[50]
    with pytest.raises(rd.InputError, match="mass must be"):
        rd.arms.elbow().with_payload(-1.0)
    with pytest.raises(rd.InputError, match="com has"):
        rd.arms.elbow().with_payload(1.0, com=(0, 0))


def test_a_stack_without_rows_says_n_must_be_at_least_one():
    arm = rd.load("ur5")
    for call in (arm.G, lambda Q: arm.M(Q), lambda Q: arm.inverse_dynamics(Q, Q, Q)):
        with pytest.raises(rd.InputError, match="N >= 1"):
            call(np.zeros((0, 6)))


def test_stacked_calls_never_compute_in_the_arms_own_data(rng):
    """Rows compute in the arm's pools (a Data of their own): the arm's Data keeps the last
    single call's results."""
    arm = rd.load("ur5")
    Q, QD, QDD = _blocks(arm, rng)
    M = arm.M(Q[0])
    held = arm.data.M.copy()
    for call in (
        lambda: arm.M(Q),
        lambda: arm.C(Q, QD),
        lambda: arm.kinetic_energy(Q, QD),
        lambda: arm.jacobian(Q),
        lambda: arm.frame_pose(Q),
        lambda: arm.regressor(Q, QD, QDD),
        lambda: arm.hamiltonian(Q, QD),
    ):
        call()
        np.testing.assert_array_equal(arm.data.M, held)
    np.testing.assert_array_equal(arm.M(Q[0]), M)


def test_each_arm_owns_its_pools():
    elbow, other = rd.arms.elbow(), rd.arms.elbow(m2=2.0)
    assert elbow.pools is elbow.pools and elbow.pools is not other.pools
    assert elbow.pools.data is not elbow.data
    Q = np.array([[0.1, 0.2], [0.3, 0.4]])
    assert not np.allclose(elbow.G(Q), other.G(Q))  # each answers with its own model
    import robodyn.stacked as stacked

    assert not hasattr(stacked, "_POOLS")


def test_one_state_and_rows_are_decided_by_the_single_check():
    elbow = rd.arms.elbow()
    q = np.array([0.1, 0.2])
    assert elbow.joints.single(q, "q") is q
    assert elbow.joints.single(np.zeros((3, 2)), "q") is None
    assert elbow.joints.singles(q, np.zeros((3, 2)), q, ("q", "qd", "qdd")) is None
    with pytest.raises(rd.InputError, match="q has shape \\(3, 2\\): stacked states"):
        elbow.joints.vector(np.zeros((3, 2)), "q")


def test_stacked_hamiltonian_forms_and_state_space_name_a_singular_row():
    polar = rd.arms.polar()
    Q = np.array([[0.3, 1.0], [0.3, 0.0]])
    for call in (
        lambda: polar.hamiltonian(Q, np.ones((2, 2))),
        lambda: polar.hamiltonian_dynamics(Q, np.ones((2, 2)), np.zeros((2, 2))),
        lambda: polar.state_space(np.hstack([Q, np.zeros((2, 2))])),
    ):
        with pytest.raises(rd.SingularInertiaError, match="row 1: M\\(q\\) of polar is singular"):
            call()
