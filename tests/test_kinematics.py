"""Kinematics: frames, poses, Jacobians (against finite differences), IK round trips."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from conftest import random_state

import robodyn as rd

H = 1e-6


def _vee(W: np.ndarray) -> np.ndarray:
    return np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]) / 2


def test_the_jacobian_is_the_derivative_of_the_frame_pose(arm, rng):
    """Column j: the central difference of the frame's position, and of its rotation as the
    angular velocity vee(dR R^T), both in world axes."""
    for _ in range(3):
        q, _, _ = random_state(arm, rng)
        J = arm.jacobian(q)
        T = arm.frame_pose(q)
        for j, e in enumerate(np.eye(arm.n)):
            dT = (arm.frame_pose(q + H * e) - arm.frame_pose(q - H * e)) / (2 * H)
            np.testing.assert_allclose(J[:3, j], dT[:3, 3], atol=1e-7)
            np.testing.assert_allclose(J[3:, j], _vee(dT[:3, :3] @ T[:3, :3].T), atol=1e-7)


def test_jdot_qd_is_the_derivative_of_j_along_qd(arm, rng):
    for _ in range(3):
        q, qd, _ = random_state(arm, rng)
        dJ = (arm.jacobian(q + H * qd) - arm.jacobian(q - H * qd)) / (2 * H)
        scale = 1 + np.abs(dJ @ qd).max()
        np.testing.assert_allclose(arm.jacobian_dot_qd(q, qd), dJ @ qd, atol=1e-6 * scale)


def _elbow_tool():
    t1, t2, a1, a2 = sp.symbols("theta1 theta2 a1 a2")
    p = sp.Matrix([a1 * sp.cos(t1) + a2 * sp.cos(t1 + t2), a1 * sp.sin(t1) + a2 * sp.sin(t1 + t2)])
    return (t1, t2, a1, a2), p, p.jacobian([t1, t2])


@pytest.mark.parametrize("a1, a2", [(1.0, 1.0), (0.6, 1.3)])
def test_the_elbow_jacobian_and_manipulability_match_their_closed_forms(a1, a2, rng):
    """The tool at (a1 c1 + a2 c12, a1 s1 + a2 s12) in the x-z plane: J = dp/dq by sympy, and
    sqrt(det(J J^T)) = |det J| = a1 a2 |sin(theta2)|, derived, not typed."""
    symbols, p, Jsym = _elbow_tool()
    arm = rd.arms.elbow(a1=a1, a2=a2)
    manip = sp.simplify(sp.Abs(Jsym.det()))
    for _ in range(5):
        q = rng.uniform(-2, 2, 2)
        values = dict(zip(symbols, [q[0], q[1], a1, a2]))
        np.testing.assert_allclose(
            arm.frame_pose(q)[[0, 2], 3], np.array(p.subs(values), float).ravel(), atol=1e-12
        )
        np.testing.assert_allclose(
            arm.jacobian(q)[[0, 2]], np.array(Jsym.subs(values), float), atol=1e-12
        )
        assert arm.manipulability(q) == pytest.approx(float(manip.subs(values)), abs=1e-12)
    assert arm.task_axes() == ["x", "z"]


def test_frames_and_the_tool_default():
    assert rd.load("ur5").frames[-1] == "tool0" and rd.arms.elbow().frames[-1] == "tool"
    elbow = rd.arms.elbow()
    np.testing.assert_array_equal(
        elbow.frame_pose([0.3, 0.5]), elbow.frame_pose([0.3, 0.5], "tool")
    )
    with pytest.raises(rd.InputError, match="elbow has no frame 'tol': did you mean 'tool'"):
        elbow.jacobian([0.3, 0.5], "tol")
    with pytest.raises(rd.InputError, match="no frame 5"):
        elbow.frame_pose([0.3, 0.5], 5)


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_inverse_kinematics_round_trips_random_reachable_poses(robot):
    arm = rd.load(robot)
    rng = np.random.default_rng(3)
    lower, upper = arm.position_limits
    for _ in range(8):
        T = arm.frame_pose(rng.uniform(lower, upper))
        q = arm.inverse_kinematics(T)
        assert np.all(q >= lower) and np.all(q <= upper)
        np.testing.assert_allclose(arm.frame_pose(q), T, atol=1e-9)


def test_inverse_kinematics_of_a_position_for_an_arm_of_fewer_joints():
    elbow = rd.arms.elbow()
    target = elbow.frame_pose([0.4, 0.9])[:3, 3]
    q = elbow.inverse_kinematics(target)
    np.testing.assert_allclose(elbow.frame_pose(q)[:3, 3], target, atol=1e-10)


def test_an_unreachable_target_says_how_close_it_came():
    elbow = rd.arms.elbow()
    with pytest.raises(rd.InverseKinematicsError, match="stopped 1 from it") as info:
        elbow.inverse_kinematics([3.0, 0.0, 0.0], restarts=2)  # reach is 2 m
    assert info.value.residual == pytest.approx(1.0, abs=1e-6)
    assert np.linalg.norm(elbow.frame_pose(info.value.q)[:3, 3]) == pytest.approx(2.0, abs=1e-6)


@pytest.mark.parametrize("target", [np.eye(3), np.zeros(4), 2 * np.eye(4), "pose"])
def test_inverse_kinematics_refuses_what_is_no_pose_or_position(target):
    with pytest.raises(rd.InputError, match="target must (be a 4 x 4 pose|hold real numbers)"):
        rd.load("ur5").inverse_kinematics(target)
