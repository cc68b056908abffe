"""rd.Limits in rd.simulate: joint stops that behave like stops, torque limits; the physics of
a falling slider, a bouncing one, a coupled impact and a departure as the oracle."""

import numpy as np
import pytest

import robodyn as rd
from robodyn.errors import InputError

G = 9.81
METHODS = ["rk4", "DOP853"]


def fall(height: float, restitution: float, method: str = "rk4", duration: float = 1.0):
    """The cylindrical arm's vertical joint h dropped from ``height`` onto its stop at 0."""
    arm = rd.arms.cylindrical(m1=1.3, m2=0.7, g=G)
    limits = rd.Limits.from_arm(arm, restitution=restitution)
    q0 = [0.0, height, 0.5]
    return arm, rd.simulate(arm, q0, [0, 0, 0], duration, limits=limits, method=method)


def carried_mass(arm: rd.Manipulator) -> float:
    """The mass the vertical joint lifts, from the arm's gravity torque (G_h = m g)."""
    return float(arm.G([0.0, 0.5, 0.5])[1] / G)


@pytest.mark.parametrize("method", METHODS)
def test_a_falling_slider_hits_at_the_free_fall_time_and_rests_with_its_weight(method) -> None:
    h = 0.5
    arm, traj = fall(h, 0.0, method)
    m = carried_mass(arm)
    T = np.sqrt(2 * h / G)
    free = traj.t < T
    # free fall until the impact (RK4 is exact on a parabola) ...
    np.testing.assert_allclose(traj.q[free, 1], h - 0.5 * G * traj.t[free] ** 2, atol=1e-9)
    # ... then at the stop: exactly on it, at rest, the stop carrying the weight
    on = traj.t > T
    assert (traj.q[on, 1] == 0.0).all() and (traj.qd[on, 1] == 0.0).all()
    np.testing.assert_allclose(traj.limit_torque[on, 1], m * G, rtol=1e-12)
    assert (traj.limit_torque[free] == 0.0).all()
    # the impact took the kinetic energy 1/2 m v^2 = m g h, v = sqrt(2 g h)
    drop = traj.energy[free][-1] - traj.energy[on][0]
    assert drop == pytest.approx(0.5 * m * (2 * G * h), rel=1e-9)
    # the other joints never moved
    np.testing.assert_array_equal(traj.q[:, [0, 2]], np.tile([0.0, 0.5], (len(traj), 1)))


@pytest.mark.parametrize("method", METHODS)
def test_restitution_half_rebounds_to_a_quarter_of_the_drop(method) -> None:
    h, e = 0.5, 0.5
    arm, traj = fall(h, e, method, duration=0.9)
    T = np.sqrt(2 * h / G)
    v = np.sqrt(2 * G * h)
    after = (traj.t > T) & (traj.t < T + 2 * e * v / G)  # the first rebound's flight
    assert traj.q[after, 1].max() == pytest.approx(e**2 * h, rel=1e-6)
    # energy after / before the impact: e^2 (all the kinetic energy is along the stop)
    before = traj.energy[traj.t < T][-1]
    assert traj.energy[after][0] == pytest.approx(e**2 * before, rel=1e-9)
    # the second impact at T + 2 e v / g (the rebound's flight time)
    second = T + 2 * e * v / G
    k = np.searchsorted(traj.t, second)
    assert traj.q[k - 2, 1] > 0.0 and traj.qd[k + 1, 1] >= 0.0


def test_a_bouncing_slider_comes_to_rest_in_finitely_many_impacts() -> None:
    arm, traj = fall(0.3, 0.8, duration=6.0)
    late = traj.t > 5.5
    assert (traj.q[late, 1] == 0.0).all()
    np.testing.assert_allclose(traj.limit_torque[late, 1], carried_mass(arm) * G, rtol=1e-12)


