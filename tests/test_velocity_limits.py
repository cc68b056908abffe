"""Velocity limits (reported after a run, never enforced) and unstable sampled PD gains
(warned before a run): the numbers are derived here from free fall, the URDF and M(q0)."""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest

import robodyn as rd
from robodyn.cli.simulate import realism_summary
from robodyn.control.stability import unstable_gains
from robodyn.errors import InputError, RobodynWarning

G = 9.81


def speed_warnings(record: list[warnings.WarningMessage]) -> list[str]:
    return [str(w.message) for w in record if "velocity limits" in str(w.message)]


def numbers(message: str, joint: str) -> tuple[float, float, float, float]:
    """(peak, limit, ratio, first time) of one joint's phrase in the warning."""
    m = re.search(
        rf"{joint} peak \|qd\| / limit = (\S+) / (\S+) = (\S+), first beyond it at t = (\S+) s",
        message,
    )
    assert m, message
    return tuple(float(x) for x in m.groups())  # type: ignore[return-value]


def test_a_free_fall_beyond_the_velocity_limit_warns_once_with_its_peak_and_first_time():
    # cylindrical's vertical slide h falls freely from rest (no stops given): qd_h = -g t
    arm = rd.load("cylindrical")
    dt, duration, limit = 1e-3, 0.3, 1.0
    limits = rd.Limits(velocity=[np.inf, limit, np.inf])
    with pytest.warns(RobodynWarning, match="velocity limits") as record:
        traj = rd.simulate(arm, [0.0, 0.5, 0.5], [0, 0, 0], duration, dt=dt, limits=limits)
    (message,) = speed_warnings(record.list)
    assert record.list[0].filename == __file__  # it points at the caller's line
    assert "theta" not in message and " r " not in message
    peak, shown_limit, ratio, first = numbers(message, "h")
    assert peak == pytest.approx(G * duration, rel=1e-3)
    assert shown_limit == limit
    assert ratio == pytest.approx(G * duration / limit, rel=1e-2)
    assert first == pytest.approx(math.ceil(limit / G / dt) * dt, abs=1.5 * dt)
    np.testing.assert_allclose(traj.qd[:, 1], -G * traj.t, atol=1e-9)  # not clipped


def test_a_free_falling_elbow_first_exceeds_where_its_initial_acceleration_says():
    # from rest qd = qdd(0) t + O(t^2): a limit of 1% of |qdd(0)| is crossed at t ~ 0.01 s
    arm = rd.load("elbow")
    q0 = np.array([0.3, 0.4])
    qdd0 = np.linalg.solve(arm.M(q0), -arm.G(q0))
    limit = 0.01 * np.abs(qdd0)
    with pytest.warns(RobodynWarning, match="velocity limits") as record:
        rd.simulate(arm, q0, [0, 0], 0.05, dt=1e-4, limits=rd.Limits(velocity=limit))
    (message,) = speed_warnings(record.list)
    for name in arm.joint_names:
        assert numbers(message, name)[3] == pytest.approx(0.01, rel=0.05)


def test_panda_under_a_strong_pd_passes_its_urdf_velocity_limit_and_says_so():
    arm = rd.load("panda")
    limits = rd.Limits.from_arm(arm)
    np.testing.assert_array_equal(limits.velocity, arm.model.velocityLimit)
    assert limits.velocity[0] == 2.175  # the URDF's <limit velocity="2.175">
    q0 = np.array([0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0, 0.02, 0.02])  # inside the stops
    goal = q0.copy()
    goal[:4] = [1.5, 0.5, -1.0, -2.5]
    inertia = np.diag(arm.M(q0))
    # 400 / 40 x diag M passes every joint's Kv T / M_jj < 2 but not the coupled loop (a mode
    # of M whose inertia is 1/73 of the diagonal's): it diverges holding q0
    law = rd.control.PDGravity(arm, 200.0 * inertia, 20.0 * inertia, goal)
    with pytest.warns(RobodynWarning, match="velocity limits") as record:
        traj = rd.simulate(
            arm, q0, np.zeros(arm.n), 0.3, controller=law, control_dt=1e-3, limits=limits
        )
    (message,) = speed_warnings(record.list)
    assert not [w for w in record.list if "unstable" in str(w.message)]  # scaled gains
    peaks = np.abs(traj.qd).max(axis=0)
    beyond = peaks > limits.velocity
    assert beyond[0]
    for j, name in enumerate(arm.joint_names):
        if not beyond[j]:
            assert f"{name} peak" not in message
            continue
        peak, limit, ratio, first = numbers(message, name)
        assert peak == pytest.approx(peaks[j], rel=1e-3)
        assert limit == pytest.approx(limits.velocity[j], rel=1e-3)
        assert ratio == pytest.approx(peaks[j] / limits.velocity[j], rel=1e-2)
        assert first == pytest.approx(
            traj.t[np.argmax(np.abs(traj.qd[:, j]) > limits.velocity[j])], abs=1e-9
        )
    # the CLI's summary says it too
    lines = realism_summary(traj, limits, None, arm.joint_names)
    (line,) = [x for x in lines if x.startswith("velocity")]
    assert "panda_joint1 peak |qd| / limit" in line


