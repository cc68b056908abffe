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


# --- faults: arms without joints, one joint, limits beyond pi, bad targets ----------------------

NO_JOINTS = (
    '<robot name="statue"><link name="base"/><link name="head"><inertial><mass value="1"/>'
    '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
    '<joint name="neck" type="fixed"><parent link="base"/><child link="head"/>'
    '<origin xyz="0 0 1"/></joint></robot>'
)


def one_joint_urdf(lower: float = -3.0, upper: float = 3.0) -> str:
    """A link of 1 m turning about z on one revolute joint of limits [lower, upper], its tool
    at the link's end."""
    return (
        '<robot name="one"><link name="base"/><link name="l"><inertial><mass value="1"/>'
        '<origin xyz="0.5 0 0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" '
        'izz="0.01"/></inertial></link><joint name="j" type="revolute"><parent link="base"/>'
        f'<child link="l"/><axis xyz="0 0 1"/><limit lower="{lower}" upper="{upper}" '
        'effort="1" velocity="1"/></joint><link name="tool"/><joint name="tool_joint" '
        'type="fixed"><parent link="l"/><child link="tool"/><origin xyz="1 0 0"/></joint></robot>'
    )


def test_inverse_kinematics_refuses_an_arm_without_moving_joints():
    """Pinocchio crashes the interpreter on it: the refusal comes first."""
    arm = rd.from_urdf_string(NO_JOINTS)
    with pytest.raises(rd.InputError, match="inverse_kinematics needs moving joints"):
        arm.inverse_kinematics(np.eye(4))
    with pytest.raises(rd.InputError, match="inverse_kinematics needs moving joints"):
        arm.inverse_kinematics([0.0, 0.0, 1.0])


def test_task_axes_and_manipulability_refuse_an_arm_without_moving_joints():
    arm = rd.from_urdf_string(NO_JOINTS)
    with pytest.raises(rd.InputError, match="needs moving joints, and statue has none"):
        arm.task_axes()
    with pytest.raises(rd.InputError, match="needs moving joints, and statue has none"):
        arm.manipulability([])
    with pytest.raises(rd.InputError, match="manipulability needs moving joints"):
        arm.manipulability([], axes=["x"])


def test_a_one_joint_arm_has_a_six_by_one_jacobian():
    arm = rd.from_urdf_string(one_joint_urdf())
    J = arm.jacobian([0.3])
    assert J.shape == (6, 1)
    np.testing.assert_allclose(J[:, 0], [-np.sin(0.3), np.cos(0.3), 0, 0, 0, 1], atol=1e-12)
    assert arm.jacobian(np.array([[0.3], [0.4]])).shape == (2, 6, 1)
    assert arm.task_axes() == ["x", "y"]
    assert arm.manipulability([0.3], axes=["rz"]) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "lower, upper, q", [(-3.0, 3.0, 0.7), (5.0, 10.0, 7.5), (-10.0, -6.0, -8.0)]
)
def test_inverse_kinematics_of_a_one_joint_arm_reaches_a_reachable_pose(lower, upper, q):
    """Also with limits beyond pi, where random restarts must sample within the limits."""
    arm = rd.from_urdf_string(one_joint_urdf(lower, upper))
    T = arm.frame_pose([q])
    found = arm.inverse_kinematics(T, q0=[lower])
    assert lower <= found[0] <= upper
    np.testing.assert_allclose(arm.frame_pose(found), T, atol=1e-9)
    found = arm.inverse_kinematics(T[:3, 3], q0=[upper])
    np.testing.assert_allclose(arm.frame_pose(found)[:3, 3], T[:3, 3], atol=1e-9)


def test_inverse_kinematics_restarts_sample_within_limits_beyond_pi():
    """The first start (q0 = 5) stops at the limit, short of the target at 9.5 rad; only a
    restart drawn within [5, 10] reaches it."""
    arm = rd.from_urdf_string(one_joint_urdf(5.0, 10.0))
    T = arm.frame_pose([9.5])
    q = arm.inverse_kinematics(T, q0=[5.0], max_iterations=3)
    np.testing.assert_allclose(arm.frame_pose(q), T, atol=1e-9)


def _pose(**changes):
    T = np.eye(4)
    T[:3, 3] = [0.3, 0.1, 0.4]
    for key, value in changes.items():
        T[tuple(int(c) for c in key[1:])] = value
    return T


