"""Joints on their stops as contacts (robodyn/simulation/contacts.py), and runs with several
joints on their stops at once (impacting and resting, restitution 0 to 1, a constant torque).

Oracles: the LCP's solution by enumerating every active set (unique for positive definite D);
the kinetic energy change of an impact, sum_i mu_i v_i (1 - e_i) / 2 <= 0; the momentum
(M qd)_j of every joint off its stops kept through an impact; for a run, the energy less the
constant torque's work tau . (q - q0) never rising; a stop's reaction pushing only."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import robodyn as rd
from robodyn.simulation.contacts import impulse, resting, solve_lcp

INF = np.inf


def _spd(rng: np.random.Generator, n: int) -> np.ndarray:
    """A random symmetric positive definite matrix (condition number up to ~1e3)."""
    A = rng.standard_normal((n, n))
    return A @ A.T + 1e-2 * n * np.eye(n)


def _enumerated(D: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The LCP's solution by trying every set of pushing contacts (the one whose mu >= 0 and
    w >= 0)."""
    m = len(b)
    for size in range(m + 1):
        for active in itertools.combinations(range(m), size):
            mu = np.zeros(m)
            idx = list(active)
            if idx:
                mu[idx] = np.linalg.solve(D[np.ix_(idx, idx)], -b[idx])
            w = D @ mu + b
            scale = 1e-9 * np.abs(b).max()
            if (mu >= -scale).all() and (w >= -scale).all():
                return mu
    raise AssertionError("no active set solves the LCP")


@pytest.mark.parametrize("m", [1, 2, 3, 4, 6])
def test_the_lcp_solution_is_the_enumerated_one(m):
    rng = np.random.default_rng(m)
    for _ in range(200):
        D, b = _spd(rng, m), rng.standard_normal(m)
        mu = solve_lcp(D, b)
        w = D @ mu + b
        scale = 1e-10 * (1 + np.abs(b).max()) * np.linalg.cond(D)
        assert (mu >= 0).all() and (w >= -scale).all()
        assert abs(mu @ w) <= scale * (1 + np.abs(mu).max())
        np.testing.assert_allclose(mu, _enumerated(D, b), atol=scale)


def test_an_impact_loses_the_energy_the_restitution_says_and_keeps_free_momenta():
    """Random M (n = 6), random contacts (approaching or resting, at lower or upper stops),
    restitutions per contact in [0, 1]: T+ - T- = sum_i mu_i v_i (1 - e_i) / 2 <= 0, the
    impulses push (into +away), M (qd+ - qd-) is zero off the contacts, and each contact ends
    leaving (w >= 0) or, where it pushed, at -e_i v_i."""
    rng = np.random.default_rng(5)
    n = 6
    for _ in range(500):
        M = _spd(rng, n)
        Minv = np.linalg.inv(M)
        m = int(rng.integers(1, n + 1))
        joints = np.sort(rng.choice(n, m, replace=False))
        away = rng.choice([-1.0, 1.0], m)
        qd = rng.standard_normal(n)
        speed = -np.abs(rng.standard_normal(m)) * (rng.random(m) < 0.7)  # some resting
        qd[joints] = away * speed
        e = rng.uniform(0.0, 1.0, m)
        after, pushes = impulse(Minv, qd, joints, away, e)
        mu = away * pushes
        assert (mu >= 0).all()
        change = 0.5 * after @ M @ after - 0.5 * qd @ M @ qd
        scale = 1e-10 * (1 + qd @ M @ qd) * np.linalg.cond(M)
        assert change == pytest.approx(np.sum(mu * speed * (1 - e)) / 2, abs=scale)
        assert change <= scale
        momentum = M @ (after - qd)
        off = np.setdiff1d(np.arange(n), joints)
        np.testing.assert_allclose(momentum[off], 0.0, atol=scale)
        np.testing.assert_allclose(momentum[joints], pushes, atol=scale)
        leaving = away * after[joints]
        assert (leaving >= -scale).all()
        pushed = mu > scale
        np.testing.assert_allclose(leaving[pushed], -e[pushed] * speed[pushed], atol=scale)