def test_within_the_limits_nothing_is_said():
    arm = rd.load("cylindrical")
    limits = rd.Limits(velocity=G * 0.3 * 1.01)  # the fall's peak is g t = 2.94 m/s
    with warnings.catch_warnings():
        warnings.simplefilter("error", RobodynWarning)
        traj = rd.simulate(arm, [0.0, 0.5, 0.5], [0, 0, 0], 0.3, limits=limits)
    assert not [x for x in realism_summary(traj, limits, None, arm.joint_names) if "velocity" in x]


def test_a_batch_names_the_rows_beyond_the_limit():
    # h from qd0 = 0, -0.8, +0.5 for 0.05 s: |qd| = |qd0 - g t| passes 1 only in row 1,
    # at t = 0.2 / g, peaking at 0.8 + 0.05 g
    arm = rd.load("cylindrical")
    dt, duration = 1e-3, 0.05
    Q0 = np.tile([0.0, 0.5, 0.5], (3, 1))
    QD0 = np.zeros((3, 3))
    QD0[:, 1] = [0.0, -0.8, 0.5]
    limits = rd.Limits(velocity=1.0)
    with pytest.warns(RobodynWarning, match="velocity limits") as record:
        rd.simulate_batch(arm, Q0, QD0, duration, dt=dt, limits=limits)
    (message,) = speed_warnings(record.list)
    assert "(rows 1: 1 of 3)" in message
    peak, _, _, first = numbers(message, "h")
    assert peak == pytest.approx(0.8 + G * duration, rel=1e-3)
    assert first == pytest.approx(math.ceil(0.2 / G / dt) * dt, abs=1.5 * dt)


@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan, [1.0, 0.0], -np.inf])
def test_a_velocity_limit_that_is_not_positive_is_refused(bad):
    with pytest.raises(InputError, match="velocity"):
        rd.Limits(velocity=bad)


def test_a_velocity_limit_of_the_wrong_length_is_refused():
    with pytest.raises(InputError, match="velocity"):
        rd.Limits(effort=[1.0, 2.0], velocity=[1.0, 2.0, 3.0])
    arm = rd.load("elbow")
    with pytest.raises(InputError, match="velocity"):
        rd.simulate(arm, [0, 0], [0, 0], 0.01, limits=rd.Limits(velocity=[1.0, 2.0, 3.0]))
    assert rd.Limits(velocity=None).velocity == np.inf
    assert "velocity=[1. 2.]" in repr(rd.Limits(velocity=[1.0, 2.0]))


def test_the_bound_is_jurys_on_the_sampled_double_integrator():
    # a sampled PD on one inertia m: the step matrix's spectral radius passes 1 at Kv T / m = 2
    m, T, Kp = 0.0171, 1e-3, 400.0
    for Kv in (30.0, 34.0, 34.4, 40.0):
        a, b = Kp * T**2 / m, Kv * T / m
        A = np.array([[1 - a / 2, T * (1 - b / 2)], [-a / T, 1 - b]])
        radius = np.abs(np.linalg.eigvals(A)).max()
        ratio, largest = unstable_gains(Kv, np.array([m]), T)
        assert (radius > 1) == (ratio[0] > 2)
        assert largest[0] == pytest.approx(2 * m / T)


def unstable(record: list[warnings.WarningMessage]) -> list[str]:
    return [str(w.message) for w in record if "unstable" in str(w.message)]


