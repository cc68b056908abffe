"""rd.simulate(..., compiled=True) (issue 25, first slice): the generated RK4 loop against the
Python loop of the one core on the same arguments (q, qd, qdd, tau, energy to 1e-9), the
refusal of what does not compile yet, and a diverging run stopped as the Python loop stops it."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import robodyn as rd

pytest.importorskip("casadi")


@pytest.fixture(autouse=True)
def own_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("ROBODYN_CACHE", str(tmp_path_factory.getbasetemp() / "robodyn-cache"))


def laws(arm: rd.Manipulator, goal: np.ndarray) -> list:
    return [
        None,
        rd.control.PD(100.0, 20.0, goal),
        rd.control.PDGravity(arm, 100.0 * np.diag(arm.M(goal)), 20.0 * np.diag(arm.M(goal)), goal),
        rd.control.ComputedTorque(arm, goal, 100.0, 20.0),
    ]


def same(a: rd.Trajectory, b: rd.Trajectory) -> None:
    for key in ("t", "q", "qd", "qdd", "tau"):
        x, y = getattr(a, key), getattr(b, key)
        scale = max(1.0, float(np.abs(x).max()))
        assert np.abs(x - y).max() <= 1e-9 * scale, key
    np.testing.assert_allclose(
        a.energy, b.energy, rtol=0, atol=1e-9 * max(1.0, np.abs(a.energy).max())
    )


@pytest.mark.parametrize("name", ["elbow", "polar", "ur5"])
def test_a_compiled_run_is_the_python_run(name):
    arm = rd.load(name)
    goal = np.full(arm.n, 0.4)
    if name == "polar":
        goal = np.array([0.4, 1.2])
    q0 = goal - 0.3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rd.RobodynWarning)
        for law in laws(arm, goal):
            # 300 steps: one chunk of the generated loop and single steps after it
            expected = rd.simulate(arm, q0, np.zeros(arm.n), 0.3, controller=law)
            got = rd.simulate(arm, q0, np.zeros(arm.n), 0.3, controller=law, compiled=True)
            same(expected, got)


@pytest.mark.slow
def test_joint_dynamics_payloads_and_locked_joints_compile_too():
    arm = rd.load("ur5")
    rng = np.random.default_rng(1)
    variant = arm.with_joint_dynamics(
        armature=rng.uniform(0, 0.1, 6),
        damping=rng.uniform(0, 1, 6),
        friction=rng.uniform(0, 0.5, 6),
    ).with_payload(1.2)
    locked = rd.load("panda", locked={"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02})
    for model in (variant, locked):
        goal = np.full(model.n, 0.2)
        law = rd.control.ComputedTorque(model, goal, 64.0, 16.0)
        q0, qd0 = goal - 0.2, np.full(model.n, 0.1)
        same(
            rd.simulate(model, q0, qd0, 0.6, controller=law),
            rd.simulate(model, q0, qd0, 0.6, controller=law, compiled=True),
        )


def test_other_gains_reuse_the_generated_loop():
    from robodyn.compiled import runs

    arm = rd.load("elbow")
    goal = np.array([0.5, -0.2])
    rd.simulate(
        arm, goal, np.zeros(2), 0.05, controller=rd.control.PD(10.0, 2.0, goal), compiled=True
    )
    loop = runs._LOOPS[arm][("pd", 1e-3)]
    other = rd.control.PD([50.0, 40.0], [7.0, 5.0], goal + 0.1)
    same(
        rd.simulate(arm, goal, np.zeros(2), 0.4, controller=other),
        rd.simulate(arm, goal, np.zeros(2), 0.4, controller=other, compiled=True),
    )
    assert runs._LOOPS[arm][("pd", 1e-3)] is loop  # the gains and set point are inputs


def test_what_does_not_compile_yet_is_refused_naming_what_does():
    arm = rd.load("elbow")
    goal = np.array([0.5, -0.2])
    law = rd.control.PD(10.0, 2.0, goal)
    cases = [
        dict(controller=lambda t, q, qd: -qd),
        dict(controller=rd.control.PD(10.0, 2.0, rd.trajectory.quintic(goal, goal + 0.1, 0.5))),
        dict(controller=law, control_dt=0.01),
        dict(controller=law, limits=rd.Limits(effort=[5.0, 5.0])),
        dict(controller=law, method="RK45"),
        dict(controller=law, disturbance=lambda t: np.zeros(2)),
        dict(controller=rd.control.PID(arm, goal, 10.0, 1.0, 2.0)),
    ]
    for extra in cases:
        with pytest.raises(rd.RobodynError, match="what compiles"):
            rd.simulate(arm, goal, np.zeros(2), 0.1, compiled=True, **extra)
    with pytest.raises(rd.InputError, match="compiled"):
        rd.simulate(arm, goal, np.zeros(2), 0.1, compiled="yes")
    nominal = rd.control.ComputedTorque(arm, goal, 10.0, 2.0)
    with pytest.raises(rd.RobodynError, match="another arm"):
        rd.simulate(
            arm.with_payload(1.0), goal, np.zeros(2), 0.1, controller=nominal, compiled=True
        )
    with pytest.raises(rd.RobodynError, match="tracking a reference"):
        ramp = rd.trajectory.quintic(goal, goal + 0.1, 0.5)
        rd.simulate(
            arm, goal, np.zeros(2), 0.1, controller=rd.control.PD(1.0, 1.0, ramp), compiled=True
        )


def test_a_diverging_compiled_run_stops_as_the_python_run():
    arm = rd.load("elbow")
    goal = np.array([0.5, -0.2])
    law = rd.control.PD(1e7, 1e5, goal)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rd.RobodynWarning)
        with pytest.raises(rd.SimulationError) as python:
            rd.simulate(arm, np.zeros(2), np.zeros(2), 0.5, controller=law)
        with pytest.raises(rd.SimulationError) as generated:
            rd.simulate(arm, np.zeros(2), np.zeros(2), 0.5, controller=law, compiled=True)
    assert generated.value.t == pytest.approx(python.value.t, abs=1e-3)
