"""Actuators (book section 2.6): DC motors with their electrics and hydraulic cylinders, coupled
to the arm. Every expected number is derived here from the model's parameters."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_state
from scipy.linalg import expm

import robodyn as rd
from robodyn.actuators import DCMotor, Hydraulic

I_LINK, B_JOINT = 0.02, 0.01  # the turntable's inertia [kg m^2] and joint damping [N m s]


def _turntable() -> rd.Manipulator:
    """One link turning about the vertical axis (no gravity torque), inertia I_LINK."""
    return rd.from_urdf_string(
        '<robot name="turntable"><link name="base"/><link name="disk"><inertial><mass value="1"/>'
        f'<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="{I_LINK}"/></inertial></link>'
        '<joint name="theta" type="continuous"><parent link="base"/><child link="disk"/>'
        f'<axis xyz="0 0 1"/><dynamics damping="{B_JOINT}"/></joint></robot>'
    )


MOTOR = dict(Km=0.05, Kb=0.05, R=2.0, Jm=2e-5, Bm=1e-5, gear=10.0)


def test_a_motor_without_inductance_is_a_first_order_system_with_the_mechanical_time_constant():
    motor = DCMotor(**MOTOR)
    plant = rd.actuated(_turntable(), [motor])
    v, g = 6.0, MOTOR["gear"]
    J = I_LINK + g**2 * MOTOR["Jm"]
    B = B_JOINT + g**2 * MOTOR["Bm"] + g**2 * MOTOR["Km"] * MOTOR["Kb"] / MOTOR["R"]
    speed = (
        g
        * MOTOR["Km"]
        * v
        / (MOTOR["R"] * (B_JOINT + g**2 * MOTOR["Bm"]) + g**2 * MOTOR["Km"] * MOTOR["Kb"])
    )
    assert speed == pytest.approx(g * MOTOR["Km"] / MOTOR["R"] * v / B)
    traj = rd.simulate(
        plant, [0.0], [0.0], 5 * J / B, dt=1e-4, controller=lambda t, q, qd: np.array([v])
    )
    np.testing.assert_allclose(
        traj.qd[:, 0], speed * (1 - np.exp(-traj.t * B / J)), atol=1e-9 * speed
    )
    names, currents = plant.motor_currents(traj.qd, traj.actuator_state, traj.u)
    assert names == ["theta.i"]
    assert currents[-1, 0] == pytest.approx((v - MOTOR["Kb"] * g * traj.qd[-1, 0]) / MOTOR["R"])


@pytest.mark.slow
def test_a_motor_with_inductance_follows_the_analytic_second_order_response():
    motor = DCMotor(**MOTOR, L=0.02)
    plant = rd.actuated(_turntable(), [motor])
    v, g, Km, Kb, R, L = 6.0, MOTOR["gear"], MOTOR["Km"], MOTOR["Kb"], MOTOR["R"], 0.02
    J = I_LINK + g**2 * MOTOR["Jm"]
    B = B_JOINT + g**2 * MOTOR["Bm"]
    # x = [speed, current]: J w' = g Km i - B w, L i' = v - R i - Kb g w
    A = np.array([[-B / J, g * Km / J], [-Kb * g / L, -R / L]])
    b = np.array([0.0, v / L])
    traj = rd.simulate(plant, [0.0], [0.0], 0.5, dt=1e-4, controller=lambda t, q, qd: np.array([v]))
    expected = np.array([np.linalg.solve(A, (expm(A * t) - np.eye(2)) @ b) for t in traj.t])
    np.testing.assert_allclose(traj.qd[:, 0], expected[:, 0], atol=1e-9)
    np.testing.assert_allclose(traj.actuator_state[:, 0], expected[:, 1], atol=1e-8)
    speed = g * Km * v / (R * B + g**2 * Km * Kb)
    final = np.linalg.solve(A, -b)
    assert final[0] == pytest.approx(speed) and final[1] == pytest.approx((v - Kb * g * speed) / R)


@pytest.mark.slow
def test_energy_into_the_motors_is_the_energy_stored_plus_the_energy_lost():
    """The elbow on two motors with inductance and friction, driven by smooth voltages: the
    supply's energy (sum of v i dt) is the change of the stored energy (arm, rotors,
    inductors) plus the losses (R i^2, rotor and joint friction)."""
    arm = rd.arms.elbow(damping=[0.05, 0.02])
    plant = rd.actuated(arm, [DCMotor(**MOTOR, L=0.01), DCMotor(**MOTOR, L=0.005)])

    def voltages(t, q, qd):
        return np.array([8.0 * np.sin(3 * t) + 2.0, 5.0 * np.cos(2 * t)])

    traj = rd.simulate(plant, [0.2, 0.4], [0.0, 0.0], 1.0, dt=2e-5, controller=voltages)
    X = np.hstack([traj.q, traj.qd, traj.actuator_state])
    power = np.array([plant.power(x, u) for x, u in zip(X, traj.u)])
    delivered = np.trapezoid(power[:, 0], traj.t)
    lost = np.trapezoid(power[:, 1], traj.t)
    stored = plant.energy(X[-1]) - plant.energy(X[0])
    np.testing.assert_allclose(traj.energy[[0, -1]], [plant.energy(X[0]), plant.energy(X[-1])])
    assert abs(delivered - stored - lost) < 1e-6 * (abs(delivered) + abs(lost))


def _lift(mass: float) -> rd.Manipulator:
    return rd.from_urdf_string(
        f'<robot name="lift"><link name="base"/><link name="load"><inertial><mass value="{mass}"/>'
        '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>'
        '<joint name="h" type="prismatic"><parent link="base"/><child link="load"/>'
        '<axis xyz="0 0 1"/><limit lower="0" upper="1" effort="1e5" velocity="1"/></joint></robot>'
    )


CYLINDER = dict(area=1e-3, volume=2e-4, bulk_modulus=1.4e9, flow_gain=2e-4)


def test_a_cylinder_lifting_a_mass_oscillates_at_the_oil_springs_frequency():
    mass = 50.0
    cylinder = Hydraulic(**CYLINDER)
    plant = rd.actuated(_lift(mass), [cylinder])
    A, _ = plant.linearize([0.5])
    frequency = np.sqrt(
        4 * CYLINDER["bulk_modulus"] * CYLINDER["area"] ** 2 / (CYLINDER["volume"] * mass)
    )
    assert np.abs(np.linalg.eigvals(A).imag).max() == pytest.approx(frequency, rel=1e-9)
    assert cylinder.natural_frequency(mass) == pytest.approx(frequency)
    z, u = plant.holding([0.5])
    assert z[0] == pytest.approx(mass * 9.81 / CYLINDER["area"])
    traj = rd.simulate(
        plant, [0.5], [0.0], 0.1, dt=1e-5, controller=lambda t, q, qd: u, actuator_state0=z
    )
    np.testing.assert_allclose(traj.q[:, 0], 0.5, atol=1e-12)  # held at rest


@pytest.mark.slow
def test_a_constant_valve_opening_gives_the_steady_velocity_flow_over_area():
    mass, leakage, opening = 50.0, 2e-12, 0.05
    plant = rd.actuated(_lift(mass), [Hydraulic(**CYLINDER, leakage=leakage)])
    z, _ = plant.holding([0.2])
    traj = rd.simulate(
        plant,
        [0.2],
        [0.0],
        1.0,
        dt=1e-5,
        controller=lambda t, q, qd: np.array([opening]),
        actuator_state0=z,
    )
    pressure = mass * 9.81 / CYLINDER["area"]  # at constant velocity the oil carries the load
    velocity = (CYLINDER["flow_gain"] * opening - leakage * pressure) / CYLINDER["area"]
    assert traj.qd[-1, 0] == pytest.approx(velocity, rel=1e-6)
    assert traj.actuator_state[-1, 0] == pytest.approx(pressure, rel=1e-6)


def test_a_rotary_hydraulic_actuator_holds_the_polar_arm():
    polar = rd.arms.polar()
    plant = rd.actuated(
        polar,
        [
            Hydraulic(area=1e-5, volume=1e-4, bulk_modulus=1.4e9, flow_gain=1e-4, leakage=1e-13),
            None,
        ],
    )
    q = np.array([0.4, 1.2])
    z, u = plant.holding(q)
    assert z[0] * 1e-5 == pytest.approx(polar.G(q)[0]) and u[1] == pytest.approx(polar.G(q)[1])
    traj = rd.simulate(
        plant, q, [0.0, 0.0], 0.2, dt=1e-4, controller=lambda t, q_, qd: u, actuator_state0=z
    )
    np.testing.assert_allclose(traj.q, np.tile(q, (len(traj.t), 1)), atol=1e-10)
    assert plant.input_names == ["theta.u", "r.tau"] and plant.actuator_state_names == ["theta.p"]


def test_the_plant_without_inductance_keeps_the_lagrange_euler_form_and_its_properties(rng):
    arm = rd.arms.elbow()
    plant = rd.actuated(arm, [DCMotor(**MOTOR), DCMotor(**MOTOR)])
    B = plant.input_matrix
    np.testing.assert_allclose(np.diag(B), MOTOR["gear"] * MOTOR["Km"] / MOTOR["R"])
    for _ in range(5):
        q, qd, v = random_state(arm, rng)
        qdd = plant.dynamics(np.concatenate([q, qd]), v)[2:]
        lhs = plant.M(q) @ qdd + plant.V(q, qd) + plant.F(qd) + plant.G(q)
        np.testing.assert_allclose(lhs, B @ v, atol=1e-10)
        np.testing.assert_allclose(
            plant.M(q) - arm.M(q), np.diag([MOTOR["gear"] ** 2 * MOTOR["Jm"]] * 2), atol=1e-14
        )
    report = rd.check_properties(plant, samples=200)
    assert report.ok, str(report)


def test_the_plants_linearization_agrees_with_finite_differences(rng):
    arm = rd.arms.elbow(damping=[0.1, 0.1])
    plant = rd.actuated(arm, [DCMotor(**MOTOR, L=0.01), None])
    q, qd, _ = random_state(arm, rng)
    z, u = np.array([1.5]), np.array([3.0, 2.0])
    A, B = plant.linearize(q, qd, u, z0=z)
    x = np.concatenate([q, qd, z])
    h = 1e-6
    A_fd = np.column_stack(
        [
            (plant.dynamics(x + h * e, u) - plant.dynamics(x - h * e, u)) / (2 * h)
            for e in np.eye(len(x))
        ]
    )
    B_fd = np.column_stack(
        [(plant.dynamics(x, u + h * e) - plant.dynamics(x, u - h * e)) / (2 * h) for e in np.eye(2)]
    )
    np.testing.assert_allclose(A, A_fd, atol=1e-5 * (1 + np.abs(A_fd).max()))
    np.testing.assert_allclose(B, B_fd, atol=1e-5 * (1 + np.abs(B_fd).max()))


def test_computed_torque_in_volts_tracks_as_well_as_on_the_bare_arm():
    arm = rd.arms.elbow()
    reference = rd.trajectory.quintic([0.0, 0.0], [1.0, -0.75], 1.5)
    bare = rd.simulate(
        arm, [0, 0], [0, 0], 2.0, controller=rd.control.ComputedTorque(arm, reference, 100, 20)
    )
    plant = rd.actuated(arm, [DCMotor(**MOTOR), DCMotor(**MOTOR)])
    law = rd.control.Voltage(plant, rd.control.ComputedTorque(plant, reference, 100, 20))
    driven = rd.simulate(plant, [0, 0], [0, 0], 2.0, controller=law)
    np.testing.assert_allclose(driven.q, bare.q, atol=1e-10)


@pytest.mark.slow
def test_a_current_loop_tracks_with_motor_inductance():
    arm = rd.arms.elbow()
    reference = rd.trajectory.quintic([0.0, 0.0], [1.0, -0.75], 1.5)
    plant = rd.actuated(arm, [DCMotor(**MOTOR, L=2e-3), DCMotor(**MOTOR, L=2e-3)])
    law = rd.control.CurrentLoop(
        plant, rd.control.ComputedTorque(plant, reference, 100, 20), gain=20.0
    )
    traj = rd.simulate(
        plant,
        [0, 0],
        [0, 0],
        2.0,
        dt=1e-4,
        controller=law,
        actuator_state0=plant.holding([0, 0])[0],
    )
    error = max(np.abs(q - reference(t)[0]).max() for t, q in zip(traj.t, traj.q))
    assert error < 1e-4


def test_stiff_electrics_diverge_clearly_under_rk4_and_work_with_radau():
    plant = rd.actuated(_turntable(), [DCMotor(**MOTOR, L=2e-4)])  # L / R = 0.1 ms
    drive = lambda t, q, qd: np.array([6.0])  # noqa: E731
    with pytest.raises(
        rd.SimulationError, match=r"stiff electrics need dt well below L / R \(0.0001 s"
    ):
        rd.simulate(plant, [0.0], [0.0], 0.2, dt=1e-3, controller=drive)
    stiff = rd.simulate(
        plant, [0.0], [0.0], 0.2, dt=1e-3, controller=drive, method="Radau", rtol=1e-10, atol=1e-10
    )
    fine = rd.simulate(plant, [0.0], [0.0], 0.2, dt=2e-5, controller=drive)
    np.testing.assert_allclose(stiff.qd[-1], fine.qd[-1], rtol=1e-6)


def test_a_plant_trajectory_keeps_inputs_and_actuator_states_in_its_file(tmp_path):
    plant = rd.actuated(rd.arms.elbow(), [DCMotor(**MOTOR, L=0.01), None])
    traj = rd.simulate(
        plant, [0.1, 0.2], [0, 0], 0.05, dt=1e-4, controller=lambda t, q, qd: np.array([2.0, 1.0])
    )
    back = rd.Trajectory.load(traj.save(tmp_path / "run.npz"))
    np.testing.assert_array_equal(back.u, traj.u)
    np.testing.assert_array_equal(back.actuator_state, traj.actuator_state)
    assert back.actuator_state_names == ["theta1.i"]
    header = traj.to_csv(tmp_path / "run.csv").read_text().splitlines()[0]
    assert header.endswith("u_theta1,u_theta2,theta1.i")


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: DCMotor(Km=-1, Kb=0.1, R=1), "Km must be a finite number > 0"),
        (lambda: DCMotor(Km=0.1, Kb=0.1, R=float("nan")), "R must be"),
        (lambda: DCMotor(Km=0.1, Kb=0.1, R=1, gear=0), "gear must be a non-zero ratio"),
        (lambda: DCMotor(Km=0.1, Kb=0.1, R=1, L=-1e-3), "L must be"),
        (lambda: DCMotor(Km=0.1, Kb=0.1, R=1, voltage_limit=0), "voltage_limit must be"),
        (lambda: Hydraulic(area=0, volume=1e-4, bulk_modulus=1e9, flow_gain=1e-4), "area must be"),
        (
            lambda: Hydraulic(area=1e-3, volume=1e-4, bulk_modulus="x", flow_gain=1e-4),
            "bulk_modulus must be",
        ),
        (lambda: rd.actuated(rd.arms.elbow(), [None]), "actuators must be a list of 2 entries"),
        (
            lambda: rd.actuated(rd.arms.elbow(), [None, "motor"]),
            "theta2 must be an rd.actuators.Actuator",
        ),
        (lambda: rd.actuated("elbow", [None, None]), "actuated needs an arm"),
        (
            lambda: (
                rd.actuated(rd.arms.elbow(), [None, None]).input_matrix[0, 0]
                + rd.actuated(
                    rd.arms.elbow(), [DCMotor(Km=0.1, Kb=0.1, R=1, L=1e-3), None]
                ).input_matrix
            ),
            "has actuator states at theta1",
        ),
    ],
)
def test_bad_actuators_are_clear_robodyn_errors(make, match):
    with pytest.raises(rd.RobodynError, match=match):
        make()


def test_current_limits_and_voltage_limits_saturate():
    motor = DCMotor(**MOTOR, voltage_limit=5.0, current_limit=1.0)
    assert motor.voltage(12.0) == 5.0 and motor.voltage(-12.0) == -5.0
    assert motor.current(0.0, np.zeros(0), 12.0) == 1.0  # (5 - 0) / 2 = 2.5 A, limited to 1
    inductive = DCMotor(**MOTOR, L=1e-3, current_limit=1.0)
    assert inductive.derivative(0.0, np.array([1.0]), 10.0).tolist() == [0.0]
    assert inductive.derivative(0.0, np.array([1.0]), -10.0)[0] < 0


@pytest.mark.slow
def test_a_motor_spec_file_drives_the_cli(tmp_path, capsys):
    from robodyn.cli import main

    spec = tmp_path / "motors.toml"
    spec.write_text(
        "[default]\nKm = 0.05\nKb = 0.05\nR = 1.0\nJm = 1e-4\nBm = 1e-5\ngear = 50\n\n"
        "[theta2]\nKm = 0.05\nKb = 0.05\nR = 1.0\nL = 0.001\ngear = 50\n"
    )
    code = main(
        [
            "simulate",
            "elbow",
            "--motors",
            str(spec),
            "--dt",
            "1e-4",
            "--plot",
            str(tmp_path / "run.png"),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0 and "in volts" in out and "peak theta1.i" in out and "peak theta2.i" in out
    assert (tmp_path / "run.png").stat().st_size > 10_000
    spec.write_text("[elbow]\nKm = 1\n")
    assert main(["simulate", "elbow", "--motors", str(spec)]) == 2
    assert "tables for elbow, which are not joints" in capsys.readouterr().err
