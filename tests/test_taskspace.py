"""Task-space dynamics (book section 2.5): the identity, energy, closed forms, singularities,
camera axes, and task-space control in simulation."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from closed_forms import closed_form
from conftest import random_state

import robodyn as rd

# --- oracles independent of the task-space code: finite differences of frame_pose --------------

H = 1e-3  # time step of the differences along a path [s] (fourth-order stencils)
E = 1e-5  # half-window of the rotation's central difference [s]

CASES = [
    ("elbow", None, None),
    ("elbow", "link2", ["x", "ry"]),
    ("polar", None, None),
    ("cylindrical", None, ["x", "y", "z"]),
    ("ur5", None, None),
    ("ur5", "wrist_2_link", ["x", "y", "z", "rz"]),
    ("panda", None, None),
    ("panda", None, ["x", "y", "z"]),
    ("double_pendulum_continuous", None, ["y", "rx"]),
]
_ARMS: dict[str, rd.Manipulator] = {}


def _arm(name):
    if name not in _ARMS:
        textbook = name in ("elbow", "polar", "cylindrical")
        _ARMS[name] = (
            getattr(rd.arms, name)(damping=0.2, friction=0.1) if textbook else rd.load(name)
        )
    return _ARMS[name]


def _measured_motion(arm, q, qd, qdd, frame):
    """([v; w], [a; alpha]) of the frame at t = 0 along q(t) = q + t qd + t^2 / 2 qdd, world
    axes, from frame_pose alone: fourth-order central differences of the origin's position and
    of the angular velocity log3(R(t + E) R(t - E)^T) / 2E."""

    def pose(t):
        return arm.frame_pose(q + t * qd + 0.5 * t * t * qdd, frame)

    def omega(t):
        return pin.log3(pose(t + E)[:3, :3] @ pose(t - E)[:3, :3].T) / (2 * E)

    p = {k: pose(k * H)[:3, 3] for k in (-2, -1, 0, 1, 2)}
    w = {k: omega(k * H) for k in (-2, -1, 1, 2)}
    v = (p[-2] - 8 * p[-1] + 8 * p[1] - p[2]) / (12 * H)
    a = (-p[-2] + 16 * p[-1] - 30 * p[0] + 16 * p[1] - p[2]) / (12 * H**2)
    alpha = (w[-2] - 8 * w[-1] + 8 * w[1] - w[2]) / (12 * H)
    return np.concatenate([v, omega(0.0)]), np.concatenate([a, alpha])


def _measured_jacobian(arm, q, frame):
    """J (6, n), world axes, column j the frame's motion along q + t e_j."""
    zero = np.zeros(arm.n)
    return np.column_stack([_measured_motion(arm, q, e, zero, frame)[0] for e in np.eye(arm.n)])


def _rows(ts):
    return [rd.kinematics.AXES.index(a) for a in ts.axes]


@pytest.mark.parametrize("name, frame, axes", CASES)
def test_task_velocity_and_jdot_qd_are_the_measured_motion_of_the_frame(name, frame, axes, rng):
    """ydot = J qd and Jdot qd (the acceleration at qdd = 0) against the differences of the
    frame's pose: a LOCAL-frame J, another frame's J or a wrong Jdot qd fails this."""
    arm = _arm(name)
    for _ in range(3):
        q, qd, _ = random_state(arm, rng)
        ts = arm.task_space(q, qd, frame, axes)
        twist, acceleration = _measured_motion(arm, q, qd, np.zeros(arm.n), frame)
        rows = _rows(ts)
        np.testing.assert_allclose(ts.ydot, twist[rows], atol=1e-7 * (1 + np.abs(twist).max()))
        np.testing.assert_allclose(
            ts.Jdot_qd, acceleration[rows], atol=1e-6 * (1 + np.abs(acceleration).max())
        )


