"""What the docs claim of the physics holds: PassivityBased's V' in docs/control.md is the
finite difference of ``controller.lyapunov`` along a run; the first run of docs/realistic.md is
a stable sampled loop, and the flat gains it warns of are not."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import robodyn as rd

DOCS = Path(__file__).resolve().parent.parent / "docs"
PAGE = DOCS / "control.md"
#: The page's V' of PassivityBased, as written there.
DOCUMENTED = "V' = -(e_dot^T Kd e_dot + e^T Lambda Kd Lambda e) <= 0"


def test_the_passivity_based_v_dot_of_the_page_is_the_finite_difference_of_v():
    assert DOCUMENTED in PAGE.read_text(encoding="utf-8")
    arm = rd.load("elbow")
    reference = rd.trajectory.sinusoid([0.3, -0.2], [0.8, 0.8], [0.5, 0.8])
    Lambda, Kd = np.array([5.0, 8.0]), np.array([30.0, 12.0])
    law = rd.control.PassivityBased(arm, reference, Lambda, Kd)
    dt = 1e-3
    # start off the reference: e and e_dot both nonzero
    traj = rd.simulate(arm, [0.6, 0.3], [0.5, -1.0], 1.0, dt=dt, controller=law)
    V = np.array([law.lyapunov(t, q, qd) for t, q, qd in zip(traj.t, traj.q, traj.qd)])
    # five-point central differences (error O(dt^4)) at the inner samples
    measured = (V[:-4] - 8 * V[1:-3] + 8 * V[3:-1] - V[4:]) / (12 * dt)
    desired = np.array([reference(t) for t in traj.t[2:-2]])
    e = desired[:, 0] - traj.q[2:-2]
    e_dot = desired[:, 1] - traj.qd[2:-2]
    documented = -(
        np.sum(e_dot * Kd * e_dot, axis=1) + np.sum(e * Lambda * Kd * Lambda * e, axis=1)
    )
    scale = np.abs(measured).max()
    np.testing.assert_allclose(measured, documented, rtol=0, atol=1e-6 * scale)
    # the form the page once gave, -s^T Kd s - e^T Lambda Kd Lambda e, is not it
    s = -(e_dot + Lambda * e)
    old = -np.sum(s * Kd * s, axis=1) - np.sum(e * Lambda * Kd * Lambda * e, axis=1)
    assert np.abs(old - measured).max() > 0.01 * scale


def test_the_realistic_runs_first_loop_is_stable_and_flat_gains_are_not():
    page = (DOCS / "realistic.md").read_text(encoding="utf-8")
    assert "rd.control.PDGravity(arm, 400.0 * inertia, 40.0 * inertia, goal)" in page
    arm = rd.load("ur5")
    goal = np.array([0.5, -1.0, 1.0, 0.0, 0.5, 0.0])
    inertia = np.diag(arm.M(goal))
    period = 1e-3
    # a sampled PD on a joint of inertia m: the discrete loop's damping pole is 1 - Kv T / m,
    # stable inside the unit circle: Kv T / m < 2
    # scaled by diag M: 0.04 on every joint; one Kv = 40 for all: the last wrist's is not
    assert 40.0 * period / inertia.min() > 2
    limits, sensor = rd.Limits.from_arm(arm), rd.Sensor(resolution=2 * np.pi / 2**14)
    _, _, effort = limits.check(arm.n)
    runs = {}
    for name, (Kp, Kv) in {
        "scaled": (400.0 * inertia, 40.0 * inertia),
        "flat": (400.0, 40.0),
    }.items():
        law = rd.control.PDGravity(arm, Kp, Kv, goal)
        runs[name] = rd.simulate(
            arm,
            np.zeros(6),
            np.zeros(6),
            1.0,
            controller=law,
            control_dt=period,
            limits=limits,
            sensor=sensor,
        )
    late = runs["scaled"].t > 0.8
    scaled, flat = runs["scaled"], runs["flat"]
    step = 2 * np.pi / 2**14
    assert np.abs(goal - scaled.q[-1]).max() < step  # settled within an encoder step
    assert (np.abs(scaled.tau[late]) < effort).all()  # nothing saturates once settled
    wrist = flat.tau[late, 5]  # the flat gains: a limit cycle between the wrist's efforts
    assert wrist.max() == effort[5] and wrist.min() == -effort[5]
