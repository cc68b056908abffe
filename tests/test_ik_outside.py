"""Inverse kinematics and threads against answers robodyn did not compute.

1. The elbow's two closed-form IK solutions (law of cosines, derived here by hand from the arm's
   frames: joint axes along world -y, link 1 from the horizontal, the tool at the end of link 2,
   so p = (a1 c1 + a2 c12, 0, a1 s1 + a2 s12)).
2. ur5's IK answers, their tool pose computed by MuJoCo's forward kinematics (the URDF's tool0
   kept as a body).
3. Stacked ID, FD, V, G and simulate_batch with two threads: bit for bit the one-thread answers,
   and MuJoCo's (mj_rne, qfrc_bias, mj_fullM, qacc, mujoco.rollout).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_against_outside import assert_agrees, mujoco_model, mujoco_rollout

import robodyn as rd

mujoco = pytest.importorskip("mujoco")

A1, A2 = 1.0, 0.7  # [m], unequal: the elbow's inner reach |a1 - a2| > 0


def wrap(angle):
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(angle) + math.pi) % (2 * math.pi) - math.pi


def elbow_solutions(p, a1=A1, a2=A2):
    """Both closed-form (theta1, theta2) reaching p = (x, 0, z), theta2 >= 0 first (shape (2, 2)):
    cos theta2 = (r^2 - a1^2 - a2^2) / (2 a1 a2), theta1 = atan2(z, x) - atan2(a2 s2, a1 + a2 c2).
    """
    x, z = p[0], p[2]
    c2 = (x * x + z * z - a1 * a1 - a2 * a2) / (2 * a1 * a2)
    out = []
    for t2 in (math.acos(c2), -math.acos(c2)):
        t1 = math.atan2(z, x) - math.atan2(a2 * math.sin(t2), a1 + a2 * math.cos(t2))
        out.append([float(wrap(t1)), t2])
    return np.array(out)


def elbow_tip(q, a1=A1, a2=A2):
    """The hand forward kinematics, (3,) [m]."""
    return np.array(
        [
            a1 * math.cos(q[0]) + a2 * math.cos(q[0] + q[1]),
            0.0,
            a1 * math.sin(q[0]) + a2 * math.sin(q[0] + q[1]),
        ]
    )


def angle_gap(q, solution):
    return float(np.abs(wrap(np.asarray(q) - solution)).max())


@pytest.fixture(scope="module")
def elbow():
    return rd.arms.elbow(a1=A1, a2=A2)


def test_the_hand_forward_kinematics_is_the_elbows_tool_frame(elbow, rng):
    for q in rng.uniform(-math.pi, math.pi, (20, 2)):
        assert_agrees(elbow.frame_pose(q)[:3, 3], elbow_tip(q), 1e-14, "elbow tip", False)
        assert_agrees(
            elbow.frame_pose(q, elbow.frames[-1])[:3, 3], elbow_tip(q), 1e-14, "tool", False
        )


def test_elbow_ik_returns_the_closed_form_solution_nearer_the_seed(elbow, rng):
    worst = 0.0
    for _ in range(30):
        q_true = rng.uniform(-math.pi, math.pi, 2)
        p = elbow_tip(q_true)
        if abs(math.sin(q_true[1])) < 0.2:  # the branches meet at theta2 = 0, pi
            continue
        both = elbow_solutions(p)
        assert min(angle_gap(q_true, s) for s in both) < 1e-12  # the hand solutions are right
        for branch, other in (both, both[::-1]):
            seed = branch + rng.uniform(-0.05, 0.05, 2)
            assert angle_gap(seed, branch) < angle_gap(seed, other)  # the seed is nearer
            q = elbow.inverse_kinematics(p, seed)
            lower, upper = elbow.position_limits
            assert np.all(q >= lower) and np.all(q <= upper), q
            gap = angle_gap(q, branch)
            worst = max(worst, gap)
            assert gap <= 1e-9, f"target {p}, seed {seed}: got {q}, the nearer branch {branch}"
        # unseeded: one of the two
        q = elbow.inverse_kinematics(p)
        assert min(angle_gap(q, s) for s in both) <= 1e-9
    print(f"elbow IK: largest angle from the hand branch {worst:.2e} rad")


@pytest.mark.parametrize(
    "centre",
    [[0.9, 0.0, 0.3], [-0.9, 0.0, 0.3]],  # the second crosses theta1 = +-pi (a wrap)
)
def test_elbow_ik_follows_one_branch_around_a_circle(elbow, centre):
    s = np.linspace(0, 2 * math.pi, 200)
    radius = 0.4  # |p| within [0.55, 1.35], inside the reach [0.3, 1.7]
    P = np.array(centre) + radius * np.stack([np.cos(s), 0 * s, np.sin(s)], axis=1)
    lower, upper = elbow.position_limits
    for branch in (0, 1):  # theta2 > 0, theta2 < 0
        hand = np.array([elbow_solutions(p)[branch] for p in P])
        Q = elbow.inverse_kinematics(P, hand[0] + 0.03, follow=True)
        assert Q.shape == (len(P), 2)
        assert np.all(Q >= lower) and np.all(Q <= upper)
        gap = float(np.abs(wrap(Q - hand)).max())
        assert gap <= 1e-9, f"branch {branch}: {gap:.3e} rad from the hand branch"
        step = float(np.abs(wrap(np.diff(Q, axis=0))).max())  # continuous up to whole turns
        hand_step = float(np.abs(wrap(np.diff(hand, axis=0))).max())
        assert step <= hand_step + 1e-9, f"a jump of {step:.3g} rad along the path"
        print(f"elbow circle at {centre}, branch {branch}: {gap:.2e} rad, step {step:.3g} rad")


@pytest.mark.parametrize(
    "p",
    [
        [A1 + A2 + 1e-3, 0.0, 0.0],
        [0.0, 0.0, -(A1 + A2) - 0.05],
        [1.3, 0.0, 1.3],  # |p| = 1.84 > 1.7
        [0.1, 0.0, 0.1],  # inside the inner reach |a1 - a2| = 0.3
        [1.0, 0.3, 0.0],  # off the arm's plane
    ],
)
def test_elbow_ik_out_of_reach_raises(elbow, p):
    with pytest.raises(rd.InverseKinematicsError) as caught:
        elbow.inverse_kinematics(np.array(p), restarts=3)
    assert isinstance(caught.value, rd.RobodynError)


def test_stacked_elbow_ik_names_the_unreachable_row(elbow):
    P = np.array([[1.0, 0.0, 0.5], [2.0, 0.0, 0.0]])
    with pytest.raises(rd.InverseKinematicsError, match="row 1"):
        elbow.inverse_kinematics(P, restarts=2)


# --- 2. ur5 against MuJoCo's forward kinematics ------------------------------------------------


@pytest.fixture(scope="module")
def ur5():
    arm = rd.load("ur5")
    return arm, mujoco_model(arm.urdf, arm.joint_names)


def mujoco_pose(model, q, body="tool0"):
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    T = np.eye(4)
    T[:3, :3] = data.xmat[model.body(body).id].reshape(3, 3)
    T[:3, 3] = data.xpos[model.body(body).id]
    return T


def test_ur5_tool_frame_is_mujocos_tool0_body(ur5, rng):
    arm, model = ur5
    assert arm.frames[-1] == "tool0"
    for q in rng.uniform(*arm.position_limits, (10, 6)):
        assert_agrees(arm.frame_pose(q), mujoco_pose(model, q), 1e-13, "tool0 pose", False)


def _ur5_cases(arm, rng, count):
    lower, upper = arm.position_limits
    Q = rng.uniform(lower, upper, (count, 6))
    Q[: count // 3, [0, 3, 5]] = np.array([6.25, -6.25, 6.27])  # near the limits: steps wrap
    return Q


def test_ur5_ik_answers_reach_the_target_by_mujocos_kinematics_within_the_limits(ur5, rng):
    arm, model = ur5
    lower, upper = arm.position_limits
    worst = 0.0
    for q_true in _ur5_cases(arm, rng, 9):
        T = arm.frame_pose(q_true)
        for seed in (q_true + rng.uniform(-0.1, 0.1, 6), np.zeros(6)):
            q = arm.inverse_kinematics(T, seed)
            assert q.shape == (6,)
            assert np.all(q >= lower) and np.all(q <= upper), f"{q} beyond the limits"
            got = mujoco_pose(model, q)
            error = float(np.abs(got - T).max())
            worst = max(worst, error)
            assert error <= 1e-8, f"seed {seed}: MuJoCo's tool0 at {q} is {error:.3e} off"
            conditioned = np.linalg.svd(arm.jacobian(q_true), compute_uv=False).min() > 0.05
            if seed.any() and conditioned:  # a seed 0.1 rad from a regular q_true finds it
                assert float(np.abs(wrap(q - q_true)).max()) <= 1e-7, (q, q_true)
        # a position target too
        q = arm.inverse_kinematics(T[:3, 3], q_true + 0.05)
        assert np.all(q >= lower) and np.all(q <= upper)
        assert_agrees(mujoco_pose(model, q)[:3, 3], T[:3, 3], 1e-8, "ur5 position", False)
    print(f"ur5 IK: largest MuJoCo tool0 pose entry off the target {worst:.2e}")


def test_ur5_stacked_ik_with_follow_reaches_every_pose_by_mujoco(ur5):
    arm, model = ur5
    s = np.linspace(0, 1, 20)[:, None]
    q_path = np.array([0.3, -1.2, 1.4, -0.8, 1.1, 0.4]) + s * np.array(
        [0.6, 0.3, -0.4, 0.5, 0.2, 6.0]
    )
    T = np.array([arm.frame_pose(q) for q in q_path])
    Q = arm.inverse_kinematics(T, q_path[0], follow=True)
    lower, upper = arm.position_limits
    assert np.all(Q >= lower) and np.all(Q <= upper)
    error = max(float(np.abs(mujoco_pose(model, q) - t).max()) for q, t in zip(Q, T, strict=True))
    print(f"ur5 follow: largest pose entry off {error:.2e}")
    assert error <= 1e-8


# --- 3. threads ---------------------------------------------------------------------------------


def _mujoco_dynamics(model, Q, QD, QDD, TAU):
    """MuJoCo's ID (mj_rne), bias at qdd = 0 (qfrc_bias), G, M (mj_fullM), qacc under TAU."""
    data = mujoco.MjData(model)
    n = model.nv
    ID, bias, G, qacc = (np.empty((len(Q), n)) for _ in range(4))
    M = np.zeros((len(Q), n, n))
    for k in range(len(Q)):
        data.qpos[:], data.qvel[:], data.qfrc_applied[:] = Q[k], QD[k], TAU[k]
        mujoco.mj_forward(model, data)
        bias[k] = data.qfrc_bias
        qacc[k] = data.qacc
        mujoco.mj_fullM(model, data, M[k])
        data.qacc[:] = QDD[k]
        mujoco.mj_rne(model, data, 1, ID[k])
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        G[k] = data.qfrc_bias
    return ID, bias, G, M, qacc