def _measured_residual(arm, q, qd, tau, frame=None, axes=None, R=None):
    """|M_y ydd + V_y + F_y + G_y - M_y J M^-1 tau|, relative, with qdd = FD(tau), and ydd and J
    measured from the pose (in the axes R, world <- camera), not taken from the task space."""
    R = np.eye(3) if R is None else R
    ts = arm.task_space(q, qd, frame, axes, expressed_in=_camera_of(R))
    qdd = arm.forward_dynamics(q, qd, tau)
    rotate = np.kron(np.eye(2), R).T
    rows = _rows(ts)
    ydd = (rotate @ _measured_motion(arm, q, qd, qdd, frame)[1])[rows]
    J = (rotate @ _measured_jacobian(arm, q, frame))[rows]
    lhs = ts.M @ ydd + ts.V + ts.F + ts.G
    rhs = ts.M @ J @ np.linalg.solve(arm.M(q), tau)
    return np.abs(lhs - rhs).max() / (1 + np.abs(rhs).max() + np.abs(ts.M @ ydd).max())


def _camera_of(R):
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = [1.0, 2.0, 0.5]
    return T


@pytest.mark.parametrize("name, frame, axes", CASES)
def test_the_task_space_equation_holds_for_the_measured_acceleration(name, frame, axes, rng):
    """M_y ydd + V_y + F_y + G_y = M_y J M^-1 tau with the arm's forward dynamics qdd and the
    frame's acceleration ydd measured along q + t qd + t^2 / 2 qdd (with friction)."""
    arm = _arm(name)
    for _ in range(3):
        q, qd, tau = random_state(arm, rng)
        assert _measured_residual(arm, q, qd, tau + arm.G(q), frame, axes) < 1e-6


@pytest.mark.parametrize("name, frame, axes", CASES)
def test_the_task_inertia_gives_the_kinetic_energy_of_the_measured_task_velocity(
    name, frame, axes, rng
):
    """1/2 ydot^T M_y ydot = T(q, qd) for qd = M^-1 J^T f (any qd when J is square), ydot and J
    measured from the pose: M_y is the inertia the frame's motion feels."""
    arm = _arm(name)
    for _ in range(3):
        q, qd, _ = random_state(arm, rng)
        ts = arm.task_space(q, qd, frame, axes)
        rows = _rows(ts)
        J = _measured_jacobian(arm, q, frame)[rows]
        if len(rows) < arm.n:
            qd = np.linalg.solve(arm.M(q), J.T @ rng.standard_normal(len(rows)))
            qd /= np.abs(qd).max()  # rates of order 1: the differences' error stays small
        ydot = _measured_motion(arm, q, qd, np.zeros(arm.n), frame)[0][rows]
        assert 0.5 * ydot @ ts.M @ ydot == pytest.approx(arm.kinetic_energy(q, qd), rel=1e-7)


