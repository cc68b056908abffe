"""simulate and Trajectory: physics of the integration, control modes, files, errors."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from closed_forms import closed_form
from scipy.integrate import cumulative_simpson, solve_ivp

import robodyn as rd


def test_free_elbow_matches_a_tight_integration_of_its_closed_form():
    """The closed form (derived by sympy from T and P in test_arms) integrated by DOP853 at
    rtol 1e-12 is an independent oracle for robodyn's RK4 on Pinocchio."""
    arm = rd.arms.elbow()
    M_, _, V_, G_, _, _ = closed_form("elbow")
    params = [1.0, 1.0, 1.0, 1.0, 9.81]

    def rhs(t, x):
        q, qd = x[:2], x[2:]
        M = np.array(M_(q, qd, params), dtype=float)
        force = np.ravel(V_(q, qd, params)) + np.ravel(G_(q, qd, params))
        return np.concatenate([qd, np.linalg.solve(M, -force)])

    q0, qd0 = np.array([0.3, -0.4]), np.array([0.5, 1.0])
    traj = rd.simulate(arm, q0, qd0, 3.0, dt=1e-3)
    oracle = solve_ivp(
        rhs,
        (0, 3.0),
        np.concatenate([q0, qd0]),
        method="DOP853",
        t_eval=traj.t[::100],
        rtol=1e-12,
        atol=1e-12,
    )
    np.testing.assert_allclose(traj.q[::100], oracle.y[:2].T, atol=1e-8)
    np.testing.assert_allclose(traj.qd[::100], oracle.y[2:].T, atol=1e-7)


def test_energy_is_conserved_in_free_motion_without_friction():
    arm = rd.arms.elbow()
    traj = rd.simulate(arm, [0.9, 0.5], [0.0, 0.0], 10.0, dt=1e-3)
    assert len(traj) == 10001
    drift = np.abs(traj.energy - traj.energy[0]).max() / abs(traj.energy[0])
    assert drift < 1e-6
    assert np.ptp(traj.q[:, 1]) > 1.0  # it did swing


def test_energy_decreases_with_friction():
    arm = rd.arms.elbow(damping=[0.2, 0.1], friction=[0.05, 0.05])
    traj = rd.simulate(arm, [0.9, 0.5], [0.0, 0.0], 5.0, dt=1e-3)
    assert (np.diff(traj.energy) <= 1e-9).all()
    assert traj.energy[-1] < traj.energy[0] - 1.0


def test_the_recorded_accelerations_and_energy_agree_with_the_motion_and_its_power():
    # independent of the calls the recorder makes: qdd against central differences of the
    # recorded qd, and the energy against the work of the applied torques minus friction
    arm = rd.arms.elbow(damping=[0.3, 0.1])
    controller = rd.control.PDGravity(arm, 50.0, 10.0, [0.6, -0.4])
    dt = 1e-3
    traj = rd.simulate(arm, [0.0, 0.0], [0.5, -0.5], 1.0, dt=dt, controller=controller)
    qd = traj.qd  # fourth-order central differences (the start is fast: qdd decays at ~60/s)
    central = (qd[:-4] - 8 * qd[1:-3] + 8 * qd[3:-1] - qd[4:]) / (12 * dt)
    np.testing.assert_allclose(traj.qdd[2:-2], central, atol=1e-5 * np.abs(traj.qdd).max())
    power = np.einsum("ij,ij->i", traj.qd, traj.tau - arm.F(traj.qd))
    work = cumulative_simpson(power, dx=dt, initial=0.0)
    np.testing.assert_allclose(traj.energy - traj.energy[0], work, atol=1e-5)
    assert np.abs(work).max() > 1.0  # the balance is not trivially zero


@pytest.mark.parametrize("name", ["elbow", "ur5", "cylindrical"])
def test_computed_torque_on_the_exact_model_tracks_a_quintic(name):
    arm = rd.load(name)
    lower, upper = arm.position_limits
    q0 = np.clip(np.zeros(arm.n), lower, upper) + 0.1 * (lower > 0)
    q1 = q0 + 0.5
    reference = rd.trajectory.quintic(q0, q1, 1.5)
    controller = rd.control.ComputedTorque(arm, reference, Kp=100.0, Kv=20.0)
    traj = rd.simulate(arm, q0, np.zeros(arm.n), 2.0, controller=controller)
    desired = np.array([reference(t)[0] for t in traj.t])
    assert np.abs(traj.q - desired).max() < 1e-5
    assert np.abs(traj.q[-1] - q1).max() < 1e-5