def test_one_flat_kv_on_ur5_warns_before_the_run_naming_the_last_wrist():
    arm = rd.load("ur5")
    q0 = np.zeros(6)
    inertia = np.diag(arm.M(q0))
    T = 1e-3
    Kv = 40.0
    expected = np.flatnonzero(Kv * T / inertia > 2)
    assert list(expected) == [5]  # only wrist 3 (M[5, 5] ~ 0.017 kg m^2)
    law = rd.control.PD(400.0, Kv, q0)
    with pytest.warns(RobodynWarning, match="unstable") as record:
        rd.simulate(arm, q0, q0, 0.01, controller=law, control_dt=T)
    (message,) = unstable(record.list)
    assert record.list[0].filename == __file__
    assert "wrist_3_joint" in message and "wrist_2_joint" not in message
    m = re.search(r"largest stable Kv there is 2 M_jj / T = ([0-9.e+-]+?)\.? ", message)
    assert m and float(m.group(1)) == pytest.approx(2 * inertia[5] / T, rel=1e-3)
    # a PID at its own period of 2 ms: Kv = 20 is unstable there too
    pid = rd.control.PID(arm, q0, 100.0, 1.0, 20.0, period=2e-3)
    assert 20.0 * 2e-3 / inertia[5] > 2
    with pytest.warns(RobodynWarning, match="unstable") as record:
        rd.simulate(arm, q0, q0, 0.01, controller=pid)
    assert "wrist_3_joint" in unstable(record.list)[0]


def test_gains_scaled_by_diag_m_continuous_control_and_computed_torque_say_nothing():
    arm = rd.load("ur5")
    q0 = np.zeros(6)
    inertia = np.diag(arm.M(q0))
    runs = [
        dict(
            controller=rd.control.PDGravity(arm, 400 * inertia, 40 * inertia, q0), control_dt=1e-3
        ),
        dict(controller=rd.control.PD(400.0, 40.0, q0)),  # continuous: no sampled loop
        dict(controller=rd.control.ComputedTorque(arm, q0, 400.0, 40.0), control_dt=1e-3),
    ]
    for kwargs in runs:
        with warnings.catch_warnings():
            warnings.simplefilter("error", RobodynWarning)
            rd.simulate(arm, q0, q0, 0.005, **kwargs)


def test_a_batch_names_the_rows_with_unstable_gains():
    arm = rd.load("ur5")
    Q0 = np.zeros((3, 6))
    inertia = np.diag(arm.M(Q0[0]))
    Kv = np.tile(40 * inertia, (3, 1))
    Kv[1, 5] = 40.0  # only row 1's wrist 3 is flat
    law = rd.control.PD(400.0, Kv, Q0[0], n=6)
    with pytest.warns(RobodynWarning, match="unstable") as record:
        rd.simulate_batch(arm, Q0, Q0, 0.005, controller=law, control_dt=1e-3)
    (message,) = unstable(record.list)
    assert "wrist_3_joint (rows 1: 1 of 3)" in message


def test_the_docs_warnings_are_what_the_runs_say():
    from pathlib import Path

    page = (Path(__file__).parents[1] / "docs" / "realistic.md").read_text(encoding="utf-8")
    shown = [x.split(": ", 1)[1] for x in page.splitlines() if x.startswith("RobodynWarning: ")]
    arm = rd.load("cylindrical")
    with pytest.warns(RobodynWarning) as record:
        limits = rd.Limits(velocity=[np.inf, 1.0, np.inf])
        rd.simulate(arm, [0.0, 0.5, 0.5], [0, 0, 0], 0.3, limits=limits)
    arm = rd.load("ur5")
    goal = np.array([0.5, -1.0, 1.0, 0.0, 0.5, 0.0])
    law = rd.control.PDGravity(arm, 400.0, 40.0, goal)
    with pytest.warns(RobodynWarning) as more, pytest.raises(rd.errors.SimulationError):
        rd.simulate(arm, np.zeros(6), np.zeros(6), 1.0, controller=law, control_dt=1e-3)
    assert shown == [str(w.message) for w in record.list + more.list]


def test_a_stiff_kp_against_a_soft_kv_warns_whatever_the_inertia() -> None:
    """a/2 >= b (Kp T >= 2 Kv): the sampled loop's determinant 1 - b + a/2 >= 1 (attack of
    issue 24: Kp = 2 M / T^2, Kv = 0.5 M / T chattered between +-effort with no warning); the
    polar arm's M is diagonal, so each joint is the double integrator the bound is exact for
    (the coupled elbow is unstable at a/2 = 0.25, b = 0.5 too: the check leaves M's
    off-diagonal terms out)."""
    arm = rd.arms.polar(g=0.0)  # M diagonal: each joint a double integrator, the bound exact
    T, q0 = 0.01, np.array([0.0, 1.0])
    m = np.diag(arm.M(q0))
    law = rd.control.PD(2.0 * m / T**2, 0.5 * m / T, [0.1, 1.1])
    with pytest.warns(rd.RobodynWarning, match=r"Kp T < 2 Kv") as caught:
        with pytest.raises(rd.SimulationError, match="diverged"):  # and unstable it is
            rd.simulate(arm, q0, q0, 1.0, controller=law, control_dt=T)
    text = str(next(w.message for w in caught if "Kp T" in str(w.message)))
    assert f"{2 * (0.5 * m[0] / T) / T:.4g}" in text  # the largest stable Kp, 2 Kv / T
    stable = rd.control.PD(0.5 * m / T**2, 0.5 * m / T, [0.1, 1.1])  # a/2 = 0.25 < b = 0.5
    with warnings.catch_warnings():
        warnings.simplefilter("error", rd.RobodynWarning)
        rd.simulate(arm, q0, q0, 0.3, controller=stable, control_dt=T)


