"""Joint stops in a run (robodyn/simulation/stops.py): impacts located inside RK4's steps (one
that goes past a stop and back within a step included), several joints on their stops at once
solved as contacts (a stop pushes, never pulls; energy never rises), batches row by row.

Oracles: closed forms of a cart under a constant force, the momentum of a joint off its stops
kept through an impact, kinetic energy before and after."""

from __future__ import annotations

import numpy as np
import pytest

import robodyn as rd

INF = np.inf
#: the cart's stop [m], its start speed [m/s] and the constant force pushing it back [N]
STOP, SPEED, FORCE = 1e-3, 10.0, -2e4


def _cart() -> rd.Manipulator:
    """A 1 kg cart on a horizontal prismatic joint (no gravity along it)."""
    return rd.from_urdf_string(
        '<robot name="cart"><link name="base"/><link name="cart"><inertial>'
        '<mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>'
        '</inertial></link><joint name="x" type="prismatic"><parent link="base"/>'
        '<child link="cart"/><axis xyz="1 0 0"/>'
        '<limit lower="-1" upper="1" effort="1e5" velocity="100"/></joint></robot>'
    )


def _push(t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    return np.array([FORCE])


def _hit_time() -> float:
    """t1 with SPEED t + FORCE t^2 / 2 = STOP (the first root)."""
    a = -FORCE / 2
    return float((SPEED - np.sqrt(SPEED**2 - 4 * a * STOP)) / (2 * a))


@pytest.mark.parametrize("restitution", [0.0, 0.3, 1.0])
def test_rk4_finds_a_stop_passed_and_left_within_one_step(restitution):
    """The cart reaches 2.5 mm at 0.5 ms and is back at 0 at 1 ms: the end states of the first
    1 ms step are inside the stop at 1 mm, but the motion went through it at t1; it rebounds
    at e times the speed of arrival and the force then acts alone (RK4 is exact on a
    parabola, so only the located impact time limits the accuracy)."""
    t1 = _hit_time()
    assert t1 == pytest.approx((10 - np.sqrt(60)) / 2e4, rel=1e-12)
    arrival = SPEED + FORCE * t1  # sqrt(60) m/s into the stop
    limits = rd.Limits(lower=[-INF], upper=[STOP], restitution=restitution)
    traj = rd.simulate(_cart(), [0.0], [SPEED], 3e-3, 1e-3, _push, limits=limits)
    after = traj.t - t1
    expected_qd = -restitution * arrival + FORCE * after
    expected_q = STOP - restitution * arrival * after + FORCE * after**2 / 2
    np.testing.assert_allclose(traj.qd[1:, 0], expected_qd[1:], rtol=1e-9)
    np.testing.assert_allclose(traj.q[1:, 0], expected_q[1:], rtol=1e-9, atol=1e-12)
    if restitution == 0.0:
        assert traj.qd[1, 0] == pytest.approx(-2e4 * (1e-3 - t1), rel=1e-9)


def test_rk4_finds_a_lower_stop_passed_and_left_within_one_step():
    """The mirror image: the same at a lower stop at -1 mm."""
    t1 = _hit_time()
    limits = rd.Limits(lower=[-STOP], upper=[INF], restitution=0.0)
    traj = rd.simulate(
        _cart(), [0.0], [-SPEED], 2e-3, 1e-3, lambda t, q, qd: -_push(t, q, qd), limits=limits
    )
    np.testing.assert_allclose(traj.qd[1:, 0], -FORCE * (traj.t[1:] - t1), rtol=1e-9)


def test_a_batch_finds_the_passage_within_a_step_in_each_row():
    """Rows of the cart at several speeds (one never reaches the stop) equal their single
    runs."""
    arm, limits = _cart(), rd.Limits(lower=[-INF], upper=[STOP], restitution=0.5)
    speeds = np.array([[SPEED], [9.0], [5.0]])
    push = lambda t, Q, QD: np.full((len(Q), 1), FORCE)  # noqa: E731
    push.takes_rows = True  # it answers stacked rows (B, 1)
    batch = rd.simulate_batch(arm, np.zeros((3, 1)), speeds, 3e-3, 1e-3, push, limits=limits)
    for b in range(3):
        single = rd.simulate(arm, [0.0], speeds[b], 3e-3, 1e-3, _push, limits=limits)
        np.testing.assert_allclose(batch[b].qd, single.qd, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(batch[b].q, single.q, rtol=1e-9, atol=1e-15)
    # 5 m/s against 2e4 N peaks at 0.625 mm, inside the stop: free flight
    assert batch.qd[2, 1, 0] == pytest.approx(5.0 + FORCE * 1e-3, rel=1e-12)


def _elbow_momentum_case(dt: float) -> tuple[rd.Manipulator, rd.Trajectory, int]:
    arm = rd.arms.elbow(g=0.0)
    limits = rd.Limits(lower=[-INF, -0.5], upper=[0.05, INF])
    torque = np.array([0.0, -20.0])
    traj = rd.simulate(
        arm, [0.0, -0.5], [2.0, 0.0], 0.04, dt, lambda t, q, qd: torque, limits=limits
    )
    k = int(np.argmax(traj.q[:, 0] >= 0.05))  # the first sample on joint 1's stop
    return arm, traj, k


def test_a_resting_joint_is_not_pulled_onto_its_stop_by_another_joints_impact():
    """Joint 2 rests on its lower stop (pressed by -20 N m) when joint 1 hits its upper one
    (restitution 0): the impulse acts on joint 1 only, so joint 2's momentum (M qd)_2 is kept
    and it leaves its stop (at 2 M_21 / M_22 ~ +3.76 rad/s), where a two-way constraint would
    hold it with a pulling impulse of -3.755 N m s. Between the samples around the impact,
    (M qd)_2 changes only by the torque's impulse: |tau_2 + dT/dq_2| dt at most."""
    arm, traj, k = _elbow_momentum_case(1e-4)
    before, after = traj.qd[k - 1], traj.qd[k]
    assert before[1] == 0.0 and traj.q[k - 1, 1] == -0.5  # resting until then
    assert after[0] == 0.0  # joint 1 stopped dead
    M = arm.M(traj.q[k])
    leaving = 2.0 * M[1, 0] / M[1, 1]
    assert 3.7 < leaving < 3.8
    p_before = (arm.M(traj.q[k - 1]) @ before)[1]
    p_after = (M @ after)[1]
    assert abs(p_after - p_before) < 25.0 * 1e-4
    assert after[1] == pytest.approx(leaving, abs=25.0 * 1e-4 / M[1, 1])
    assert (traj.limit_torque[:, 1] >= 0.0).all()  # the lower stop pushes up only
    assert (traj.limit_torque[:, 0] <= 0.0).all()  # the upper one pushes down only


def test_two_impacts_at_once_with_restitution_one_do_not_add_energy():
    """Joint 1 on its upper stop moving into it, joint 2 on its lower one moving into it
    (restitution 1, joint 2 pressed by -500 N m so that it comes to rest): kinetic energy
    7.758 J before; a two-way solve gave 9.510 J at t = 0."""
    arm = rd.arms.elbow(g=0.0)
    limits = rd.Limits(lower=[-INF, -0.5], upper=[0.3, INF], restitution=1.0)
    q0, qd0 = np.array([0.3, -0.5]), np.array([2.0, -0.5])
    torque = np.array([0.0, -500.0])
    traj = rd.simulate(arm, q0, qd0, 0.01, limits=limits, controller=lambda t, q, qd: torque)
    before = 0.5 * qd0 @ arm.M(q0) @ qd0
    assert before == pytest.approx(7.758, abs=1e-3)
    assert traj.energy[0] <= before * (1 + 1e-12)
    # the stops pushed: joint 1 rebounds (moves down), joint 2 does not go below its stop
    assert traj.qd[0, 0] < 0.0 and traj.qd[0, 1] >= 0.0
    assert (traj.q[:, 1] >= -0.5).all() and (traj.q[:, 0] <= 0.3).all()


def test_one_impact_with_restitution_one_keeps_the_kinetic_energy():
    """Joint 1 of the elbow hits its stop alone, restitution 1 (no gravity, no torque): the
    kinetic energy after equals that before (the velocity reflected in the metric of M)."""
    arm = rd.arms.elbow(g=0.0)
    limits = rd.Limits(lower=[-INF, -INF], upper=[0.3, INF], restitution=1.0)
    q0, qd0 = np.array([0.3, -0.5]), np.array([2.0, -1.0])
    traj = rd.simulate(arm, q0, qd0, 0.01, limits=limits)
    before = 0.5 * qd0 @ arm.M(q0) @ qd0
    np.testing.assert_allclose(traj.energy, before, rtol=1e-9)
    assert traj.qd[0, 0] < 0.0


@pytest.mark.parametrize("method", ["rk4", "DOP853", "RK45"])
def test_a_joint_pulled_off_its_stop_keeps_no_phantom_stop(method):
    """A cart meeting its stop with e = 0 while the force already pulls it away (from t = 0)
    is free: a force turning back later accelerates it back, far from the stop (solve_ivp
    once froze its velocity there: a departure event that starts below zero never fires)."""

    def force(t, q, qd):
        return np.array([-10.0 if t < 0.1 else 10.0])

    limits = rd.Limits(upper=[STOP], restitution=0.0)
    traj = rd.simulate(_cart(), [0.0], [1.0], 0.2, controller=force, limits=limits, method=method)
    # hit at t = 1e-3 (1 m/s over 1 mm, the force too small to matter before: exact below),
    # then free: qd = -10 (t - t_hit) to 0.1 s, then +10 N
    t_hit = (1.0 - np.sqrt(1.0 - 20.0 * STOP)) / 10.0
    expected = -10.0 * (0.1 - t_hit) + 10.0 * 0.1
    tolerance = 1e-6 if method != "rk4" else 4e-3  # RK4's last stage before 0.1 s sees +10 N
    assert traj.qd[-1, 0] == pytest.approx(expected, abs=tolerance)
    resting = rd.simulate(
        _cart(), [STOP], [0.0], 0.2, controller=force, limits=limits, method=method
    )
    assert resting.qd[-1, 0] == pytest.approx(0.0, abs=tolerance)
    assert np.abs(resting.limit_torque).max() == 0.0  # the stop never pushed


def test_solve_ivp_frees_a_joint_an_impact_knocks_off_its_stop_as_rk4_does():
    """The elbow with both joints meeting stops (e = 0) under constant torques: joint 2 is
    pulled off its stop at an impact of joint 1, both later rest together; DOP853 follows
    RK4 (the outside check's trial: DOP853 froze joint 2 at 2.88 rad/s 0.24 rad off its
    stop, 1.8 rad off after 0.5 s, then rattled when both joints were pulled off at once)."""
    limits = rd.Limits(
        lower=[-0.6444174624778292, -0.21382963199134108],
        upper=[0.5250703030750103, 0.921359740276797],
        restitution=0.0,
    )
    tau = np.array([22.13125766083916, 8.044198760846598])
    q0, qd0 = [0.3834384393512307, -0.06228278111163707], [-3.4114967573549437, -3.4373899714462555]
    runs = {
        method: rd.simulate(
            rd.arms.elbow(), q0, qd0, 0.5, 1e-3, lambda t, q, qd: tau, limits=limits, method=method
        )
        for method in ("rk4", "DOP853")
    }
    np.testing.assert_allclose(runs["DOP853"].q, runs["rk4"].q, rtol=0, atol=1e-6)


@pytest.mark.parametrize("method", ["RK45", "DOP853", "Radau", "LSODA"])
@pytest.mark.parametrize("overshoot", [5e-3, 1e-3, 1e-4])
def test_solve_ivp_finds_a_stop_passed_and_left_within_its_own_step(method, overshoot):
    """The cart thrown up at a stop 0.5 m away, its free apex ``overshoot`` beyond: it hits at
    t1 = (v - sqrt(v^2 - 2 a 0.5)) / a with e = 0 and falls from the stop: q(2) = 0.5 - a (2 -
    t1)^2 / 2 (solve_ivp, whose events are seen at its own step ends, flew through)."""
    a, stop = 2.0, 0.5
    v = np.sqrt(2 * a * (stop + overshoot))
    t1 = (v - np.sqrt(v**2 - 2 * a * stop)) / a
    limits = rd.Limits(upper=[stop], restitution=0.0)
    traj = rd.simulate(
        _cart(),
        [0.0],
        [v],
        2.0,
        1e-3,
        lambda t, q, qd: np.array([-a]),
        limits=limits,
        method=method,
    )
    assert traj.q.max() <= stop + 1e-9
    assert traj.q[-1, 0] == pytest.approx(stop - a * (2.0 - t1) ** 2 / 2, abs=1e-6)