def test_computed_torque_corrects_an_initial_error_like_a_second_order_system():
    """e'' + Kv e' + Kp e = 0 with Kp = 100, Kv = 20: e(t) = e0 (1 + 10 t) exp(-10 t)."""
    arm = rd.arms.elbow()
    target = np.array([0.5, 0.5])
    controller = rd.control.ComputedTorque(arm, target, Kp=100.0, Kv=20.0)
    traj = rd.simulate(arm, [0.4, 0.6], [0.0, 0.0], 1.0, controller=controller)
    e0 = target - np.array([0.4, 0.6])
    expected = target - np.outer((1 + 10 * traj.t) * np.exp(-10 * traj.t), e0)
    np.testing.assert_allclose(traj.q, expected, atol=1e-9)


def test_pd_plus_gravity_regulates_to_its_set_point():
    arm = rd.arms.elbow(damping=0.05)
    target = np.array([0.8, -0.6])
    controller = rd.control.PDGravity(arm, Kp=[60.0, 30.0], Kv=[15.0, 8.0], q_ref=target)
    traj = rd.simulate(arm, [-1.2, 0.5], [0.0, 0.0], 8.0, controller=controller)
    assert np.abs(traj.q[-1] - target).max() < 1e-4 and np.abs(traj.qd[-1]).max() < 1e-3


def test_pd_without_gravity_compensation_leaves_a_steady_state_error():
    arm = rd.arms.elbow(damping=0.05)
    target = np.array([0.8, -0.6])
    traj = rd.simulate(arm, target, [0.0, 0.0], 8.0, controller=rd.control.PD(60.0, 15.0, target))
    np.testing.assert_allclose(60.0 * (target - traj.q[-1]), arm.G(traj.q[-1]), atol=1e-3)


def test_sampled_control_is_held_between_samples():
    arm = rd.arms.elbow()
    controller = rd.control.PDGravity(arm, 40.0, 8.0, [0.5, 0.5])
    traj = rd.simulate(
        arm, [0.0, 0.0], [0.0, 0.0], 0.1, dt=1e-3, controller=controller, control_dt=0.01
    )
    blocks = traj.tau[:100].reshape(10, 10, 2)
    np.testing.assert_array_equal(blocks, np.repeat(blocks[:, :1], 10, axis=1))
    assert not np.allclose(blocks[0, 0], blocks[1, 0])
    continuous = rd.simulate(arm, [0.0, 0.0], [0.0, 0.0], 0.1, controller=controller)
    assert np.abs(continuous.q[-1] - traj.q[-1]).max() > 1e-6  # sampling changes the motion


def test_a_disturbance_shifts_the_equilibrium_by_tau_d_over_kp():
    arm = rd.arms.elbow(damping=0.5)
    target = np.array([0.3, 0.2])
    controller = rd.control.PDGravity(arm, 50.0, 10.0, target)
    push = np.array([2.0, -1.0])
    traj = rd.simulate(arm, target, [0, 0], 6.0, controller=controller, disturbance=lambda t: push)
    np.testing.assert_allclose(traj.q[-1] - target, push / 50.0, atol=1e-4)


@pytest.mark.parametrize("method", ["RK45", "DOP853", "Radau"])
def test_adaptive_methods_agree_with_rk4(method):
    arm = rd.arms.elbow()
    controller = rd.control.PDGravity(arm, 30.0, 5.0, [0.5, -0.5])
    a = rd.simulate(arm, [0.0, 0.0], [0.0, 0.0], 1.0, dt=1e-3, controller=controller)
    b = rd.simulate(
        arm,
        [0.0, 0.0],
        [0.0, 0.0],
        1.0,
        dt=0.01,
        controller=controller,
        method=method,
        rtol=1e-10,
        atol=1e-10,
    )
    np.testing.assert_allclose(a.t[::10], b.t, atol=1e-12)
    np.testing.assert_allclose(a.q[::10], b.q, atol=1e-8)