def test_a_batch_of_variants_is_checked_with_each_rows_own_inertia() -> None:
    """Two polar arms of 10 and 0.1 kg under one PD: only the light one is unstable, in
    whichever order (the check once used arm 0's M for every row)."""
    heavy, light = rd.arms.polar(m=10.0), rd.arms.polar(m=0.1)
    q0 = np.array([0.0, 1.0])
    law = rd.control.PD(100.0, 30.0, [0.3, 1.2])
    T = 0.01
    ratios = [30.0 * T / np.diag(arm.M(q0)) for arm in (heavy, light)]
    assert (ratios[0] < 2).all() and (ratios[1] > 2).any()  # the premise, from M itself
    for arms, row in (([heavy, light], 1), ([light, heavy], 0)):
        with pytest.warns(rd.RobodynWarning, match=rf"rows {row}: 1 of 2"):
            rd.simulate_batch(
                arms, np.tile(q0, (2, 1)), np.zeros((2, 2)), 0.05, controller=law, control_dt=T
            )


def test_the_warning_is_its_own_class_a_robodyn_warning():
    """rd.VelocityLimitWarning: a filter can leave it out (the CLI does: its summary says it)
    and keep the other RobodynWarnings."""
    arm = rd.load("elbow")
    limits = rd.Limits(velocity=[0.1, 0.1])
    with pytest.warns(rd.VelocityLimitWarning) as record:
        rd.simulate(arm, [0.0, 0.0], [0.0, 0.0], 0.3, limits=limits)
    assert issubclass(rd.VelocityLimitWarning, rd.RobodynWarning)
    assert "exceeded the velocity limits" in str(record[0].message)


def test_a_failed_rows_diverged_state_is_not_reported_as_speeding():
    """Attack of issue 24: a row under Kp = 1e9 diverges in its first step; the warning said
    'peak |qd| / limit = 2.5e+30' for it. Its samples from the failure on are left out: the
    healthy row within the limit says nothing, and beyond it the peak is the healthy row's."""
    arm = rd.load("elbow")
    Kp = np.array([[10.0, 10.0], [1e9, 1e9]])
    law = rd.control.PD(Kp, Kp / 10, [0.2, 0.2])
    start = (np.zeros((2, 2)), np.zeros((2, 2)), 0.5)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        batch = rd.simulate_batch(arm, *start, controller=law, limits=rd.Limits(velocity=100.0))
    assert list(batch.failed) == [1]
    healthy = np.abs(batch.qd[0]).max(axis=0)
    assert (healthy < 100.0).all() and np.abs(batch.qd[1]).max() > 1e3  # the premise
    assert not speed_warnings(record)
    limit = 0.5 * healthy.min()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rd.simulate_batch(arm, *start, controller=law, limits=rd.Limits(velocity=limit))
    (message,) = speed_warnings(caught)
    for j, name in enumerate(arm.joint_names):
        peak, _, _, _ = numbers(message, name)
        assert peak == pytest.approx(healthy[j], rel=1e-3)
    assert "(rows 0: 1 of 2)" in message


def test_one_velocity_in_a_list_on_two_joints_says_what_was_given_and_what_is_valid():
    arm = rd.load("elbow")
    with pytest.raises(InputError) as caught:
        rd.simulate(arm, [0, 0], [0, 0], 0.01, limits=rd.Limits(velocity=[1.0]))
    message = str(caught.value)
    assert "Limits.velocity = [1.] has 1 entry" in message and "2 joints" in message
    assert "as a scalar (velocity=1)" in message and "or 2 values" in message
    with pytest.raises(InputError, match=r"Limits.upper = \[1. 1. 1.\] has 3 entries"):
        rd.simulate(arm, [0, 0], [0, 0], 0.01, limits=rd.Limits(upper=[1.0, 1.0, 1.0]))