def test_resting_reactions_push_only_and_hold_exactly_the_pushed_joints():
    """Random M and free accelerations, joints at lower or upper stops: the reactions are
    the enumerated LCP's, a held joint's qdd is 0, a joint without a reaction accelerates
    off its stop (or stays at 0), and M (qdd - a0) is the reactions."""
    rng = np.random.default_rng(6)
    n = 5
    for _ in range(500):
        M = _spd(rng, n)
        Minv = np.linalg.inv(M)
        side = rng.choice([-1, 0, 1], n).astype(np.int8)
        a0 = rng.standard_normal(n)
        qdd, reaction = resting(Minv, a0, side)
        scale = 1e-10 * (1 + np.abs(a0).max()) * np.linalg.cond(M)
        assert (side * reaction <= 0).all()  # lower stop (-1) pushes up, upper pushes down
        assert (reaction[side == 0] == 0).all()
        np.testing.assert_allclose(M @ (qdd - a0), reaction, atol=scale * np.abs(M).max())
        away = -side * qdd
        assert (away[side != 0] >= -scale).all()
        assert (qdd[reaction != 0] == 0).all()
        active = np.flatnonzero(side)
        if active.size:
            s = -side[active].astype(float)
            D = Minv[np.ix_(active, active)] * np.outer(s, s)
            expected = s * _enumerated(D, s * a0[active])
            np.testing.assert_allclose(reaction[active], expected, atol=scale)


# --- runs: several joints on their stops at t = 0, impacting and resting ------------------


def _arms() -> dict[str, rd.Manipulator]:
    return {
        "elbow": rd.arms.elbow(),
        "cylindrical": rd.arms.cylindrical(),
        "ur5": rd.load("ur5"),
    }


ARMS = _arms()


def _case(arm: rd.Manipulator, rng: np.random.Generator):
    """(q0, qd0, limits' lower, upper, the joints put on a stop): each joint free (stops 0.2
    to 0.5 away either side), or on its lower or upper stop moving into it, resting (qd 0)
    or leaving it; at least two on a stop."""
    n = arm.n
    low, high = arm.position_limits
    low = np.where(np.isfinite(low), low, -np.pi)
    high = np.where(np.isfinite(high), high, np.pi)
    q0 = rng.uniform(low + 0.6 * (high - low) / 2, high - 0.6 * (high - low) / 2)
    q0 = np.minimum(np.maximum(q0, low + 0.5), high - 0.5)
    qd0 = rng.uniform(-2.0, 2.0, n)
    lower, upper = q0 - rng.uniform(0.2, 0.5, n), q0 + rng.uniform(0.2, 0.5, n)
    lower = np.maximum(lower, low)
    upper = np.minimum(upper, high)
    on = rng.choice(n, int(rng.integers(2, n + 1)), replace=False)
    for j in on:
        at_upper = rng.random() < 0.5
        kind = rng.choice(["into", "resting", "leaving"], p=[0.5, 0.3, 0.2])
        into = 1.0 if at_upper else -1.0
        speed = {"into": into, "resting": 0.0, "leaving": -into}[kind] * rng.uniform(0.2, 2.0)
        qd0[j] = speed
        if at_upper:
            upper[j] = q0[j]
        else:
            lower[j] = q0[j]
    for name in arm.radius_joints:  # a radius' stop stays above 0
        j = list(arm.joint_names).index(name)
        lower[j] = max(lower[j], 0.05)
        q0[j] = max(q0[j], lower[j])
    return q0, qd0, lower, upper, np.sort(on)


def _run(name: str, seed: int, restitution: float, duration: float = 0.1, dt: float = 1e-3):
    arm = ARMS[name]
    rng = np.random.default_rng(seed)
    q0, qd0, lower, upper, on = _case(arm, rng)
    tau = rng.uniform(-1.0, 1.0, arm.n) * np.abs(arm.G(q0)).max() * 0.5 + rng.uniform(-2, 2)
    limits = rd.Limits(lower=lower, upper=upper, restitution=restitution)
    traj = rd.simulate(arm, q0, qd0, duration, dt, lambda t, q, qd: tau, limits=limits)
    return arm, traj, q0, qd0, tau, lower, upper