def test_adaptive_method_with_sampled_control_agrees_with_rk4():
    arm = rd.arms.elbow()
    controller = rd.control.PDGravity(arm, 30.0, 5.0, [0.5, -0.5])
    kwargs = dict(duration=0.5, dt=1e-3, controller=controller, control_dt=0.01)
    a = rd.simulate(arm, [0.0, 0.0], [0.0, 0.0], **kwargs)
    b = rd.simulate(arm, [0.0, 0.0], [0.0, 0.0], method="DOP853", **kwargs)
    np.testing.assert_allclose(a.q, b.q, atol=1e-9)
    np.testing.assert_allclose(a.tau, b.tau, atol=1e-7)


def test_step_is_adjusted_to_fit_the_duration():
    traj = rd.simulate(rd.arms.elbow(), [0, 0], [0, 0], 1.0, dt=0.3)
    np.testing.assert_allclose(traj.t, [0, 0.25, 0.5, 0.75, 1.0])


def test_energy_lost_is_the_work_of_friction():
    """dE/dt = -qd^T F(qd): the double pendulum of example-robot-data has joint damping and
    continuous joints (integrated as angles)."""
    arm = rd.load("double_pendulum_continuous")
    assert arm.damping.all()
    traj = rd.simulate(arm, [0.2, 0.1], [0.0, 0.0], 2.0)
    power = np.einsum("ij,ij->i", traj.qd, np.array([arm.F(v) for v in traj.qd]))
    work = np.concatenate([[0.0], np.cumsum((power[1:] + power[:-1]) / 2 * np.diff(traj.t))])
    np.testing.assert_allclose(traj.energy - traj.energy[0], -work, atol=1e-5)  # trapezoid rule
    assert traj.q.shape == (2001, 2) and traj.energy[-1] < traj.energy[0] - 0.1


# --- stopping -------------------------------------------------------------------------------


def test_a_singular_start_stops_at_time_zero():
    with pytest.raises(rd.SimulationError, match=r"stopped at t = 0 s: M\(q\) is singular"):
        rd.simulate(rd.arms.polar(), [0.3, 0.0], [0.0, 0.0], 1.0)


def test_the_polar_arm_falling_to_r_zero_stops_naming_the_time():
    """Pointing straight up, the mass falls along the arm: r = r0 - g t^2 / 2."""
    r0 = 0.5
    with pytest.raises(rd.SimulationError, match="r reached 0, where the model ends") as info:
        rd.simulate(rd.arms.polar(), [np.pi / 2, r0], [0.0, 0.0], 1.0)
    assert info.value.t == pytest.approx(np.sqrt(2 * r0 / 9.81), abs=2e-3)
    assert 0 < info.value.q[1] < 0.01
    with pytest.raises(rd.SimulationError, match="r reached 0") as adaptive:
        rd.simulate(rd.arms.polar(), [np.pi / 2, r0], [0.0, 0.0], 1.0, method="RK45")
    assert adaptive.value.t == pytest.approx(np.sqrt(2 * r0 / 9.81), abs=2e-3)


def test_a_diverging_controller_stops_the_simulation():
    def explode(t, q, qd):
        return np.full(2, np.inf) if t > 0.05 else np.zeros(2)

    with pytest.raises(rd.SimulationError, match="stopped at t = 0.05"):
        rd.simulate(rd.arms.elbow(), [0, 0], [0, 0], 1.0, controller=explode)


# --- files ----------------------------------------------------------------------------------


@pytest.fixture
def traj():
    arm = rd.arms.elbow()
    return rd.simulate(arm, [0.1, 0.2], [0, 0], 0.05, controller=rd.control.PD(5, 1, [0, 0]))


def test_trajectory_saves_and_loads(traj, tmp_path):
    path = traj.save(tmp_path / "run.npz")
    back = rd.Trajectory.load(path)
    for name in ("t", "q", "qd", "qdd", "tau", "energy"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))
    assert back.robot == "elbow" and back.joint_names == ["theta1", "theta2"]


def test_trajectory_writes_csv(traj, tmp_path):
    lines = traj.to_csv(tmp_path / "run.csv").read_text().splitlines()
    assert lines[0].startswith("t,q_theta1,q_theta2,qd_theta1") and lines[0].endswith(",energy")
    assert len(lines) == len(traj) + 1
    assert [float(v) for v in lines[1].split(",")][:3] == [0.0, 0.1, 0.2]


