"""A batch of distinct arms with joint stops (issue 24): rd.simulate_batch([arm_1, ..., arm_B],
..., limits=rd.Limits(lower=, upper=)), each row's impacts and resting reactions solved with
its own arm's M^-1, each row equal to rd.simulate of its own arm with the same arguments."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import robodyn as rd

INF = np.inf
#: PD gains the ur5 follows stably with control every 2 ms (its wrist is light)
UR5_KP = np.array([100.0, 100.0, 50.0, 2.5, 2.5, 2.5])
UR5_KV = np.array([20.0, 20.0, 10.0, 0.6, 0.6, 0.6])
KEYS = ("q", "qd", "qdd", "tau", "tau_command", "limit_torque", "energy", "controller_state")


def _variants(arm: rd.Manipulator) -> list[rd.Manipulator]:
    """Four arms of one structure: payloads and joint damping differing."""
    damping = np.linspace(0.2, 0.6, arm.n)
    return [
        arm,
        arm.with_payload(1.5),
        arm.with_joint_dynamics(damping=damping),
        arm.with_payload(3.0).with_joint_dynamics(damping=2 * damping),
    ]


def _controller(kind: str, arm: rd.Manipulator, target: np.ndarray) -> Any:
    """A law driving the joints towards ``target`` (beyond the stops): PD (no memory), PID
    continuous (its integral a state of the run) or PID sampled every 2 ms (its state updated
    at the samples); the ur5's PD is sampled by control_dt."""
    if arm.n == 2:
        Kp, Kv, Ki = np.array([300.0, 100.0]), np.array([20.0, 8.0]), 100.0
    else:
        Kp, Kv, Ki = UR5_KP, UR5_KV, 0.5 * UR5_KP
    if kind == "PD":
        return rd.control.PD(Kp, Kv, target)
    period = 2e-3 if kind == "PID sampled" or arm.n == 6 else None
    return rd.control.PID(arm, target, Kp, Ki, Kv, period=period)


def _assert_rows_are_single_runs(batch: Any, arms: list[Any], run_one: Any) -> None:
    assert batch.failed == {}
    for b, arm in enumerate(arms):
        one = run_one(b, arm)
        row = batch[b]
        for key in KEYS:
            np.testing.assert_allclose(
                getattr(row, key), getattr(one, key), rtol=0, atol=1e-10, err_msg=key
            )


def _assert_stopped(
    batch: Any, free: Any, limits: rd.Limits, joints: list[int], rests: bool = True
) -> None:
    """The stops acted on each joint of ``joints`` in every row: the row's run without them
    (``free``, the same batch without limits) passes a stop, the row stays within both; and
    (``rests``) some joint came to rest on a stop (its reaction recorded)."""
    lower, upper = np.asarray(limits.lower), np.asarray(limits.upper)
    assert ((batch.q >= lower) & (batch.q <= upper)).all()
    for j in joints:
        beyond = (free.q[:, :, j] < lower[j]) | (free.q[:, :, j] > upper[j])
        assert beyond.any(axis=1).all(), f"joint {j} passes no stop unlimited in some row"
    assert batch.limit_torque.any() == rests


ELBOW_CASES = {
    # one joint stopped (the shoulder at 0.3 rad), the elbow free
    "one stop": (rd.Limits(lower=[-INF, -INF], upper=[0.3, INF]), [0], [0.8, 0.4]),
    # both joints stopped at once
    "several stops": (rd.Limits(lower=[-0.3, -0.25], upper=[0.3, 0.25]), [0, 1], [0.8, -0.7]),
}


@pytest.mark.parametrize("kind", ["PD", "PID", "PID sampled"])
@pytest.mark.parametrize("restitution", [0.0, 0.6])
@pytest.mark.parametrize("case", list(ELBOW_CASES))
def test_elbow_variant_rows_with_stops_are_their_single_runs(case, restitution, kind):
    arm = rd.load("elbow")
    arms = _variants(arm)
    base, joints, target = ELBOW_CASES[case]
    limits = rd.Limits(lower=base.lower, upper=base.upper, restitution=restitution)
    law = _controller(kind, arm, np.array(target))
    Q0 = np.array([[0.0, 0.0], [0.1, -0.1], [-0.2, 0.1], [0.2, 0.0]])
    QD0 = np.array([[2.0, -1.0], [0.5, 1.0], [3.0, -2.0], [1.0, -0.5]])
    duration = 0.4
    batch = rd.simulate_batch(arms, Q0, QD0, duration, controller=law, limits=limits)

    def one(b, variant):  # noqa: ANN001, ANN202
        return rd.simulate(variant, Q0[b], QD0[b], duration, controller=law, limits=limits)

    _assert_rows_are_single_runs(batch, arms, one)
    free = rd.simulate_batch(arms, Q0, QD0, duration, controller=law)
    _assert_stopped(batch, free, limits, joints)