def _threaded(call, repeats=4):
    """(one-thread answer, [answers under rd.set_threads(2)]): robodyn measures one and two
    threads on its first calls of a kind and size, so both can run."""
    previous = rd.set_threads(2)
    try:
        two = [call() for _ in range(repeats)]
    finally:
        rd.set_threads(1)
    one = call()
    rd.set_threads(previous)
    return one, two


@pytest.fixture
def thread_counts(monkeypatch):
    """The thread counts Pinocchio's parallel RNEA and ABA were called with; with
    ``forced.append(True)`` every stacked call takes rd.set_threads's count (ThreadChoice
    otherwise keeps one thread where two measured slower, e.g. beside a busy process)."""
    import pinocchio as pin

    counts, forced = [], []
    for name in ("rneaInParallel", "abaInParallel"):
        original = getattr(pin, name)

        def spy(k, *args, _original=original):
            counts.append(k)
            return _original(k, *args)

        monkeypatch.setattr(pin, name, spy)
    choose = rd.parallel.ThreadChoice.run

    def run(self, key, threads, call):
        return call(threads) if forced else choose(self, key, threads, call)

    monkeypatch.setattr(rd.parallel.ThreadChoice, "run", run)
    return counts, forced


def assert_bitwise(one, two, what):
    for k, answer in enumerate(two):
        assert answer.shape == one.shape
        assert np.array_equal(answer, one), (
            f"{what}: call {k} with 2 threads differs by {np.abs(answer - one).max():.3e}"
        )