def test_trajectory_plots_a_png(traj, tmp_path):
    traj.plot(tmp_path / "run.png", reference=rd.trajectory.hold([0, 0]))
    path = tmp_path / "run.png"
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


def test_loading_a_file_that_is_not_a_trajectory(tmp_path):
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(rd.RobodynError, match="is not a robodyn trajectory: it lacks t"):
        rd.Trajectory.load(tmp_path / "other.npz")
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(rd.RobodynError, match="cannot read"):
        rd.Trajectory.load(tmp_path / "junk.npz")
    with pytest.raises(FileNotFoundError):
        rd.Trajectory.load(tmp_path / "missing.npz")


def test_saving_into_a_missing_folder_is_a_clear_error(traj, tmp_path):
    for write in (traj.save, traj.to_csv, traj.plot):
        suffix = ".png" if write == traj.plot else ".out"
        with pytest.raises(rd.RobodynError, match="does not exist"):
            write(tmp_path / "no" / "such" / f"run{suffix}")


# --- bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "controller, match",
    [
        (lambda t, q, qd: np.zeros(3), r"t = 0 s: the controller returned shape \(3,\)"),
        (lambda t, q, qd: [np.nan, 0.0], r"t = 0 s: the controller returned \[nan"),
        (
            lambda t, q, qd: np.zeros(2) if t < 0.05 else np.zeros(3),
            r"t = 0.05\d* s: .*shape \(3,\)",
        ),
        (lambda t, q, qd: np.zeros(2) if t < 0.05 else None, r"t = 0.05\d* s: .*returned None"),
        (lambda t, q, qd: np.zeros(2) if t < 0.05 else "ab", r"t = 0.05\d* s: .*returned 'ab'"),
    ],
)
@pytest.mark.parametrize("method", ["rk4", "RK45"])
def test_a_bad_controller_output_stops_the_run_naming_the_time(controller, match, method):
    with pytest.raises(rd.SimulationError, match=match) as info:
        rd.simulate(
            rd.arms.elbow(), [0.0, 0.0], [0.0, 0.0], 0.1, controller=controller, method=method
        )
    assert ".cpp" not in str(info.value) and ".hpp" not in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(duration=0.0), "duration must be a finite time >= 1e-09"),
        (dict(duration=float("nan")), "duration must be"),
        (dict(dt=-1e-3), "dt must be a finite time >= 1e-09"),
        (dict(control_dt=0.0015), r"control_dt = 0.0015 s must be a whole multiple"),
        (dict(method="euler"), "method 'euler' is unknown; valid: rk4, RK45"),
        (dict(controller="pd"), "controller must be a callable"),
        (dict(disturbance=lambda t: np.zeros(5)), r"disturbance\(0\) returned shape \(5,\)"),
        (dict(q0=[0.0]), r"q0 has shape \(1,\), expected shape \(2,\)"),
        (dict(qd0=[0.0, np.nan]), "qd0 holds NaN"),
        (dict(duration=1e9), r"duration / dt = 1e\+12 steps; one run takes at most 1e\+07"),
    ],
)
def test_simulate_rejects_bad_arguments(kwargs, match):
    args = dict(q0=[0.0, 0.0], qd0=[0.0, 0.0], duration=0.1)
    args.update(kwargs)
    with pytest.raises(rd.InputError, match=match):
        rd.simulate(rd.arms.elbow(), **args)


def test_progress_bar_shows_on_stderr_only_when_asked(capsys):
    traj = rd.simulate(rd.arms.elbow(), [0, 0], [0, 0], 0.05, progress=True)
    assert len(traj) == 51
    err = capsys.readouterr().err
    assert "simulate elbow" in err and "/50 [" in err  # the bar, counting the 50 steps
    rd.simulate(rd.arms.elbow(), [0, 0], [0, 0], 0.05)
    assert capsys.readouterr().err == ""


def test_loading_a_trajectory_with_inconsistent_shapes(traj, tmp_path):
    arrays = {k: getattr(traj, k) for k in ("t", "q", "qd", "qdd", "tau", "energy")}
    arrays["qd"] = arrays["qd"][:, :1]
    np.savez(
        tmp_path / "bad.npz",
        **arrays,
        robot=np.array("elbow"),
        joint_names=np.array(["theta1", "theta2"]),
    )
    with pytest.raises(rd.RobodynError, match=r"qd has shape \(\d+, 1\), expected \(\d+, 2\)"):
        rd.Trajectory.load(tmp_path / "bad.npz")