@pytest.mark.parametrize("name", ["elbow", "cylindrical", "ur5"])
def test_force_and_torque_map_through_a_square_jacobian(name, rng):
    arm = rd.load(name)
    q, qd, _ = random_state(arm, rng)
    ts = arm.task_space(q, qd)
    assert ts.J.shape == (arm.n, arm.n)
    assert ts.kinetic_energy() == pytest.approx(arm.kinetic_energy(q, qd), rel=1e-9)
    tau = rng.standard_normal(arm.n)
    np.testing.assert_allclose(ts.force(tau), np.linalg.solve(ts.J.T, tau), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(ts.torque(ts.force(tau)), tau, atol=1e-9)


def test_the_elbow_task_inertia_is_the_books_j_inverse_transpose_m_j_inverse(rng):
    """M_y = J^-T M J^-1 with M from the energies (closed_forms) and J from the tool position,
    both by sympy."""
    M_sym = closed_form("elbow")[0]
    t1, t2 = sp.symbols("theta1 theta2")
    m1, m2, a1, a2 = sp.symbols("m1 m2 a1 a2")
    p = sp.Matrix([a1 * sp.cos(t1) + a2 * sp.cos(t1 + t2), a1 * sp.sin(t1) + a2 * sp.sin(t1 + t2)])
    J = p.jacobian([t1, t2])
    params = dict(m1=2.0, m2=0.7, a1=0.6, a2=1.3)
    arm = rd.arms.elbow(**params)
    for _ in range(5):
        q = np.array([rng.uniform(-2, 2), rng.uniform(0.3, 2.8)])
        values = {t1: q[0], t2: q[1], m1: 2.0, m2: 0.7, a1: 0.6, a2: 1.3}
        Jq = np.array(J.subs(values), float)
        Mq = np.array(M_sym(q, [0.0, 0.0], [2.0, 0.7, 0.6, 1.3, 9.81]), float)
        expected = np.linalg.inv(Jq).T @ Mq @ np.linalg.inv(Jq)
        np.testing.assert_allclose(arm.task_space(q, [0, 0]).M, expected, rtol=1e-10)


def test_the_stretched_elbow_is_a_singular_jacobian_error():
    elbow = rd.arms.elbow()
    with pytest.raises(
        rd.SingularJacobianError, match="rank-deficient at q = \\[0.3 0. \\]"
    ) as info:
        elbow.task_space([0.3, 0.0], [1.0, 0.0])
    assert info.value.smallest_singular_value < 1e-12
    np.testing.assert_array_equal(info.value.q, [0.3, 0.0])
    with pytest.raises(rd.SingularJacobianError, match="3 task axes but only 2 joints"):
        elbow.task_space([0.3, 0.5], [0, 0], axes=["x", "y", "z"])


def test_camera_axes_rotate_the_coordinates_and_keep_the_identity(rng):
    arm = rd.load("ur5")
    q, qd, tau = random_state(arm, rng)
    T_wc = np.eye(4)
    T_wc[:3, :3] = pin.exp3(np.array([0.3, -0.7, 1.1]))
    T_wc[:3, 3] = [1.0, 2.0, 0.5]
    world, camera = arm.task_space(q, qd), arm.task_space(q, qd, expressed_in=T_wc)
    R = np.kron(np.eye(2), T_wc[:3, :3])
    np.testing.assert_allclose(camera.J, R.T @ world.J, atol=1e-12)
    np.testing.assert_allclose(camera.M, R.T @ world.M @ R, rtol=1e-9, atol=1e-9)
    assert _measured_residual(arm, q, qd, tau + arm.G(q), R=T_wc[:3, :3]) < 1e-6


def test_the_pose_quintic_is_consistent_with_its_own_derivatives():
    arm = rd.load("ur5")
    T0 = arm.frame_pose([0.1, -1.0, 1.2, -0.5, 0.3, 0.2])
    T1 = arm.frame_pose([0.6, -1.4, 1.0, 0.1, -0.4, 0.9])
    ref = rd.trajectory.pose_quintic(T0, T1, 2.0)
    np.testing.assert_allclose(ref(0.0)[0], T0, atol=1e-12)
    np.testing.assert_allclose(ref(2.0)[0], T1, atol=1e-12)
    h = 1e-6
    for t in (0.3, 1.0, 1.7):
        T, twist, acc = ref(t)
        dT = (ref(t + h)[0] - ref(t - h)[0]) / (2 * h)
        np.testing.assert_allclose(twist[:3], dT[:3, 3], atol=1e-7)
        W = dT[:3, :3] @ T[:3, :3].T
        np.testing.assert_allclose(twist[3:], [W[2, 1], W[0, 2], W[1, 0]], atol=1e-7)
        np.testing.assert_allclose(acc, (ref(t + h)[1] - ref(t - h)[1]) / (2 * h), atol=1e-6)


def _tool_errors(arm, traj, ref, rows=None):
    position, rotation = 0.0, 0.0
    for t, q in zip(traj.t, traj.q):
        T = arm.frame_pose(q)
        desired = ref(t)[0]
        if desired.shape == (4, 4):
            position = max(position, np.abs(T[:3, 3] - desired[:3, 3]).max())
            rotation = max(rotation, np.linalg.norm(pin.log3(desired[:3, :3] @ T[:3, :3].T)))
        else:
            position = max(position, np.abs(T[rows, 3] - desired).max())
    return position, rotation


def test_the_elbow_tracks_a_cartesian_quintic_in_task_space():
    arm = rd.arms.elbow()
    q0 = np.array([0.5, -0.4])
    y0, y1 = arm.frame_pose(q0)[[0, 2], 3], arm.frame_pose([1.1, -1.2])[[0, 2], 3]
    ref = rd.trajectory.quintic(y0, y1, 1.5)
    controller = rd.control.TaskSpaceComputedTorque(arm, ref, Kp=100.0, Kv=20.0)
    traj = rd.simulate(arm, q0, [0, 0], 2.0, controller=controller)
    assert _tool_errors(arm, traj, ref, [0, 2])[0] < 1e-4


@pytest.mark.slow
def test_ur5_tracks_a_pose_quintic_in_task_space():
    arm = rd.load("ur5")
    q0 = np.array([0.3, -1.2, 1.5, -1.0, -1.5, 0.2])
    T0, T1 = arm.frame_pose(q0), arm.frame_pose(q0 + [0.4, -0.3, 0.3, 0.2, -0.3, 0.5])
    ref = rd.trajectory.pose_quintic(T0, T1, 1.5)
    controller = rd.control.TaskSpaceComputedTorque(arm, ref, Kp=100.0, Kv=20.0)
    traj = rd.simulate(arm, q0, np.zeros(6), 2.0, controller=controller)
    position, rotation = _tool_errors(arm, traj, ref)
    assert position < 1e-4 and rotation < 1e-4


@pytest.mark.slow
def test_a_redundant_arm_tracks_while_its_null_space_is_damped():
    """panda's hand (six axes) with nine joints: the task is tracked, and the null-space damping
    brings the self-motion to rest once the target stops."""
    arm = rd.load("panda")
    q0 = np.array([0.3, -0.4, 0.2, -2.0, 0.3, 1.6, 0.5, 0.02, 0.02])
    T0 = arm.frame_pose(q0)
    T1 = T0.copy()
    T1[:3, 3] += [0.1, -0.05, 0.08]
    ref = rd.trajectory.pose_quintic(T0, T1, 1.0)
    controller = rd.control.TaskSpaceComputedTorque(arm, ref, Kp=100.0, Kv=20.0)
    traj = rd.simulate(arm, q0, np.zeros(9), 2.5, controller=controller)
    position, rotation = _tool_errors(arm, traj, ref)
    assert position < 1e-4 and rotation < 1e-4
    assert np.abs(traj.qd[-1]).max() < 0.05 * np.abs(traj.qd).max()


def test_task_space_pd_with_gravity_compensation_regulates_the_tool():
    arm = rd.arms.elbow(damping=0.5)
    q0 = np.array([0.5, -0.4])
    goal = arm.frame_pose([0.9, -1.0])[[0, 2], 3]
    controller = rd.control.TaskSpacePD(arm, goal, Kp=200.0, Kv=40.0)
    traj = rd.simulate(arm, q0, [0, 0], 6.0, controller=controller)
    assert np.abs(arm.frame_pose(traj.q[-1])[[0, 2], 3] - goal).max() < 1e-3


def test_a_rotation_axis_needs_a_pose_reference():
    arm = rd.load("ur5")
    with pytest.raises(rd.InputError, match="need a pose reference|arrays of shape \\(6,\\)"):
        rd.control.TaskSpaceComputedTorque(
            arm, rd.trajectory.quintic([0, 0, 0], [1, 1, 1], 1.0), 1, 1
        )


# --- faults: arms without joints, one joint, fixed frames, bad camera poses --------------------


def test_task_space_refuses_an_arm_without_moving_joints():
    from test_kinematics import NO_JOINTS

    arm = rd.from_urdf_string(NO_JOINTS)
    with pytest.raises(rd.InputError, match="needs moving joints, and statue has none"):
        arm.task_space([], [])
    with pytest.raises(rd.InputError, match="task_space needs moving joints"):
        arm.task_space([], [], axes=["x"])


def test_a_one_joint_arm_has_a_task_space():
    """The tool at (cos q, sin q): along x alone, M_y = m_eff / sin(q)^2 with the arm's
    M = J_x^2 M_y; the joint's energy equals the task's."""
    from test_kinematics import one_joint_urdf

    arm = rd.from_urdf_string(one_joint_urdf())
    q, qd = np.array([0.7]), np.array([0.4])
    ts = arm.task_space(q, qd, axes=["x"])
    assert ts.J.shape == (1, 1) and ts.M.shape == (1, 1) and ts.Jbar.shape == (1, 1)
    np.testing.assert_allclose(ts.J, [[-np.sin(0.7)]], atol=1e-12)
    np.testing.assert_allclose(ts.M, arm.M(q) / np.sin(0.7) ** 2, rtol=1e-12)
    assert ts.kinetic_energy() == pytest.approx(arm.kinetic_energy(q, qd), rel=1e-12)
    assert arm.task_space(q, qd, axes=["rz"]).M == pytest.approx(arm.M(q))


@pytest.mark.parametrize("frame", ["base_link", "universe"])
def test_task_space_of_a_frame_fixed_to_the_base_names_the_frame_not_the_axes(frame):
    ur5 = rd.load("ur5")
    with pytest.raises(rd.InputError, match=f"frame '{frame}' of ur5 moves with no joint") as info:
        ur5.task_space(np.full(6, 0.3), np.zeros(6), frame)
    assert "rank-deficient" not in str(info.value) and "axes x" not in str(info.value)
    elbow = rd.arms.elbow()
    with pytest.raises(rd.InputError, match="frame 'universe' of elbow moves with no joint"):
        elbow.task_space([0.3, 0.5], [0, 0], "universe")
    with pytest.raises(rd.InputError, match="frame 'universe' of elbow moves with no joint"):
        elbow.task_axes("universe")


def test_the_default_axes_of_a_frame_that_only_turns_ask_for_axes():
    """The one-joint arm's link frame sits on the joint axis: it turns and never translates."""
    from test_kinematics import one_joint_urdf

    arm = rd.from_urdf_string(one_joint_urdf())
    with pytest.raises(rd.InputError, match="frame 'l' of one never translates.*axes=\\['rz'\\]"):
        arm.task_axes("l")
    assert arm.task_space([0.3], [0.1], "l", axes=["rz"]).J.shape == (1, 1)


def _camera(**changes):
    T = np.eye(4)
    T[:3, 3] = [1.0, 2.0, 0.5]
    for key, value in changes.items():
        T[tuple(int(c) for c in key[1:])] = value
    return T


@pytest.mark.parametrize(
    "T, message",
    [
        (np.diag([1.0, -1.0, 1.0, 1.0]), "expressed_in's rotation .* det -1: a reflection"),
        (_camera(t31=0.2), "expressed_in's bottom row .* expected \\[0, 0, 0, 1\\]"),
        (_camera(t12=0.1), "expressed_in's rotation .* not orthonormal"),
        (_camera(t13=np.inf), "expressed_in holds NaN or infinity"),
        (np.eye(3), "expressed_in has shape \\(3, 3\\), expected \\(4, 4\\)"),
        ("camera", "expressed_in must hold real numbers"),
    ],
)
def test_task_space_refuses_a_camera_pose_that_is_no_rigid_transform(T, message):
    ur5 = rd.load("ur5")
    with pytest.raises(rd.InputError, match=message):
        ur5.task_space(np.full(6, 0.3), np.zeros(6), expressed_in=T)


def test_a_fixed_pose_target_that_is_a_reflection_is_refused_by_name():
    with pytest.raises(rd.InputError, match="reference's rotation block .* a reflection"):
        rd.control.TaskSpaceComputedTorque(rd.load("ur5"), np.diag([1.0, 1.0, -1.0, 1.0]), 1, 1)