@pytest.mark.parametrize("N", [63, 64, 256, 1000])
def test_stacked_dynamics_with_two_threads_equal_one_thread_bit_for_bit_and_mujoco(
    ur5, N, thread_counts
):
    arm, model = ur5
    counts, forced = thread_counts
    rng = np.random.default_rng(N)
    Q, QD = rng.uniform(-3, 3, (N, 6)), rng.standard_normal((N, 6))
    QDD, TAU = rng.standard_normal((N, 6)), rng.uniform(-20, 20, (N, 6))
    ID, bias, G, M, qacc = _mujoco_dynamics(model, Q, QD, QDD, TAU)
    try:
        for what, call, expected in [
            ("ID", lambda: arm.inverse_dynamics(Q, QD, QDD), ID),
            ("ID at qdd = 0", lambda: arm.inverse_dynamics(Q, QD, 0 * QDD), bias),
            ("FD", lambda: arm.forward_dynamics(Q, QD, TAU), qacc),
            ("V", lambda: arm.V(Q, QD), bias - G),
            ("G", lambda: arm.G(Q), G),
            ("M", lambda: arm.M(Q), M),
        ]:
            one, two = _threaded(call)
            forced.append(True)  # and every call with rd.set_threads's count
            two += _threaded(call)[1]
            forced.clear()
            assert_bitwise(one, two, f"{what}, N = {N}")
            assert_agrees(one, expected, 1e-10, f"{what} against MuJoCo, N = {N}")
    finally:
        rd.set_threads(1)
    # blocks under MIN_THREADED_ROWS = 64 rows run on one thread, the others did run on two
    assert (2 in counts) == (N >= 64), sorted(set(counts))


