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
from robodyn.control.stability import MAX_LOOP_ROWS, largest_stable_scale, loop_radius
from robodyn.control.stiffness import RK4_REAL_REACH, rk4_radius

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


def quiet_run(*args: object, **kwargs: object) -> rd.Trajectory:
    """rd.simulate with every RobodynWarning an error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", rd.RobodynWarning)
        return rd.simulate(*args, **kwargs)  # type: ignore[arg-type, return-value]


def damped_polar(damping: float) -> rd.Manipulator:
    """The polar arm of 0.01 kg without gravity: M = diag(m r^2, m) = 0.01 at r = 1."""
    return rd.arms.polar(m=0.01, g=0.0, damping=damping)


def test_a_p_only_law_on_damped_joints_is_quiet_and_settles():
    """Attack of issue 24: Kv = 0 fails Kp T < 2 Kv, which holds without damping alone; the
    joints' damping stabilizes the sampled loop (the whole loop says so): no warning, and the
    run settles. Without damping it warns, and it does not settle."""
    q0, ref = np.array([0.1, 1.1]), np.array([0.0, 1.0])
    law = rd.control.PD(1.0, 0.0, ref)  # with the damping about critical: D^2 = 4 Kp M
    traj = quiet_run(damped_polar(0.2), q0, np.zeros(2), 3.0, controller=law, control_dt=1e-3)
    first, last = tracking_error(traj, ref)
    assert last < 1e-6 * first
    with pytest.warns(rd.RobodynWarning, match="Kp T < 2 Kv") as record:
        traj = rd.simulate(damped_polar(0.0), q0, np.zeros(2), 3.0, controller=law, control_dt=1e-3)
    assert "the largest stable Kp there is 2 Kv / T = 0" in str(record[0].message)
    first, last = tracking_error(traj, ref)
    assert last > 0.5 * first


@pytest.mark.parametrize(("damping", "stable"), [(0.0, False), (5.0, False), (20.0, True)])
def test_a_kv_past_2_m_over_t_is_unstable_unless_the_damping_makes_the_loop_stable(damping, stable):
    """Attack of issue 24: Kv T / M = 2.5 with M = 0.01, T = 1 ms: the whole loop with the
    joint's damping is the authority: damping 20 N m s/rad (D T / M = 2) makes it stable (the
    radius says so), the run settles and nothing is said; less damping warns naming the joint
    with its largest stable Kv (damped: more than 2 M / T, where that stops the loop's radius
    passing 1), and the run diverges."""
    arm = damped_polar(damping)
    T, ref = 1e-3, np.array([0.0, 1.0])
    q0 = ref + np.array([0.0, 1e-3])
    M = np.diag(arm.M(ref))
    Kv, Kp = 2.5 * M / T, np.full(2, 200.0)
    D = np.diag([damping, damping])
    radius = loop_radius(arm.M(ref), D, np.zeros((2, 2)), (Kp, Kv, np.zeros(2)), T)
    assert (radius < 1.0) == stable
    law = rd.control.PD(Kp, Kv, ref)
    if stable:
        traj = quiet_run(arm, q0, np.zeros(2), 2.0, controller=law, control_dt=T)
        first, last = tracking_error(traj, ref)
        assert last < 1e-3 * first
        return
    with pytest.warns(rd.RobodynWarning, match="unstable") as record:
        with pytest.raises(rd.SimulationError):
            rd.simulate(arm, q0, np.zeros(2), 2.0, controller=law, control_dt=T)
    (message,) = [str(w.message) for w in record if "unstable" in str(w.message)]
    assert "r: Kv T / M_jj(q0)" in message
    if damping:
        largest = float(message.split("the largest stable Kv there is ")[-1].split(" ")[0])
        assert 2 * M[1] / T < largest < 2.5 * M[1] / T
        for factor, below in ((0.99, True), (1.01, False)):
            gains = (Kp[1:], np.array([factor * largest]), np.zeros(1))  # the slide r alone
            assert (loop_radius(M[1:] * np.eye(1), D[1:, 1:], ZERO, gains, T) < 1.0) == below


def test_beyond_the_checked_rows_the_per_joint_rule_counts_the_damping():
    """A batch of more distinct start rows than MAX_LOOP_ROWS: the rows beyond get the
    per-joint rule with each joint's damping: the damped P-only law says nothing; the same
    rows without damping warn naming every row."""
    B = MAX_LOOP_ROWS + 4
    Q0 = np.column_stack([np.linspace(0.0, 0.2, B), np.full(B, 1.0)])
    law = rd.control.PD(1.0, 0.0, [0.0, 1.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error", rd.RobodynWarning)
        rd.simulate_batch(
            damped_polar(0.2), Q0, np.zeros((B, 2)), 0.01, controller=law, control_dt=1e-3
        )
    with pytest.warns(rd.RobodynWarning, match=rf"rows 0, 1, .*: {B} of {B}"):
        rd.simulate_batch(
            damped_polar(0.0), Q0, np.zeros((B, 2)), 0.01, controller=law, control_dt=1e-3
        )


def test_a_kv_too_high_for_the_whole_loop_gets_the_scale_of_kv_alone():
    """Attack of issue 24 (robodyn simulate elbow --controller pid --Kv 1000): the advice
    said 'no smaller gains make it stable' (all gains scaled down to 1e-4 leave the PID
    unstable at the start's gravity), yet Kv alone, smaller, is stable. The warning names
    the scales found, and Kv times 0.9 of its scale holds the arm."""
    arm = rd.load("elbow")
    q0 = np.zeros(2)
    m = np.diag(arm.M(q0))
    law = rd.control.PID(arm, q0, 100 * m, 100 * m, 1000.0, period=1e-3)
    push = q0 + np.array([1e-3, -1e-3])
    with pytest.warns(rd.RobodynWarning, match="spectral radius") as record:
        with pytest.raises(rd.SimulationError):
            rd.simulate(arm, push, np.zeros(2), 0.2, controller=law)
    (message,) = unstable_messages(record.list)
    assert "no smaller gains" not in message and "no scale" not in message
    scale = float(message.split("Kv alone times ")[1].split(",")[0].split(" ")[0])
    assert 0.0 < scale < 1.0
    gentler = rd.control.PID(arm, q0, 100 * m, 100 * m, 0.9 * scale * 1000.0, period=1e-3)
    traj = quiet_run(arm, push, np.zeros(2), 12.0, controller=gentler)
    error = np.abs(traj.q - q0).max(axis=1)  # it sags under gravity, the integral brings it back
    assert error[-len(error) // 6 :].max() < 0.25 * error.max()


def test_a_continuous_pid_with_control_dt_is_refused_before_any_warning():
    """Attack of issue 24: it warned 'unstable' (sampled by control_dt) and was then refused."""
    arm = damped_polar(0.0)
    M = np.diag(arm.M([0.0, 1.0]))
    law = rd.control.PID(arm, [0.0, 1.0], 10.0, 1.0, 3 * M / 1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", rd.RobodynWarning)
        with pytest.raises(rd.errors.InputError, match="no period"):
            rd.simulate(arm, [0.1, 1.0], np.zeros(2), 0.1, controller=law, control_dt=1e-3)


def stiff_dt(record: list[warnings.WarningMessage]) -> tuple[str, float]:
    (message,) = [str(w.message) for w in record if "too stiff for RK4" in str(w.message)]
    return message, float(message.split("Take dt <= ")[1].split(" ")[0])


@pytest.mark.parametrize("how", ["free", "sampled", "continuous"])
def test_damping_too_stiff_for_rk4_names_it_and_the_dt_that_integrates_it(how):
    """Attack of issue 24: an MJCF finger's damping (D dt / M = 281) blew RK4 up with only
    'the state diverged'. The polar arm's slide of 0.01 kg with damping 5 N s/m (D / M = 500
    1/s, M constant): free, under a sampled PD (its torque held over each step) or a
    continuous PD-gravity of small gains the warning blames the damping and names a dt; a
    little above it RK4 blows up, a little below it goes through."""
    arm = rd.arms.polar(m=0.01, g=0.0, damping=[0.0, 5.0])
    q0, qd0, ref = np.array([0.0, 1.0]), np.array([0.5, 0.5]), np.array([0.1, 1.1])
    kwargs: dict[str, object] = {
        "free": {},
        "sampled": dict(controller=rd.control.PD(0.01, 0.01, ref), control_dt=0.03),
        "continuous": dict(controller=rd.control.PDGravity(arm, 0.01, 0.01, ref)),
    }[how]
    with pytest.warns(rd.RobodynWarning, match="too stiff for RK4") as record:
        with pytest.raises(rd.SimulationError):
            rd.simulate(arm, q0, qd0, 3.0, dt=0.01, **kwargs)  # type: ignore[arg-type]
    message, dt = stiff_dt(record.list)
    assert "joint damping" in message and "r's damping 5 N m s/rad" in message
    # RK4's reach on the negative real axis, R(-x) = 1: the real root of 1 + z/2 + z^2/6 +
    # z^3/24, over (D + Kv) / M of the slide (the continuous law's Kv adds to the damping)
    roots = np.roots([1 / 24, 1 / 6, 1 / 2, 1])
    reach = -float(roots[np.abs(roots.imag) < 1e-12].real[0])
    assert reach == pytest.approx(RK4_REAL_REACH, abs=1e-3)
    rate = (5.0 + (0.01 if how == "continuous" else 0.0)) / 0.01
    assert dt == pytest.approx(reach / rate, rel=1e-3)
    for factor in (0.97, 1.03):  # 2000 steps each, the sampled law held over 6 of them
        step = factor * dt
        if how == "sampled":
            kwargs["control_dt"] = 6 * step
        if factor < 1:
            traj = quiet_run(arm, q0, qd0, 2000 * step, dt=step, **kwargs)
            assert np.isfinite(traj.q).all() and np.abs(traj.qd[-1, 1]) < 0.5
            continue
        with pytest.warns(rd.RobodynWarning, match="too stiff"):
            with pytest.raises(rd.SimulationError):  # diverged, or r driven through 0
                rd.simulate(arm, q0, qd0, 2000 * step, dt=step, **kwargs)  # type: ignore[arg-type]


def test_gains_too_stiff_are_blamed_on_the_gains_and_absurd_ones_get_no_dt():
    """The cause is the gains where the loop without them is fine at dt (the fastest modes
    with and without them named); Kp = 1e300 said 'Take dt <= 0 s': no practical dt is."""
    arm = rd.arms.polar(m=0.01, g=0.0)
    q0 = np.array([0.0, 1.0])
    law = rd.control.PD(0.0, 100.0, q0)  # Kv / M = 1e4 1/s
    with pytest.warns(rd.RobodynWarning, match="the gains make it so") as record:
        with pytest.raises(rd.SimulationError):
            rd.simulate(arm, q0, np.array([0.1, 0.1]), 1.0, dt=1e-3, controller=law)
    message, dt = stiff_dt(record.list)
    assert dt == pytest.approx(RK4_REAL_REACH / 1e4, rel=1e-3)
    assert "without them its fastest mode has |lambda| = 0 1/s" in message
    absurd = rd.control.PD(1e300, 1.0, q0 + 0.1)
    with pytest.warns(rd.RobodynWarning, match="too stiff") as record:
        with pytest.raises(rd.SimulationError):
            rd.simulate(arm, q0, np.zeros(2), 0.01, controller=absurd)
    (message,) = [str(w.message) for w in record if "too stiff" in str(w.message)]
    assert "Take dt" not in message and "beyond RK4 at any practical dt" in message


def test_a_batch_of_variants_names_the_rows_too_stiff_for_rk4():
    """Each variant's own loop: the damped slide in row 1 alone is too stiff at dt = 10 ms (D /
    M = 500 1/s), whichever row the undamped arm is in."""
    stiff, soft = (rd.arms.polar(m=0.01, g=0.0, damping=[0.0, d]) for d in (5.0, 0.0))
    Q0, QD0 = np.tile([0.0, 1.0], (2, 1)), np.tile([0.5, 0.5], (2, 1))
    for arms, row in (([soft, stiff], 1), ([stiff, soft], 0)):
        with pytest.warns(rd.RobodynWarning, match="too stiff for RK4") as record:
            batch = rd.simulate_batch(arms, Q0, QD0, 1.0, dt=0.01)
        message, _ = stiff_dt(record.list)
        assert f"makes the free run (row {row}) too stiff" in message
        assert list(batch.failed) == [row]