@pytest.mark.parametrize("e", [0.0, 0.3, 1.0])
def test_a_coupled_impact_is_an_impulse_through_the_inertia_matrix(e) -> None:
    arm = rd.arms.elbow(m1=1.2, m2=0.8, g=G)
    upper = 1.0
    limits = rd.Limits(upper=[np.inf, upper], restitution=e)
    q0, qd0 = np.array([0.3, upper]), np.array([0.7, 2.0])  # moving into the elbow's stop
    traj = rd.simulate(arm, q0, qd0, 0.01, limits=limits)
    M = arm.M(q0)
    after = traj.qd[0]
    # the stop acts on joint 2 only: joint 1's generalized momentum (M qd)_1 is unchanged ...
    assert (M @ after)[0] == pytest.approx((M @ qd0)[0], rel=1e-12)
    # ... and joint 2 leaves with -e times its speed (0: it rests there)
    assert after[1] == pytest.approx(-e * qd0[1], abs=1e-12)
    # the kinetic energy lost: (1 - e^2) of the part along the stop, 1/2 v_2^2 / Minv_22
    lost = 0.5 * qd0 @ M @ qd0 - 0.5 * after @ M @ after
    along = 0.5 * qd0[1] ** 2 / np.linalg.inv(M)[1, 1]
    assert lost == pytest.approx((1 - e**2) * along, rel=1e-12, abs=1e-14)
    assert along < 0.5 * qd0 @ M @ qd0  # coupled: not all of it


def test_an_arm_resting_on_a_stop_leaves_it_when_the_torque_reverses() -> None:
    arm = rd.arms.cylindrical(m1=1.0, m2=1.0, g=G)
    m = carried_mass(arm)
    lift, t_lift = 5.0, 0.2  # N beyond the weight, from t_lift on

    def controller(t, q, qd):
        return np.array([0.0, m * G + lift if t >= t_lift else 0.5 * m * G, 0.0])

    limits = rd.Limits.from_arm(arm)
    traj = rd.simulate(
        arm, [0.0, 0.0, 0.5], [0, 0, 0], 0.5, controller=controller, control_dt=1e-3, limits=limits
    )
    resting = traj.t < t_lift
    assert (traj.q[resting, 1] == 0.0).all()
    # the stop carries what the torque does not: m g - tau
    np.testing.assert_allclose(traj.limit_torque[resting, 1], 0.5 * m * G, rtol=1e-12)
    gone = traj.t > t_lift + 2e-3
    assert (traj.limit_torque[gone] == 0.0).all()
    # off the stop it rises as lift / m: q = lift / (2 m) (t - t_lift)^2
    expected = 0.5 * lift / m * (traj.t[gone] - t_lift) ** 2
    np.testing.assert_allclose(traj.q[gone, 1], expected, rtol=1e-9, atol=1e-12)


def test_saturated_torques_never_exceed_the_effort() -> None:
    arm = rd.load("ur5")
    limits = rd.Limits.from_arm(arm)
    goal = np.array([1.0, -1.0, 1.2, 0.5, 0.5, 0.5])
    law = rd.control.PD(4000.0, 400.0, goal)  # far beyond what the motors give
    traj = rd.simulate(arm, np.zeros(6), np.zeros(6), 0.3, controller=law, limits=limits)
    effort = arm.model.effortLimit
    assert (np.abs(traj.tau) <= effort).all()
    assert (np.abs(traj.tau_command) > effort).any()
    np.testing.assert_array_equal(traj.tau, np.clip(traj.tau_command, -effort, effort))
    # the run is the arm under the clipped torques: qdd = FD(q, qd, tau)
    for k in (0, 50, 299):
        np.testing.assert_allclose(
            traj.qdd[k], arm.forward_dynamics(traj.q[k], traj.qd[k], traj.tau[k])
        )


def test_limits_that_never_act_change_nothing() -> None:
    arm = rd.load("elbow")
    reference = rd.trajectory.quintic([0, 0], [1.0, -0.75], 0.75)
    law = rd.control.ComputedTorque(arm, reference, 100.0, 20.0)
    ideal = rd.simulate(arm, [0, 0], [0, 0], 1.0, controller=law)
    limited = rd.simulate(arm, [0, 0], [0, 0], 1.0, controller=law, limits=rd.Limits.from_arm(arm))
    np.testing.assert_array_equal(limited.q, ideal.q)
    np.testing.assert_array_equal(limited.tau, ideal.tau)
    np.testing.assert_array_equal(limited.tau_command, ideal.tau)
    assert not limited.limit_torque.any()