def test_the_rows_use_their_own_arms_at_the_stops():
    """The rows differ by their payloads only, from one state: their impacts differ (each
    through its own M^-1), and each is its own arm's single run, not arm 0's."""
    arm = rd.load("elbow")
    arms = [arm.with_payload(m) for m in (0.0, 2.0, 5.0)]
    limits = rd.Limits(lower=[-0.3, -0.25], upper=[0.3, 0.25], restitution=0.5)
    Q0, QD0 = np.zeros((3, 2)), np.tile([3.0, -4.0], (3, 1))
    batch = rd.simulate_batch(arms, Q0, QD0, 0.2, limits=limits)
    first = rd.simulate(arms[0], Q0[0], QD0[0], 0.2, limits=limits)
    for b, variant in enumerate(arms):
        one = rd.simulate(variant, Q0[b], QD0[b], 0.2, limits=limits)
        np.testing.assert_allclose(batch.qd[b], one.qd, rtol=0, atol=1e-10)
        if b:
            assert np.abs(batch.qd[b] - first.qd).max() > 1e-2  # the payload shows at impacts
    _assert_stopped(batch, rd.simulate_batch(arms, Q0, QD0, 0.2), limits, [0, 1], False)


UR5_CASES = {
    "one stop": ([2], [1.0, -0.6, 1.2, 0.0, 0.0, 0.0]),
    "several stops": ([0, 1, 2], [1.0, -1.0, 1.2, 0.0, 0.0, 0.0]),
}


def _ur5_limits(joints: list[int], restitution: float) -> rd.Limits:
    lower, upper = np.full(6, -INF), np.full(6, INF)
    bounds = {0: (-0.4, 0.4), 1: (-0.16, 0.3), 2: (-0.5, 0.5)}
    for j in joints:
        lower[j], upper[j] = bounds[j]
    return rd.Limits(lower=lower, upper=upper, restitution=restitution)


@pytest.mark.parametrize("kind", ["PD", "PID"])
@pytest.mark.parametrize("restitution", [0.0, 0.5])
@pytest.mark.parametrize("case", list(UR5_CASES))
def test_ur5_variant_rows_with_stops_are_their_single_runs(case, restitution, kind):
    arm = rd.load("ur5")
    arms = _variants(arm)[:3]
    joints, target = UR5_CASES[case]
    limits = _ur5_limits(joints, restitution)
    law = _controller(kind, arm, np.array(target))
    rng = np.random.default_rng(1)
    Q0 = rng.uniform(-0.15, 0.15, (3, 6))
    QD0 = rng.uniform(-0.5, 0.5, (3, 6))
    duration = 0.3
    sampled = 2e-3 if kind == "PD" else None  # the PID has its own period
    batch = rd.simulate_batch(
        arms, Q0, QD0, duration, controller=law, control_dt=sampled, limits=limits
    )

    def one(b, variant):  # noqa: ANN001, ANN202
        return rd.simulate(
            variant, Q0[b], QD0[b], duration, controller=law, control_dt=sampled, limits=limits
        )

    _assert_rows_are_single_runs(batch, arms, one)
    free = rd.simulate_batch(arms, Q0, QD0, duration, controller=law, control_dt=sampled)
    _assert_stopped(batch, free, limits, joints)


def test_ur5_variants_on_several_stops_at_once_are_their_single_runs():
    """A quick ur5 case: three payloads thrown into three stops at once, no controller."""
    arm = rd.load("ur5")
    arms = [arm.with_payload(m) for m in (0.0, 1.0, 2.5)]
    limits = _ur5_limits([0, 1, 2], 0.4)
    Q0 = np.zeros((3, 6))
    QD0 = np.tile([4.0, -4.0, 9.0, 0.0, 0.0, 0.0], (3, 1))
    batch = rd.simulate_batch(arms, Q0, QD0, 0.15, limits=limits)
    _assert_rows_are_single_runs(
        batch, arms, lambda b, a: rd.simulate(a, Q0[b], QD0[b], 0.15, limits=limits)
    )
    _assert_stopped(batch, rd.simulate_batch(arms, Q0, QD0, 0.15), limits, [0, 1, 2], False)