# --- the system protocol, stop conditions, controllers' arrays ----------------------------------


class _Oscillator:
    """x = [q; qd] of a unit harmonic oscillator, qdd = -q + u: a system that is no arm."""

    name, n, state_size, input_size = "oscillator", 1, 2, 1
    plant_size, rows, may_stop, actuated = 2, None, False, False

    def derivative(self, t, x, u):
        return np.array([x[1], -x[0] + u[0]])

    def stop_reason(self, t, x):
        return None

    def failure(self, t, x):
        return "diverged"


def test_the_integrators_run_any_system_of_the_protocol():
    from robodyn.simulation import integrators

    zero = np.zeros(1)
    t, X, U, XD = integrators.rk4(
        _Oscillator(), np.array([1.0, 0.0]), 1000, 1e-3, lambda t, x: zero, None, False
    )
    np.testing.assert_allclose(X[:, 0], np.cos(t), atol=1e-12)
    t, X, _, _ = integrators.adaptive(
        _Oscillator(),
        np.array([1.0, 0.0]),
        100,
        1e-2,
        lambda t, x: zero,
        None,
        "DOP853",
        1e-12,
        1e-12,
    )
    np.testing.assert_allclose(X[:, 1], -np.sin(t), atol=1e-9)


def _lift_urdf() -> str:
    """A mass on a vertical prismatic joint whose limits [0.1, 1] m lie above 0: no radius."""
    return (
        '<robot name="lift"><link name="base"/><link name="carriage"><inertial>'
        '<mass value="2"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>'
        '</inertial></link><joint name="h" type="prismatic"><parent link="base"/>'
        '<child link="carriage"/><axis xyz="0 0 1"/>'
        '<limit lower="0.1" upper="1" effort="100" velocity="1"/></joint></robot>'
    )


@pytest.mark.parametrize("method", ["rk4", "RK45"])
def test_a_prismatic_joint_with_positive_limits_is_no_radius_and_falls_through_zero(method):
    """Only declared radii stop a run (robodyn:radius, as the polar and cylindrical arms
    declare r); a lift falling freely follows h = h0 - g t^2 / 2 through 0."""
    arm = rd.from_urdf_string(_lift_urdf())
    assert arm.radius_joints == [] and rd.arms.polar().radius_joints == ["r"]
    traj = rd.simulate(arm, [0.5], [0.0], 0.5, method=method)
    np.testing.assert_allclose(traj.q[:, 0], 0.5 - 9.81 * traj.t**2 / 2, atol=1e-9)
    assert traj.q[-1, 0] < 0


def _finishes(seconds, call):
    outcome = []

    def run():
        try:
            outcome.append(call())
        except BaseException as err:  # noqa: BLE001 - the test inspects it
            outcome.append(err)

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(seconds)
    assert not worker.is_alive(), f"still running after {seconds} s"
    return outcome[0]


@pytest.mark.parametrize("method", ["RK45", "DOP853", "Radau", "rk4"])
def test_a_state_turning_nan_stops_every_method_instead_of_hanging(method):
    polar = rd.arms.polar()
    outcome = _finishes(30, lambda: rd.simulate(polar, [0.3, 0.0], [0, 0], 1.0, method=method))
    assert isinstance(outcome, rd.SimulationError), outcome
    assert "M(q) is singular" in str(outcome) and outcome.t == 0.0


@pytest.mark.parametrize(
    ("tolerances", "match"),
    [
        (dict(rtol=float("nan")), "rtol must be a finite number > 0"),
        (dict(atol=float("nan")), "atol must be a finite number > 0"),
        (dict(rtol=-1e-6), "rtol must be"),
        (dict(atol=0.0), "atol must be"),
        (dict(rtol="1e-6"), "rtol must be"),
        (dict(atol=None), "atol must be"),
    ],
)
def test_bad_tolerances_are_an_input_error(tolerances, match):
    with pytest.raises(rd.InputError, match=match):
        rd.simulate(rd.arms.elbow(), [0, 0], [0, 0], 0.1, method="RK45", **tolerances)