def test_simulate_batch_with_two_threads_equals_one_bit_for_bit_and_mujoco_rollout(
    ur5, thread_counts
):
    arm, model = ur5
    counts, forced = thread_counts
    rng = np.random.default_rng(19)
    B, steps = 128, 200
    Q0, QD0 = rng.uniform(-2, 2, (B, 6)), rng.standard_normal((B, 6))
    try:
        rd.set_threads(2)
        two = rd.simulate_batch(arm, Q0, QD0, steps * 1e-3, dt=1e-3)  # ThreadChoice's pick
        forced.append(True)
        forced_two = rd.simulate_batch(arm, Q0, QD0, steps * 1e-3, dt=1e-3)  # two threads
        forced.clear()
        rd.set_threads(1)
        one = rd.simulate_batch(arm, Q0, QD0, steps * 1e-3, dt=1e-3)
    finally:
        rd.set_threads(1)
    assert one.failed == {} and two.failed == {}
    assert 2 in counts
    for other in (two, forced_two):
        assert np.array_equal(one.t, other.t)
        assert np.array_equal(one.q, other.q) and np.array_equal(one.qd, other.qd)
    q, qd = mujoco_rollout([model], Q0, QD0, steps)  # measured: 9e-16 (q), 1.2e-14 (qd)
    assert_agrees(one.q[:, 1:], q, 1e-12, "simulate_batch vs rollout: q", relative=False)
    assert_agrees(one.qd[:, 1:], qd, 1e-12, "simulate_batch vs rollout: qd", relative=False)
