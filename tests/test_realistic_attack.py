"""A demanding user's attack on the realistic-run names (rd.Limits, rd.Sensor, the new
records): bad input refused where it is given, stops on every arm kind, the physics of
impacts (closed forms of energy and reactions) with every integrator."""

import time

import numpy as np
import pytest

import robodyn as rd
from robodyn.errors import InputError, RobodynError

G = 9.81
METHODS = ["rk4", "RK45", "DOP853", "Radau"]


# --- bad input, refused where it is given ------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"lower": 1.0, "upper": 0.0}, "lower = 1 >= upper = 0"),
        ({"lower": 0.5, "upper": 0.5}, "room to move"),
        ({"lower": [0.0, 1.0], "upper": [1.0, 1.0]}, "joint 1"),
        ({"lower": 0.0, "upper": [1.0, -1.0]}, "joint 1"),
        ({"lower": [0.0, 0.0], "upper": [1.0, 1.0, 1.0]}, "lower has 2 entries.*upper 3"),
        ({"upper": [1.0, 1.0], "effort": [1.0, 1.0, 1.0]}, "upper has 2 entries.*effort 3"),
    ],
)
def test_limits_without_room_or_of_mismatched_lengths_are_refused_when_made(kwargs, match):
    with pytest.raises(InputError, match=match):
        rd.Limits(**kwargs)


def test_limits_that_fit_together_are_kept() -> None:
    limits = rd.Limits(lower=[0.0, -1.0], upper=1.0, effort=[2.0, 3.0])
    lower, upper, effort = limits.check(2)
    np.testing.assert_array_equal(upper, [1.0, 1.0])
    np.testing.assert_array_equal(effort, [2.0, 3.0])


@pytest.mark.parametrize("arm_name", ["cylindrical", "polar"])
@pytest.mark.parametrize("stop", [0.0, -0.2])
def test_a_stop_at_or_below_zero_on_a_radius_is_refused(arm_name, stop) -> None:
    """The model ends at r = 0: the run would stop there before such a stop could act."""
    arm = rd.load(arm_name)
    j = arm.joint_names.index(arm.radius_joints[0])
    lower = np.full(arm.n, -np.inf)
    lower[j] = stop
    q0 = np.zeros(arm.n)
    q0[j] = 0.5
    with pytest.raises(InputError, match="radius") as err:
        rd.simulate(arm, q0, np.zeros(arm.n), 0.01, limits=rd.Limits(lower=lower))
    assert err.value.argument == "lower"


def test_a_stop_above_zero_on_a_radius_holds_it() -> None:
    arm = rd.arms.cylindrical(g=G)
    limits = rd.Limits(lower=[-np.inf, -np.inf, 0.05])
    traj = rd.simulate(arm, [0.0, 0.5, 0.5], [0.0, 0.0, -2.0], 0.5, limits=limits)
    assert traj.q[:, 2].min() == 0.05


@pytest.mark.parametrize("key", ["tau_command", "limit_torque", "q_measured"])
@pytest.mark.parametrize("empty", ["rows", "columns"])
def test_a_trajectory_by_hand_refuses_an_empty_record_of_the_wrong_shape(key, empty) -> None:
    """(N, 0) or (0, n) is no default left in place: a silent default would hide it."""
    N, n = 5, 2
    base = {k: np.zeros((N, n)) for k in ("q", "qd", "qdd", "tau")}
    shape = (N, 0) if empty == "columns" else (0, n)
    with pytest.raises(RobodynError, match=f"{key} has shape"):
        rd.Trajectory(t=np.arange(N) * 1e-3, energy=np.zeros(N), **base, **{key: np.zeros(shape)})


def test_a_batch_by_hand_refuses_an_empty_record_of_the_wrong_shape() -> None:
    B, N, n = 2, 4, 2
    base = {k: np.zeros((B, N, n)) for k in ("q", "qd", "qdd", "tau")}
    with pytest.raises(RobodynError, match="tau_command has shape"):
        rd.BatchTrajectory(
            t=np.arange(N) * 1e-3, energy=np.zeros((B, N)), **base, tau_command=np.zeros((B, N, 0))
        )