def test_controllers_get_read_only_states():
    def nudging(t, q, qd):
        q += 0.001  # would move the arm if it were the integrator's own array
        return np.zeros(2)

    with pytest.raises(ValueError, match="read-only"):
        rd.simulate(rd.arms.elbow(), [0, 0], [0, 0], 0.01, controller=nudging)
    seen = []
    rd.simulate(
        rd.arms.elbow(),
        [0, 0],
        [0, 0],
        0.01,
        controller=lambda t, q, qd: seen.append(q) or np.zeros(2),
    )
    assert seen and not any(q.flags.writeable for q in seen)


# --- Trajectory files ---------------------------------------------------------------------------


def _saved(traj, tmp_path, **changes):
    arrays = {k: getattr(traj, k) for k in ("t", "q", "qd", "qdd", "tau", "energy")}
    arrays.update(robot=np.array(traj.robot), joint_names=np.array(traj.joint_names))
    arrays.update(changes)
    path = tmp_path / "run.npz"
    np.savez(path, **arrays)
    return path


def test_a_damaged_trajectory_file_is_a_robodyn_error(traj, tmp_path):
    good = traj.save(tmp_path / "good.npz").read_bytes()
    cases = {
        "truncated.npz": good[: len(good) // 2],
        "empty.npz": b"",
        "picture.npz": b"\x89PNG\r\n\x1a\n" + bytes(100),
    }
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(rd.RobodynError, match="cannot read .* as a robodyn trajectory"):
            rd.Trajectory.load(tmp_path / name)
    np.save(tmp_path / "array.npy", np.zeros(3))
    (tmp_path / "array.npy").rename(tmp_path / "renamed.npz")
    with pytest.raises(rd.RobodynError, match="cannot read .* as a robodyn trajectory"):
        rd.Trajectory.load(tmp_path / "renamed.npz")


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda tr: dict(t=np.where(np.arange(len(tr.t)) == 3, np.nan, tr.t)), "t holds NaN"),
        (lambda tr: dict(t=np.full_like(tr.t, np.inf)), "t holds NaN or infinity"),
        (lambda tr: dict(t=np.stack([tr.t, tr.t])), r"t has shape \(2, 51\)"),
        (lambda tr: dict(t=tr.t[::-1].copy()), "t must increase"),
        (lambda tr: dict(energy=tr.energy[:-1]), r"energy has shape \(50,\), expected \(51,\)"),
        (lambda tr: dict(q=np.where(tr.q > 0.1, np.nan, tr.q)), "q holds NaN"),
        (lambda tr: dict(qd=tr.qd.astype(str)), "qd holds <U32 values"),
        (lambda tr: dict(robot=np.array(3.0)), "robot must be a name"),
    ],
)
def test_a_trajectory_file_is_checked_on_load(traj, tmp_path, change, match):
    path = _saved(traj, tmp_path, **change(traj))
    with pytest.raises(rd.RobodynError, match=match) as info:
        rd.Trajectory.load(path)
    assert str(info.value).count("robodyn trajectory") == 1  # one message, not wrapped twice


def test_a_huge_time_span_is_refused_by_the_page_writer_not_by_memory(traj, tmp_path):
    t = traj.t.copy()
    t[-1] = 1e9
    long = rd.Trajectory.load(_saved(traj, tmp_path, t=t))
    viewer = rd.Viewer(rd.arms.elbow(), live=False)
    with pytest.raises(rd.RobodynError, match="even at speed 1000 it takes more"):
        viewer.save_html(tmp_path / "long.html", long)


@pytest.mark.parametrize("writer", ["save", "to_csv"])
def test_a_full_disk_is_a_robodyn_error(traj, writer):
    with pytest.raises(rd.RobodynError, match="cannot write '/dev/full'"):
        getattr(traj, writer)("/dev/full")


@pytest.mark.parametrize("path", ["run.xyz", "run", "run.npz"])
def test_plot_refuses_a_suffix_that_is_no_image_format(traj, tmp_path, path):
    with pytest.raises(rd.RobodynError, match="is not an image format; valid: .png"):
        traj.plot(tmp_path / path)