def test_the_records_go_to_files() -> None:
    arm, traj = fall(0.2, 0.0, duration=0.3)
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as folder:
        loaded = rd.Trajectory.load(traj.save(Path(folder) / "fall.npz"))
        np.testing.assert_array_equal(loaded.limit_torque, traj.limit_torque)
        header = (Path(folder) / "fall.csv").write_text("") or None
        traj.to_csv(Path(folder) / "fall.csv")
        header = (Path(folder) / "fall.csv").read_text().splitlines()[0].split(",")
    assert "limit_torque_h" in header
    assert "tau_command_h" not in header  # nothing was clipped: no columns that say nothing


def test_from_arm_reads_the_urdf_limits() -> None:
    arm = rd.load("ur5")
    limits = rd.Limits.from_arm(arm)
    np.testing.assert_array_equal(limits.lower, arm.joints.lower)
    np.testing.assert_array_equal(limits.upper, arm.joints.upper)
    np.testing.assert_array_equal(limits.effort, arm.model.effortLimit)
    motor = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, L=0.0, Jm=1e-4, Bm=1e-5, gear=50)
    plant = rd.actuated(rd.load("elbow"), [motor, motor])
    assert not rd.Limits.from_arm(plant).has_effort  # a plant's motors limit themselves


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"lower": "low"}, "lower"),
        ({"upper": [1.0, np.nan]}, "upper"),
        ({"effort": 0.0}, "effort"),
        ({"effort": -1.0}, "effort"),
        ({"restitution": 1.5}, "restitution"),
        ({"restitution": True}, "restitution"),
        ({"lower": np.inf}, "lower"),
        ({"upper": [[1.0]]}, "upper"),
    ],
)
def test_bad_limits_say_what_is_valid(kwargs, match) -> None:
    with pytest.raises(InputError, match=match):
        rd.Limits(**kwargs)


def test_limits_that_do_not_fit_the_run_are_refused() -> None:
    arm = rd.load("elbow")
    with pytest.raises(InputError, match="2 joints"):
        rd.simulate(arm, [0, 0], [0, 0], 0.1, limits=rd.Limits(upper=[1.0, 1.0, 1.0]))
    with pytest.raises(InputError, match="lower = 1 >= upper = 0"):
        rd.simulate(arm, [0, 0], [0, 0], 0.1, limits=rd.Limits(lower=1.0, upper=0.0))
    with pytest.raises(InputError, match="beyond its stop"):
        rd.simulate(arm, [0, 2.0], [0, 0], 0.1, limits=rd.Limits(upper=1.0))
    with pytest.raises(InputError, match="rd.Limits"):
        rd.simulate(arm, [0, 0], [0, 0], 0.1, limits={"upper": 1.0})
    motor = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, L=0.0, Jm=1e-4, Bm=1e-5, gear=50)
    plant = rd.actuated(arm, [motor, motor])
    with pytest.raises(InputError, match="bare arms"):
        rd.simulate(plant, [0, 0], [0, 0], 0.1, limits=rd.Limits(effort=10.0))


def test_a_plant_stops_at_its_limits_too() -> None:
    motor = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, L=0.0, Jm=1e-4, Bm=1e-5, gear=20)
    plant = rd.actuated(rd.arms.cylindrical(g=G), [None, motor, None])
    limits = rd.Limits.from_arm(plant)
    traj = rd.simulate(plant, [0.0, 0.3, 0.5], [0, 0, 0], 1.5, limits=limits)
    assert traj.q[:, 1].min() == 0.0  # it reached the stop and did not pass it
    assert (traj.q[:, 1] >= 0.0).all()
    assert traj.limit_torque[-1, 1] > 0.0