@pytest.mark.parametrize(
    "target, message",
    [
        (np.diag([1.0, 1.0, -1.0, 1.0]), "det -1: a reflection"),
        (_pose(t30=0.5), "bottom row .* expected \\[0, 0, 0, 1\\]"),
        (_pose(t33=2.0), "bottom row"),
        (2 * np.eye(4), "bottom row|not orthonormal"),
        (_pose(t01=0.3), "not orthonormal"),
        (_pose(t03=np.nan), "target holds NaN or infinity"),
        (_pose(t03=1e300), "position .* beyond"),
        (np.array([np.nan, 0.0, 0.0]), "target holds NaN, infinity"),
        (np.array([1e300, 0.0, 0.0]), "target holds NaN, infinity or values beyond"),
        (
            np.zeros((2, 4)),
            "target\\[0\\] has shape \\(4,\\), expected a 4 x 4 pose .* or a position",
        ),
        (np.zeros((2, 3, 3)), "target\\[0\\] has shape \\(3, 3\\)"),
        (np.zeros((0, 4, 4)), "no row"),
        (np.zeros(4), "target has shape \\(4,\\)"),
        ("pose", "target must hold real numbers"),
    ],
)
def test_inverse_kinematics_refuses_what_is_no_pose_or_position(target, message):
    with pytest.raises(rd.InputError, match=message):
        rd.load("ur5").inverse_kinematics(target)


def test_inverse_kinematics_refuses_a_frame_fixed_to_the_base():
    ur5 = rd.load("ur5")
    with pytest.raises(rd.InputError, match="frame 'base_link' of ur5 moves with no joint"):
        ur5.inverse_kinematics(np.eye(4), frame="base_link")


@pytest.mark.parametrize(
    "option, value, message",
    [
        ("tolerance", 0.0, "tolerance must be a finite number > 0"),
        ("max_iterations", 0, "max_iterations must be an integer in \\[1,"),
        ("restarts", -1, "restarts must be an integer in \\[0,"),
        ("q0", [0.1, np.nan, 0, 0, 0, 0], "q0 holds NaN"),
        ("q0", [0.1, 0.2], "q0 has shape \\(2,\\)"),
    ],
)
def test_inverse_kinematics_refuses_bad_options_and_seeds(option, value, message):
    ur5 = rd.load("ur5")
    with pytest.raises(rd.InputError, match=message):
        ur5.inverse_kinematics(ur5.frame_pose(np.full(6, 0.3)), **{option: value})


def test_stacked_targets_give_one_answer_per_row():
    arm = rd.load("ur5")
    rng = np.random.default_rng(3)
    answers = rng.uniform(-2.0, 2.0, (5, arm.n))
    poses = np.array([arm.frame_pose(q) for q in answers])
    near = answers + rng.uniform(-0.05, 0.05, answers.shape)
    Q = arm.inverse_kinematics(poses, near)  # one seed per row
    assert Q.shape == (5, arm.n)
    for q, T in zip(Q, poses):
        np.testing.assert_allclose(arm.frame_pose(q), T, atol=1e-9)
    positions = poses[:, :3, 3]
    P = arm.inverse_kinematics(positions, near[0])  # one seed for every row
    np.testing.assert_allclose(
        np.array([arm.frame_pose(q)[:3, 3] for q in P]), positions, atol=1e-9
    )


def test_follow_seeds_each_row_with_the_previous_answer():
    arm = rd.load("ur5")
    start = np.full(arm.n, 0.3)  # away from q = 0, where ur5's wrist is singular
    path = rd.trajectory.quintic(start, np.full(arm.n, 0.9), 1.0)
    poses = np.array([arm.frame_pose(path(t)[0]) for t in np.linspace(0, 1, 20)])
    Q = arm.inverse_kinematics(poses, start, follow=True)
    q, loop = start, []
    for T in poses:
        q = arm.inverse_kinematics(T, q)
        loop.append(q)
    np.testing.assert_array_equal(Q, np.array(loop))
    # seeded by its neighbour, each answer stays on the path's branch (no jumps between rows)
    assert np.abs(np.diff(Q, axis=0)).max() < 0.2
    with pytest.raises(rd.InputError, match="follow=True"):
        arm.inverse_kinematics(poses, np.zeros((20, arm.n)), follow=True)


def test_a_stacked_row_out_of_reach_is_named():
    arm = rd.load("ur5")
    poses = np.array([arm.frame_pose(np.zeros(arm.n))] * 3)
    poses[1, :3, 3] = [5.0, 0.0, 0.0]  # 5 m away: beyond the arm's reach
    with pytest.raises(rd.InverseKinematicsError, match="row 1 of 3"):
        arm.inverse_kinematics(poses, restarts=1)