def _fields(traj: rd.Trajectory) -> dict:  # noqa: ANN001
    return {k: getattr(traj, k) for k in ("t", "q", "qd", "qdd", "tau", "energy")}


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda tr: dict(q=np.where(tr.q > 0.1, np.nan, tr.q)), "q holds NaN or infinity"),
        (lambda tr: dict(t=tr.t[::-1].copy()), "t must increase"),
        (lambda tr: dict(t=None), "t must hold real numbers"),
        (lambda tr: dict(qd=[[0.1, True]] * len(tr.t)), "qd must hold real numbers"),
        (lambda tr: dict(tau=tr.tau.astype(str)), "tau holds <U32 values, expected numbers"),
        (lambda tr: dict(energy=tr.energy[:-1]), r"energy has shape \(50,\), expected \(51,\)"),
        (lambda tr: dict(t=tr.t[:0]), r"t has shape \(0,\), expected \(N,\) with 1 <= N"),
        (lambda tr: dict(robot=3.0), "robot must be a name"),
        (lambda tr: dict(joint_names=["theta1", 2]), "joint_names must be a list of names"),
        (lambda tr: dict(u=tr.u[:, :1]), r"u has shape \(51, 1\), expected \(51, 2\)"),
    ],
)
def test_a_trajectory_built_by_hand_is_checked_as_a_loaded_one(traj, change, match):
    with pytest.raises(rd.RobodynError, match=match) as info:
        rd.Trajectory(
            **{
                **_fields(traj),
                "robot": "elbow",
                "joint_names": ["theta1", "theta2"],
                **change(traj),
            }
        )
    assert "what rd.Trajectory was given" in str(info.value)


def test_a_trajectory_built_by_hand_from_lists_holds_float_arrays(traj):
    lists = {k: v.tolist() for k, v in _fields(traj).items()}
    built = rd.Trajectory(**lists, robot="elbow", joint_names=("theta1", "theta2"))
    for key, value in _fields(traj).items():
        np.testing.assert_array_equal(getattr(built, key), value)
        assert getattr(built, key).dtype == np.float64
    np.testing.assert_array_equal(built.u, traj.tau)  # u defaults to tau
    assert built.actuator_state.shape == (len(traj), 0)
    assert built.joint_names == ["theta1", "theta2"]


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"reference": 3.0}, r"reference must be a callable t -> \(q_d, qd_d, qdd_d\)"),
        ({"reference": lambda t: None}, r"reference\(t\) must return \(q_d, qd_d, qdd_d\)"),
        ({"reference": lambda t: ([0.0, np.nan],)}, r"reference\(0\)\[0\] holds NaN"),
        ({"reference": lambda t: ([0.0],)}, r"reference\(0\)\[0\] has shape \(1,\)"),
        ({"currents": 3}, r"currents must be \(names, values\)"),
        ({"currents": (["i"], np.zeros((51, 2)))}, r"currents' values have shape \(51, 2\)"),
        ({"currents": ([1], np.zeros((51, 1)))}, "currents' names must be a list of str"),
        ({"currents": (["i"], np.full((51, 1), np.inf))}, "currents' values hold NaN"),
        ({"currents": (["i"], "x")}, "currents' values must hold real numbers"),
    ],
)
def test_plot_refuses_a_bad_reference_or_bad_currents(traj, tmp_path, options, match):
    with pytest.raises(rd.InputError, match=match):
        traj.plot(tmp_path / "run.png", **options)
    assert not (tmp_path / "run.png").exists()


def test_plot_draws_motor_currents_given_as_lists(traj, tmp_path):
    currents = (["theta1.i"], np.linspace(0, 1, len(traj)).reshape(-1, 1).tolist())
    traj.plot(tmp_path / "run.png", currents=currents)
    assert (tmp_path / "run.png").stat().st_size > 0


@pytest.mark.parametrize("run", ["simulate", "simulate_batch"])
def test_a_step_longer_than_the_duration_is_refused(run):
    arm = rd.load("elbow")
    with pytest.raises(rd.InputError, match=r"dt = 5 s is longer than the duration 2 s"):
        if run == "simulate":
            rd.simulate(arm, [0, 0], [0, 0], 2.0, dt=5.0)
        else:
            rd.simulate_batch(arm, [[0, 0]], [[0, 0]], 2.0, dt=5.0)