# --- impacts: closed forms -----------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
def test_rattling_between_close_stops_ends_at_rest_for_every_method(method) -> None:
    """Stops 1 um apart at 5 m/s: millions of impacts a second; the joint comes to rest
    (beyond Stops.MAX_EVENTS impacts in a sample) instead of failing as 'diverged'."""
    arm = rd.arms.cylindrical(g=0.0)
    gap = 1e-6
    limits = rd.Limits(lower=[-np.inf, 0.5, 0.1], upper=[np.inf, 0.5 + gap, 1.5], restitution=1.0)
    from robodyn.simulation.stops import MAX_EVENTS

    with pytest.warns(rd.RobodynWarning, match=f"more than {MAX_EVENTS} impacts in one step"):
        traj = rd.simulate(arm, [0, 0.5, 0.5], [0, 5.0, 0], 0.05, limits=limits, method=method)
    assert ((traj.q[:, 1] >= 0.5) & (traj.q[:, 1] <= 0.5 + gap)).all()
    assert traj.qd[-1, 1] == 0.0


@pytest.mark.parametrize("method", METHODS)
def test_restitution_one_conserves_energy_with_two_coupled_joints_on_stops(method) -> None:
    arm = rd.arms.elbow(m1=1.2, m2=0.8, g=0.0)
    limits = rd.Limits(lower=-1.0, upper=1.0, restitution=1.0)
    traj = rd.simulate(arm, [0.5, 0.5], [1.0, 1.0], 2.0, limits=limits, method=method)
    assert (np.abs(traj.q) <= 1.0).all()
    assert traj.q.max() > 1.0 - 1e-2  # it did reach the stops
    tol = 1e-10 if method == "rk4" else 1e-6
    np.testing.assert_allclose(traj.energy, traj.energy[0], rtol=tol)


@pytest.mark.parametrize("e", [0.0, 0.4, 0.8])
def test_an_impact_at_the_start_loses_one_minus_e_squared_of_the_energy_along_the_stop(e):
    """Starting on the elbow's upper stop moving into it: T+ = T- - (1 - e^2) (J v)^2 /
    (2 J M^-1 J^T), J = e_2 (no gravity: the energy is T)."""
    arm = rd.arms.elbow(m1=1.2, m2=0.8, g=0.0)
    q0, v = np.array([0.3, 1.0]), np.array([0.7, 2.0])
    traj = rd.simulate(arm, q0, v, 1e-3, limits=rd.Limits(upper=[np.inf, 1.0], restitution=e))
    M = np.asarray(arm.M(q0))
    T_before = 0.5 * v @ M @ v
    along = 0.5 * v[1] ** 2 / np.linalg.inv(M)[1, 1]
    assert traj.energy[0] == pytest.approx(T_before - (1 - e**2) * along, rel=1e-12)
    assert traj.qd[0, 1] == pytest.approx(-e * v[1], abs=1e-12)


@pytest.mark.parametrize("method", METHODS)
def test_a_huge_push_into_a_stop_rests_with_the_reaction_of_the_push(method) -> None:
    arm = rd.arms.cylindrical(m1=1.3, m2=0.7, g=G)
    m = float(arm.G([0.0, 0.5, 0.5])[1] / G)
    push = 1e5

    def controller(t, q, qd):
        return np.array([0.0, -push, 0.0])

    limits = rd.Limits(lower=[-np.inf, 0.0, 0.1])  # no effort limit: the push is applied
    traj = rd.simulate(arm, [0, 0.5, 0.5], [0, 0, 0], 0.2, controller=controller, limits=limits)
    on = traj.q[:, 1] == 0.0
    assert on[-10:].all() and (traj.qd[on, 1] == 0.0).all()
    np.testing.assert_allclose(traj.limit_torque[on, 1], push + m * G, rtol=1e-12)


@pytest.mark.parametrize("method", METHODS)
def test_zeno_bouncing_with_e_0_9_ends_at_rest_in_bounded_time(method) -> None:
    """Bounces from h end by T (1 + 2 e / (1 - e)), T = sqrt(2 h / g); then it rests with
    the weight on the stop."""
    arm = rd.arms.cylindrical(m1=1.3, m2=0.7, g=G)
    h, e = 0.2, 0.9
    end = np.sqrt(2 * h / G) * (1 + 2 * e / (1 - e))
    start = time.perf_counter()
    traj = rd.simulate(
        arm, [0, h, 0.5], [0, 0, 0], end + 0.3, limits=rd.Limits.from_arm(arm, e), method=method
    )
    assert time.perf_counter() - start < 60.0
    late = traj.t > end + 0.1
    assert (traj.q[late, 1] == 0.0).all()
    m = float(arm.G([0.0, 0.5, 0.5])[1] / G)
    np.testing.assert_allclose(traj.limit_torque[late, 1], m * G, rtol=1e-12)


