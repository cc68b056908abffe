"""JointSpace: the one check of joint vectors and the q <-> configuration map."""

from __future__ import annotations

import numpy as np
import pytest

import robodyn as rd
from robodyn.checks import MAX_INPUT


def test_a_float64_vector_of_the_right_shape_passes_uncopied(arm):
    q = np.linspace(-0.5, 0.5, arm.n)
    assert arm.joints.vector(q, "q") is q
    a, b, c = q.copy(), q.copy(), q.copy()
    assert all(x is y for x, y in zip(arm.joints.vectors(a, b, c, ("q", "qd", "qdd")), (a, b, c)))


def test_read_only_views_pass_too():
    x = np.arange(4.0)
    x.setflags(write=False)
    elbow = rd.arms.elbow()
    assert elbow.joints.vector(x[:2], "q") is not None
    np.testing.assert_array_equal(elbow.M(x[:2]), elbow.M([0.0, 1.0]))


@pytest.mark.parametrize(
    "bad", [[True, False], np.array([True, False]), [1.0, True], [[0.0], [1.0]]]
)
def test_booleans_and_nesting_are_no_joint_vectors(bad):
    with pytest.raises(rd.InputError, match="q (must hold real numbers|has shape)"):
        rd.arms.elbow().M(bad)


def test_the_three_vector_check_names_the_bad_one():
    elbow = rd.arms.elbow()
    with pytest.raises(rd.InputError, match="qdd holds NaN"):
        elbow.inverse_dynamics([0.0, 0.0], [0.0, 0.0], [np.nan, 0.0])
    with pytest.raises(rd.InputError, match=r"tau has shape \(3,\)"):
        elbow.forward_dynamics(np.zeros(2), np.zeros(2), np.zeros(3))


def test_the_input_bound_is_a_norm():
    elbow = rd.arms.elbow()
    ok = np.array([MAX_INPUT / 2, 0.0])
    assert elbow.joints.vector(ok, "q") is ok
    with pytest.raises(rd.InputError, match="is too large"):
        elbow.joints.vector(np.array([MAX_INPUT, MAX_INPUT]), "q")


def test_configuration_map_round_trips_with_continuous_joints(rng):
    arm = rd.load("double_pendulum_continuous")
    assert not arm.joints.identity_map and arm.joints.nq == 2 * arm.n
    q = rng.uniform(-np.pi, np.pi, arm.n)
    config = arm.joints.to_config(q)
    np.testing.assert_allclose(config[0::2] ** 2 + config[1::2] ** 2, 1.0)
    np.testing.assert_allclose(arm.joints.from_config(config), q, atol=1e-15)
    np.testing.assert_allclose(arm.from_pinocchio(arm.to_pinocchio(q)), q, atol=1e-15)


def test_limits_are_read_only():
    joints = rd.arms.polar().joints
    with pytest.raises(ValueError, match="read-only"):
        joints.lower[0] = 5.0
    lower, _ = rd.arms.polar().position_limits
    lower[0] = 5.0  # the property hands out a copy
    assert rd.arms.polar().position_limits[0][0] != 5.0


@pytest.mark.parametrize(
    "bad",
    [
        np.array([0.3, True], dtype=object),
        np.array([0.3, np.bool_(False)], dtype=object),
        [np.float64(0.3), np.bool_(True)],
    ],
)
def test_an_object_array_holding_a_bool_is_refused_not_read_as_a_number(bad):
    elbow = rd.arms.elbow()
    with pytest.raises(rd.InputError, match="q must hold real numbers"):
        elbow.M(bad)
    with pytest.raises(rd.InputError, match="q must hold real numbers"):
        elbow.joints.rows(np.array([bad, bad], dtype=object), "q")
    with pytest.raises(rd.InputError, match="q must hold real numbers"):
        elbow.inverse_dynamics(
            np.array([bad] * 3, dtype=object), np.zeros((3, 2)), np.zeros((3, 2))
        )


def test_a_state_vector_is_checked_like_joint_vectors():
    elbow = rd.arms.elbow()
    with pytest.raises(rd.InputError, match=r"x holds NaN or infinity at joint theta1"):
        elbow.state_space([0.0, 0.0, np.nan, 0.0])
    with pytest.raises(rd.InputError, match=r"x has shape \(3,\), expected \(4,\) = \[q; qd\]"):
        elbow.state_space([0.0, 0.0, 0.0])