def _check_run(arm, traj, q0, qd0, tau, lower, upper, restitution):
    M0 = arm.M(q0)
    kinetic_before = 0.5 * qd0 @ M0 @ qd0
    scale = 1.0 + kinetic_before + np.abs(traj.energy).max()
    # the impacts at t = 0: q unchanged, energy never up, free joints' momenta kept,
    # the impulses push into the stops' directions only
    np.testing.assert_array_equal(traj.q[0], q0)
    jump = M0 @ (traj.qd[0] - qd0)
    kinetic_after = 0.5 * traj.qd[0] @ M0 @ traj.qd[0]
    assert kinetic_after <= kinetic_before + 1e-12 * scale
    off = (q0 != lower) & (q0 != upper)
    np.testing.assert_allclose(jump[off], 0.0, atol=1e-9 * scale)
    assert (jump[q0 == lower] >= -1e-9 * scale).all()
    assert (jump[q0 == upper] <= 1e-9 * scale).all()
    # over the run: energy less the torque's work never rises (RK4's error aside), the
    # joints stay within their stops, and the stops' reactions push only
    balance = traj.energy - (traj.q - q0) @ tau
    assert np.max(balance - balance[0]) <= 1e-7 * scale
    assert ((traj.q >= lower) & (traj.q <= upper)).all()
    R = traj.limit_torque
    assert (R[traj.q == lower] >= 0).all() and (R[traj.q == upper] <= 0).all()
    assert (R[(traj.q != lower) & (traj.q != upper)] == 0).all()


@pytest.mark.parametrize("name", list(ARMS))
@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), restitution=st.floats(0.0, 1.0))
def test_several_joints_on_their_stops_never_gain_energy_and_stops_never_pull(
    name, seed, restitution
):
    arm, traj, q0, qd0, tau, lower, upper = _run(name, seed, restitution)
    _check_run(arm, traj, q0, qd0, tau, lower, upper, restitution)


@pytest.mark.parametrize("name", list(ARMS))
@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_one_contact_with_restitution_one_keeps_the_kinetic_energy(name, seed):
    """One joint on a stop, moving into it, no torque: with e = 1 the impact at t = 0 keeps
    the kinetic energy (the velocity reflected in M's metric) and reverses the joint."""
    arm = ARMS[name]
    rng = np.random.default_rng(seed)
    q0, qd0, lower, upper, on = _case(arm, rng)
    j = int(on[0])
    lower, upper = np.full(arm.n, -INF), np.full(arm.n, INF)
    into = np.sign(qd0[j]) or 1.0
    qd0[j] = into * max(abs(qd0[j]), 0.5)
    (upper if into > 0 else lower)[j] = q0[j]
    for name_r in arm.radius_joints:
        r = list(arm.joint_names).index(name_r)
        lower[r] = max(lower[r], min(0.05, q0[r]))
    limits = rd.Limits(lower=lower, upper=upper, restitution=1.0)
    traj = rd.simulate(arm, q0, qd0, 2e-3, 1e-3, limits=limits)
    M = arm.M(q0)
    before, after = 0.5 * qd0 @ M @ qd0, 0.5 * traj.qd[0] @ M @ traj.qd[0]
    assert after == pytest.approx(before, rel=1e-12)
    assert np.sign(traj.qd[0, j]) == -into


def test_the_rows_of_a_batch_with_several_stops_are_their_single_runs():
    """Elbow rows with both joints on or near stops (impacts, rests, departures): each row is
    its single run to RK4's accuracy (the batch splits every row's step at each row's
    impact, another RK4 solution that differs by no more than RK4's own error)."""
    arm = rd.arms.elbow()
    limits = rd.Limits(lower=[-0.3, -0.5], upper=[0.3, 0.5], restitution=0.4)
    Q0 = np.array([[0.3, -0.5], [0.0, 0.5], [-0.3, 0.2], [0.1, -0.1]])
    QD0 = np.array([[1.0, -2.0], [3.0, 0.0], [0.0, 1.0], [-2.0, 3.0]])
    duration, dt = 0.4, 2e-3
    batch = rd.simulate_batch(arm, Q0, QD0, duration, dt, limits=limits)
    assert batch.failed == {}
    for b in range(len(Q0)):
        single = rd.simulate(arm, Q0[b], QD0[b], duration, dt, limits=limits)
        finer = rd.simulate(arm, Q0[b], QD0[b], duration, dt / 2, limits=limits)
        error = max(np.abs(finer.q[::2] - single.q).max(), 1e-9)
        row = batch[b]
        np.testing.assert_allclose(row.q, single.q, rtol=0, atol=10 * error)
        np.testing.assert_allclose(row.qd, single.qd, rtol=0, atol=10 * error / dt)
        resting = (single.q == limits.lower) | (single.q == limits.upper)
        same = resting & ((row.q == limits.lower) | (row.q == limits.upper))
        np.testing.assert_allclose(row.limit_torque[same], single.limit_torque[same], atol=1e-6)
    assert (batch.limit_torque != 0).any()  # some row rested on a stop