def test_a_failed_variant_row_stops_alone_and_the_others_keep_their_single_runs():
    arm = rd.load("elbow")
    arms = _variants(arm)[:3]
    limits = rd.Limits(lower=[-0.3, -0.25], upper=[0.3, 0.25], restitution=0.3)
    pd = rd.control.PD([60.0, 30.0], [6.0, 3.0], [0.8, -0.7])

    def controller(t, Q, QD):  # noqa: ANN001, ANN202
        tau = pd(t, Q, QD)
        if t >= 0.15:
            tau = np.array(tau)
            tau[1] = np.nan  # row 1 (on its stops by then) fails
        return tau

    controller.takes_rows = True  # type: ignore[attr-defined]
    Q0, QD0 = np.zeros((3, 2)), np.tile([2.0, -1.0], (3, 1))
    batch = rd.simulate_batch(arms, Q0, QD0, 0.3, controller=controller, limits=limits)
    assert list(batch.failed) == [1] and "NaN" in batch.failed[1][1]
    stopped = batch.t > batch.failed[1][0]
    assert not batch.limit_torque[1, stopped].any()  # a stopped run feels no stop
    for b in (0, 2):
        one = rd.simulate(arms[b], Q0[b], QD0[b], 0.3, controller=pd, limits=limits)
        for key in ("q", "qd", "tau", "limit_torque"):
            np.testing.assert_allclose(getattr(batch[b], key), getattr(one, key), atol=1e-10)
    free = rd.simulate_batch(arms, Q0, QD0, 0.3, controller=pd)
    _assert_stopped(batch, free, limits, [0, 1])


@pytest.mark.parametrize("restitution", [0.0, 0.5])
def test_a_batch_of_copies_of_one_arm_is_the_one_model_batch(restitution):
    arm = rd.load("elbow")
    limits = rd.Limits(lower=[-0.3, -0.25], upper=[0.3, 0.25], restitution=restitution)
    law = rd.control.PID(arm, [0.8, -0.7], [60.0, 30.0], 40.0, [6.0, 3.0])
    Q0 = np.array([[0.0, 0.0], [0.1, -0.1], [-0.2, 0.1]])
    QD0 = np.array([[2.0, -1.0], [0.5, 1.0], [3.0, -2.0]])
    copies = rd.simulate_batch([arm] * 3, Q0, QD0, 0.3, controller=law, limits=limits)
    shared = rd.simulate_batch(arm, Q0, QD0, 0.3, controller=law, limits=limits)
    for key in KEYS:
        np.testing.assert_allclose(
            getattr(copies, key), getattr(shared, key), rtol=0, atol=1e-10, err_msg=key
        )
    free = rd.simulate_batch(arm, Q0, QD0, 0.3, controller=law)
    _assert_stopped(shared, free, limits, [0, 1])


def test_plant_variant_rows_with_stops_are_their_single_runs():
    """Plants (a DC motor on the shoulder) of three payloads and joint dampings: each row's
    stops act through its own plant's M^-1 (reflected inertia included)."""
    motor = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, L=1e-3, Jm=1e-4, Bm=1e-5, gear=20)
    arm = rd.load("elbow")
    plants = [
        rd.actuated(arm.with_payload(m).with_joint_dynamics(damping=[d, 0.0]), [motor, None])
        for m, d in ((0.0, 0.0), (1.0, 0.2), (2.0, 0.5))
    ]
    volts = rd.control.PD([50.0, 200.0], [2.0, 10.0], [0.8, -0.7])
    limits = rd.Limits(lower=[-0.3, -0.25], upper=[0.3, 0.25], restitution=0.4)
    Q0, QD0 = np.array([[0.1, 0.0], [0.0, 0.2], [0.2, 0.1]]), np.zeros((3, 2))
    batch = rd.simulate_batch(plants, Q0, QD0, 0.3, controller=volts, limits=limits)

    def one(b, plant):  # noqa: ANN001, ANN202
        return rd.simulate(plant, Q0[b], QD0[b], 0.3, controller=volts, limits=limits)

    _assert_rows_are_single_runs(batch, plants, one)
    for b, plant in enumerate(plants):
        np.testing.assert_allclose(
            batch.actuator_state[b], one(b, plant).actuator_state, rtol=0, atol=1e-10
        )
    free = rd.simulate_batch(plants, Q0, QD0, 0.3, controller=volts)
    _assert_stopped(batch, free, limits, [0, 1])
