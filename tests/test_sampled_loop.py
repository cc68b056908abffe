"""The whole sampled loop's stability (robodyn.control.stability.loop_radius): against Jury's
closed form on the double integrator, and against the runs themselves where the per-joint
bound passes but coupling, a sensor's delay, encoder differences or an integral make the loop
unstable (the warning before the run; the run's error growing), and the factor it names
making the run settle."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import robodyn as rd
from robodyn.control.stability import largest_stable_scale, loop_radius, rk4_radius

ZERO = np.zeros((1, 1))


def scalar_radius(a: float, b: float, **kwargs: object) -> float:
    T = 1e-3
    gains = (np.array([a / T**2]), np.array([b / T]), np.array([0.0]))
    return loop_radius(np.eye(1), ZERO, ZERO, gains, T, **kwargs)  # type: ignore[arg-type]


def test_the_radius_is_jurys_on_the_sampled_double_integrator():
    """Both poles inside the unit circle iff a/2 < b < 2 (a = Kp T^2 / m, b = Kv T / m)."""
    for b in np.linspace(0.05, 2.5, 30):
        for a in np.linspace(0.01, 3.0, 30):
            radius = scalar_radius(a, b)
            if abs(radius - 1.0) > 1e-9:
                assert (radius < 1.0) == (a / 2 < b < 2), (a, b, radius)


def test_a_delay_of_one_sample_is_the_closed_form_of_its_characteristic_polynomial():
    """Delay 1, true velocity: x_(k+1) = Phi x_k - Gamma K x_(k-1), so the poles are the roots
    of det(z^2 I - z Phi + Gamma K) = 0, a quartic in z written out here by hand."""
    T, a, b = 1e-3, 0.2, 0.9
    Kp, Kv = a / T**2, b / T
    Phi = np.array([[1.0, T], [0.0, 1.0]])
    Gamma = np.array([[T**2 / 2], [T]])
    K = np.array([[Kp, Kv]])
    G = Gamma @ K  # (2, 2)
    # det([[z^2 - z Phi00 + g00, -z Phi01 + g01], [-z Phi10 + g10, z^2 - z Phi11 + g11]])
    p1 = np.poly1d([1.0, -Phi[0, 0], G[0, 0]])
    p2 = np.poly1d([1.0, -Phi[1, 1], G[1, 1]])
    off = np.poly1d([-Phi[0, 1], G[0, 1]]) * np.poly1d([-Phi[1, 0], G[1, 0]])
    roots = (p1 * p2 - off).roots
    expected = np.abs(roots).max()
    got = loop_radius(np.eye(1), ZERO, ZERO, (np.array([Kp]), np.array([Kv]), np.zeros(1)), T, 1)
    assert got == pytest.approx(expected, rel=1e-9)


def unstable_messages(record: list[warnings.WarningMessage]) -> list[str]:
    return [str(w.message) for w in record if "spectral radius" in str(w.message)]


def tracking_error(traj: rd.Trajectory, q_ref: np.ndarray) -> tuple[float, float]:
    """max |q - q_ref| at the start and over the last fifth of the run."""
    error = np.abs(traj.q - q_ref).max(axis=1)
    return float(error[0]), float(error[-(len(error) // 5) :].max())


def test_a_coupled_elbow_that_every_joint_passes_is_unstable_and_says_so():
    """a/2 = 0.25, b = 0.5 on each joint's own M_jj: the per-joint bound passes, the coupled
    elbow holding q0 diverges from a small push (the case the per-joint check left out); the
    radius is that of the loop at q0, where the arm stays (a reference elsewhere would take
    the arm where M, and the radius, differ)."""
    arm = rd.arms.elbow(g=0.0)
    T, q0 = 0.01, np.array([0.1, 1.0])
    m = np.diag(arm.M(q0))
    law = rd.control.PD(0.5 * m / T**2, 0.5 * m / T, q0)
    push = q0 + np.array([1e-4, -1e-4])
    with pytest.warns(rd.RobodynWarning, match="spectral radius") as record:
        traj = rd.simulate(arm, push, np.zeros(2), 3.0, controller=law, control_dt=T)
    first, last = tracking_error(traj, q0)
    assert last > 100 * first  # it grows (to a cycle where M, hence the loop, differ)
    (message,) = unstable_messages(record.list)
    scale = float(message.split("the gains times ")[1].split(" ")[0])
    assert 0.0 < scale < 1.0
    settled = rd.control.PD(0.9 * scale * 0.5 * m / T**2, 0.9 * scale * 0.5 * m / T, q0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", rd.RobodynWarning)
        traj = rd.simulate(arm, push, np.zeros(2), 3.0, controller=settled, control_dt=T)
    first, last = tracking_error(traj, q0)
    assert last < 1e-3 * first


@pytest.mark.parametrize("true_velocity", [True, False])
def test_a_sensor_delay_makes_passing_gains_unstable_and_the_run_grows(true_velocity):
    """The polar arm without gravity (M diagonal): b = 0.8 passes the bound with no delay
    (and settles); three samples late it grows, as the radius says."""
    arm = rd.arms.polar(g=0.0)
    T, ref = 0.01, np.array([0.0, 1.0])
    q0 = ref + np.array([1e-3, -1e-3])
    m = np.diag(arm.M(ref))
    law = rd.control.PD(0.1 * m / T**2, 0.8 * m / T, ref)
    sensor = rd.Sensor(delay=3, true_velocity=true_velocity)
    with pytest.warns(rd.RobodynWarning, match="3 samples late") as record:
        try:
            traj = rd.simulate(
                arm, q0, np.zeros(2), 2.0, controller=law, control_dt=T, sensor=sensor
            )
            first, last = tracking_error(traj, ref)
            assert last > first  # growing
        except rd.SimulationError:
            pass  # it diverged, or the polar arm's radius reached 0
    (message,) = unstable_messages(record.list)
    scale = float(message.split("the gains times ")[1].split(" ")[0])
    gentle = rd.control.PD(0.8 * scale * 0.1 * m / T**2, 0.8 * scale * 0.8 * m / T, ref)
    with warnings.catch_warnings():
        warnings.simplefilter("error", rd.RobodynWarning)
        traj = rd.simulate(
            arm, q0, np.zeros(2), 4.0, controller=gentle, control_dt=T, sensor=sensor
        )
    first, last = tracking_error(traj, ref)
    assert last < 1e-2 * first


def test_an_integral_gain_too_high_is_found_by_the_whole_loop():
    arm = rd.arms.polar(g=0.0)
    T, ref = 0.01, np.array([0.0, 1.0])
    q0 = ref + np.array([1e-3, -1e-3])
    m = np.diag(arm.M(ref))
    Kp, Kv = 0.05 * m / T**2, 0.5 * m / T
    radius = loop_radius(arm.M(q0), np.zeros((2, 2)), np.zeros((2, 2)), (Kp, Kv, 0.0 * m), T)
    assert radius < 1.0
    law = rd.control.PID(arm, ref, Kp, 400.0 * m / T, Kv, period=T)
    with pytest.warns(rd.RobodynWarning, match="spectral radius"):
        try:
            traj = rd.simulate(arm, q0, np.zeros(2), 2.0, controller=law, control_dt=T)
            first, last = tracking_error(traj, ref)
            assert last > first
        except rd.SimulationError:
            pass  # it diverged, or the polar arm's radius reached 0


def test_the_largest_stable_scale_is_the_radius_crossing_one():
    def radius(s: float) -> float:
        return scalar_radius(0.1 * s, 2.5 * s)

    s = largest_stable_scale(radius)
    assert s is not None and radius(s) < 1.0 <= radius(s * 1.001)
    assert s == pytest.approx(2.0 / 2.5, rel=1e-6)  # b = 2.5 s crosses 2


def test_stable_gains_and_computed_torque_say_nothing():
    arm = rd.load("ur5")
    q0 = np.zeros(6)
    m = np.diag(arm.M(q0))
    T = 1e-3
    with warnings.catch_warnings():
        warnings.simplefilter("error", rd.RobodynWarning)
        law = rd.control.PDGravity(arm, 100.0 * m, 20.0 * m, q0 + 0.1)
        rd.simulate(arm, q0, np.zeros(6), 0.05, controller=law, control_dt=T)
        law = rd.control.ComputedTorque(arm, q0 + 0.1, 100.0, 20.0)
        rd.simulate(arm, q0, np.zeros(6), 0.05, controller=law, control_dt=T)


def test_rk4s_radius_is_its_stability_polynomial_on_a_scalar():
    for z in (-0.5, -2.0, -2.78, -2.8, -3.5):
        expected = abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)
        assert rk4_radius(np.array([[z]]), 1.0) == pytest.approx(expected, rel=1e-12)
    assert rk4_radius(np.array([[-2.78]]), 1.0) < 1.0 < rk4_radius(np.array([[-2.80]]), 1.0)


def test_a_continuous_pid_too_stiff_for_rk4_warns_with_the_dt_that_integrates_it():
    """panda under one flat PID gain (the docs' attack: it blew up at 3.5 ms with no
    warning): the warning names a dt; a little below it the run goes through and settles,
    a little above it blows up."""
    arm = rd.load("panda", locked={"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02})
    q0 = np.array([0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0])
    law = rd.control.PID(arm, q0 + 0.05, 400.0, 100.0, 60.0)
    with pytest.warns(rd.RobodynWarning, match="too stiff for RK4") as record:
        with pytest.raises(rd.SimulationError):
            rd.simulate(arm, q0, np.zeros(7), 0.2, controller=law)
    (message,) = [str(w.message) for w in record if "too stiff" in str(w.message)]
    dt = float(message.split("Take dt <= ")[1].split(" ")[0])
    assert 1e-5 < dt < 1e-3
    with warnings.catch_warnings():
        warnings.simplefilter("error", rd.RobodynWarning)
        traj = rd.simulate(arm, q0, np.zeros(7), 0.2, dt=0.95 * dt, controller=law)
    assert np.isfinite(traj.q).all() and np.abs(traj.q[-1] - q0).max() < 0.2
    with pytest.warns(rd.RobodynWarning, match="too stiff"), pytest.raises(rd.SimulationError):
        rd.simulate(arm, q0, np.zeros(7), 2.0, dt=1.1 * dt, controller=law)


def test_gains_within_rk4s_reach_and_other_integrators_say_nothing():
    arm = rd.load("ur5")
    q0 = np.zeros(6)
    m = np.diag(arm.M(q0))
    with warnings.catch_warnings():
        warnings.simplefilter("error", rd.RobodynWarning)
        law = rd.control.PDGravity(arm, 100.0 * m, 20.0 * m, q0 + 0.1)
        rd.simulate(arm, q0, np.zeros(6), 0.05, controller=law)
        stiff = rd.control.PDGravity(arm, 1e4, 3e3, q0 + 0.1)
        rd.simulate(arm, q0, np.zeros(6), 0.01, controller=stiff, method="Radau")