def test_a_plant_with_stops_and_a_sensor_rests_on_its_stop() -> None:
    motor = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, L=2e-3, Jm=1e-4, Bm=1e-5, gear=50)
    plant = rd.actuated(rd.load("elbow"), [motor, motor])
    limits = rd.Limits(lower=[-np.inf, -0.2], upper=[np.inf, 0.2], restitution=0.3)

    def controller(t, q, qd):
        return np.array([0.0, 5.0])  # volts pushing joint 2 into its upper stop

    run = {"dt": 1e-4, "control_dt": 1e-3, "limits": limits, "sensor": rd.Sensor(resolution=1e-3)}
    traj = rd.simulate(plant, [0.0, 0.0], [0.0, 0.0], 0.4, controller=controller, **run)
    assert (traj.q[:, 1] <= 0.2).all() and traj.q[-1, 1] == 0.2
    assert traj.limit_torque[-1, 1] < 0.0  # the upper stop pushes back
    steps = traj.q_measured / 1e-3
    np.testing.assert_allclose(steps, np.rint(steps), atol=1e-9)  # multiples of the step
    assert np.abs(traj.q_measured - traj.q)[::10].max() <= 0.5e-3 + 1e-12  # at the samples


@pytest.mark.parametrize("control_dt", [None, 1e-3])
def test_a_controller_refilling_one_array_is_clipped_by_its_values(control_dt) -> None:
    """A controller may return the same array, refilled, at every call: the effort clip must
    follow its values, not its identity (the motion equals that of fresh arrays)."""
    arm = rd.arms.elbow()
    out = np.zeros(2)

    def refilled(t, q, qd):
        out[:] = -200 * (q - 0.5) - 20 * qd
        return out

    def fresh(t, q, qd):
        return -200 * (q - 0.5) - 20 * qd

    run = {"control_dt": control_dt, "limits": rd.Limits(effort=[300.0, 50.0])}
    a = rd.simulate(arm, [0, 0], [0, 0], 0.5, controller=refilled, **run)
    b = rd.simulate(arm, [0, 0], [0, 0], 0.5, controller=fresh, **run)
    assert (np.abs(b.tau_command) > [300.0, 50.0]).any()  # the clip acts
    np.testing.assert_array_equal(a.q, b.q)


def test_the_plot_of_a_run_on_a_stop_keeps_the_joints_legend(tmp_path) -> None:
    """The stop's shaded span joins the legend of the joint names, not replaces it."""
    pytest.importorskip("matplotlib")
    arm = rd.arms.cylindrical(g=G)
    limits = rd.Limits(lower=[-np.inf, 0.0, 0.1], effort=[5.0, 100.0, 100.0])

    def controller(t, q, qd):
        return np.array([10.0, -30.0, 0.0])  # theta saturated, h pressed on its stop

    traj = rd.simulate(arm, [0, 0.1, 0.5], [0, 0, 0], 0.3, controller=controller, limits=limits)
    assert (traj.limit_torque[:, 1] != 0).any() and (traj.tau != traj.tau_command).any()
    traj.plot(tmp_path / "run.svg")
    text = (tmp_path / "run.svg").read_text()
    for label in ("theta", "at a stop", "saturated (dotted: commanded)"):
        assert f"<!-- {label} -->" in text


def test_from_arm_reads_a_urdf_limit_without_lower_and_upper_as_no_stop() -> None:
    """URDF's lower and upper default to 0: such a joint has no range given, not an empty one
    (the run must not be refused for it)."""
    import re

    bare = '<limit effort="0" velocity="0"/>'
    urdf = re.sub(r"<limit[^>]*>", bare, rd.arms.elbow_urdf(), count=1)
    arm = rd.from_urdf_string(urdf)
    assert arm.joints.lower[0] == arm.joints.upper[0] == 0.0
    limits = rd.Limits.from_arm(arm)
    lower, upper, effort = limits.check(arm.n)
    assert lower[0] == -np.inf and upper[0] == np.inf and effort[0] == np.inf
    assert np.isfinite(lower[1]) and np.isfinite(upper[1])  # the other joint keeps its stops
    traj = rd.simulate(arm, [0.0, 0.0], [2.0, 0.0], 0.05, limits=limits)
    assert traj.q[-1, 0] > 0.05


@pytest.mark.parametrize("sensor", [None, rd.Sensor(resolution=1e-3, true_velocity=True)])
def test_a_batch_row_starting_on_its_stop_moving_into_it_rebounds_as_its_single_run(sensor):
    """Row 1 starts on the lower stop at 1 m/s into it: it rebounds at e v to (e v)^2 / 2 g."""
    arm = rd.arms.cylindrical(g=G)
    limits = rd.Limits.from_arm(arm, restitution=0.5)
    Q0, V0 = [[0, 0.5, 0.5], [0, 0.0, 0.5]], [[0, 0, 0], [0, -1.0, 0]]
    run = {"limits": limits, "sensor": sensor, "control_dt": 1e-3 if sensor else None}
    batch = rd.simulate_batch(arm, Q0, V0, 0.3, **run)
    assert batch.qd[1, 0, 1] == 0.5
    assert batch.q[1, :, 1].max() == pytest.approx(0.5**2 / (2 * G), rel=1e-3)
    for r in range(2):
        single = rd.simulate(arm, Q0[r], V0[r], 0.3, **run)
        np.testing.assert_allclose(batch.q[r], single.q, atol=1e-12)


def test_limits_cannot_be_changed_past_their_checks() -> None:
    """A restitution set to 3 after the checks made a bouncing slider gain energy 10^7-fold."""
    limits = rd.Limits(upper=[1.0, 2.0], effort=5.0, restitution=0.5)
    with pytest.raises(AttributeError):
        limits.restitution = 3.0
    with pytest.raises(AttributeError):
        limits.lower = np.array([5.0])
    with pytest.raises(ValueError, match="read-only"):
        limits.upper[0] = -1.0
    assert limits.restitution == 0.5 and limits.upper.tolist() == [1.0, 2.0]


def test_a_coupled_joint_resting_on_its_stop_carries_the_reaction_of_the_equations() -> None:
    """The elbow's joint 2 rests on the stop gravity presses it into while joint 1 swings: at
    every sample on the stop, inverse dynamics with qdd_2 = 0 gives lambda_2 = (M qdd + h -
    tau)_2 and 0 = (M qdd + h - tau)_1 (h = C qd + G; tau = 0)."""
    arm = rd.arms.elbow(m1=1.2, m2=0.8, g=G)
    q0 = np.array([0.3, 0.0])
    falls = float(arm.forward_dynamics(q0, [0.0, 0.0], [0.0, 0.0])[1])  # qdd_2 of the free arm
    side = np.sign(falls)
    limits = rd.Limits(lower=[-np.inf, 0.0]) if side < 0 else rd.Limits(upper=[np.inf, 0.0])
    traj = rd.simulate(arm, q0, [0.0, 0.0], 0.5, limits=limits)
    on = np.flatnonzero(traj.limit_torque[:, 1] != 0.0)
    assert len(on) > 400 and (traj.q[on, 1] == 0.0).all() and (traj.qdd[on, 1] == 0.0).all()
    for k in on[::50]:
        q, qd, qdd = traj.q[k], traj.qd[k], traj.qdd[k]
        residual = arm.inverse_dynamics(q, qd, qdd) - traj.tau[k]
        assert residual[0] == pytest.approx(0.0, abs=1e-9)
        assert traj.limit_torque[k, 1] == pytest.approx(residual[1], rel=1e-9)
        assert side * traj.limit_torque[k, 1] < 0.0  # the stop pushes against gravity


def test_a_controller_refilling_one_array_is_recorded_sample_by_sample():
    arm = rd.arms.elbow()
    out = np.zeros(2)

    def refill(t, q, qd):
        out[:] = -200 * (q - 0.5) - 20 * qd
        return out

    for kwargs in ({}, {"control_dt": 1e-3}, {"method": "RK45"}):
        traj = rd.simulate(arm, [0, 0], [0, 0], 0.1, controller=refill, **kwargs)
        np.testing.assert_allclose(traj.tau[0], [100.0, 100.0])
        assert not np.allclose(traj.tau[0], traj.tau[-1])


def test_a_sensor_reads_sample_0_after_an_impact_at_the_start():
    cyl = rd.arms.cylindrical()
    seen = []

    def law(t, q, qd):
        seen.append((t, qd[1]))
        return np.zeros(3)

    limits = rd.Limits.from_arm(cyl, restitution=0.5)
    traj = rd.simulate(
        cyl,
        [0, 0, 0.5],
        [0, -1.0, 0],
        0.005,
        controller=law,
        control_dt=1e-3,
        limits=limits,
        sensor=rd.Sensor(true_velocity=True),
    )
    assert traj.qd[0, 1] == pytest.approx(0.5)  # -e times the speed into the stop
    at_start = [v for t, v in seen if t == 0.0]
    assert at_start[-1] == pytest.approx(0.5)  # the sample the controller acts on: after it
