"""The actuator protocol (rd.actuators.Actuator): actuators users write work in rd.actuated,
simulate, linearize, the energies and the plots, checked against their closed forms; and the
faults of the actuator surface (bad parameters, bad user actuators, bad samples)."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
from scipy.linalg import expm

import robodyn as rd
from robodyn.actuators import Actuator, DCMotor, Hydraulic, Inversion

I_LINK, B_JOINT = 0.02, 0.01  # the turntable's inertia [kg m^2] and joint damping [N m s]


def _turntable(damping: float = B_JOINT) -> rd.Manipulator:
    """One link turning about the vertical axis (no gravity torque), inertia I_LINK."""
    return rd.from_urdf_string(
        '<robot name="turntable"><link name="base"/><link name="disk"><inertial><mass value="1"/>'
        f'<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="{I_LINK}"/></inertial></link>'
        '<joint name="theta" type="continuous"><parent link="base"/><child link="disk"/>'
        f'<axis xyz="0 0 1"/><dynamics damping="{damping}"/></joint></robot>'
    )


class TorqueLag(Actuator):
    """A torque source with a first-order lag: T tau' = u - tau, the joint receives tau."""

    state_names = ("tau",)
    input_name = "tau_cmd"

    def __init__(self, T: float) -> None:
        self.T = T

    @property
    def is_linear(self) -> bool:
        return True

    def torque(self, qd, z, u):
        return float(z[0])

    def derivative(self, qd, z, u):
        return np.array([(u - z[0]) / self.T])

    def stored_energy(self, z):
        return 0.0

    def inversion(self):
        return Inversion(per_torque=1.0)


class SeriesElastic(Actuator):
    """A motor of inertia Jm driving the joint through a spring: states the deflection
    delta = phi_m - q and the motor speed w; Jm w' = u - s(delta), delta' = w - qd, the joint
    receives s(delta) = k delta + k3 delta^3 (a hardening spring: nonlinear stored energy)."""

    state_names = ("delta", "w")
    input_name = "tau_m"

    def __init__(self, k: float, Jm: float, k3: float = 0.0) -> None:
        self.k, self.Jm, self.k3 = k, Jm, k3

    def spring(self, delta):
        return self.k * delta + self.k3 * delta**3

    def torque(self, qd, z, u):
        return float(self.spring(z[0]))

    def derivative(self, qd, z, u):
        return np.array([z[1] - qd, (u - self.spring(z[0])) / self.Jm])

    def stored_energy(self, z):
        delta, w = z
        return 0.5 * self.k * delta**2 + 0.25 * self.k3 * delta**4 + 0.5 * self.Jm * w**2


@pytest.mark.slow
def test_a_torque_source_with_a_lag_follows_its_closed_form_response_in_simulate():
    T, u = 0.05, 0.3
    plant = rd.actuated(_turntable(), [TorqueLag(T)])
    assert plant.input_names == ["theta.tau_cmd"] and plant.actuator_state_names == ["theta.tau"]
    assert plant.linear_actuators() is not None  # it declared itself linear
    # x = [w, tau]: I w' = tau - B w, T tau' = u - tau
    A = np.array([[-B_JOINT / I_LINK, 1 / I_LINK], [0.0, -1 / T]])
    b = np.array([0.0, u / T])
    traj = rd.simulate(plant, [0.0], [0.0], 0.5, dt=1e-4, controller=lambda t, q, qd: [u])
    expected = np.array([np.linalg.solve(A, (expm(A * t) - np.eye(2)) @ b) for t in traj.t])
    np.testing.assert_allclose(traj.qd[:, 0], expected[:, 0], atol=1e-9)
    np.testing.assert_allclose(traj.actuator_state[:, 0], expected[:, 1], atol=1e-9)
    np.testing.assert_allclose(traj.tau[:, 0], traj.actuator_state[:, 0])


def test_a_series_elastic_drive_oscillates_at_its_two_mass_frequencies_in_linearize():
    k, Jm = 4.0, 0.01
    plant = rd.actuated(_turntable(damping=0.0), [SeriesElastic(k, Jm)])
    A, B = plant.linearize([0.0])
    # two inertias I_LINK and Jm on a spring k: one rigid mode (0) and sqrt(k (1/I + 1/Jm))
    frequency = math.sqrt(k * (1 / I_LINK + 1 / Jm))
    assert np.abs(np.linalg.eigvals(A).imag).max() == pytest.approx(frequency, rel=1e-8)
    x, u, h = np.array([0.1, 0.2, 0.03, -0.4]), np.array([0.5]), 1e-6
    B_fd = (plant.dynamics(x, u + h) - plant.dynamics(x, u - h)) / (2 * h)
    np.testing.assert_allclose(B[:, 0], B_fd, atol=1e-6)
    np.testing.assert_allclose(B[:, 0], [0, 0, 0, 1 / Jm], atol=1e-9)


@pytest.mark.slow
def test_a_nonlinear_stored_energy_is_conserved_in_free_motion_and_balances_power():
    """Without damping the spring's quartic energy plus T is conserved; driven, d energy/dt
    equals the motor's power u w (the physical power, independent of the default input_power
    the base derives from the energy)."""
    drive = SeriesElastic(k=4.0, Jm=0.01, k3=300.0)
    assert not drive.is_linear
    plant = rd.actuated(_turntable(damping=0.0), [drive])
    assert plant.energy_weights is None and plant.linear_actuators() is None
    free = rd.simulate(plant, [0.0], [0.0], 1.0, dt=1e-4, actuator_state0=[0.2, 0.0])
    energy0 = 0.5 * 4.0 * 0.2**2 + 0.25 * 300.0 * 0.2**4
    np.testing.assert_allclose(free.energy, energy0, rtol=1e-7)
    X = np.hstack([free.q, free.qd, free.actuator_state])
    assert plant.energy(X[-1]) == pytest.approx(free.energy[-1])

    def torque(t, q, qd):
        return np.array([0.3 * np.sin(5 * t)])

    traj = rd.simulate(plant, [0.0], [0.0], 1.0, dt=1e-4, controller=torque)
    X = np.hstack([traj.q, traj.qd, traj.actuator_state])
    motor_power = traj.u[:, 0] * traj.actuator_state[:, 1]
    work = np.trapezoid(motor_power, traj.t)
    assert traj.energy[-1] - traj.energy[0] == pytest.approx(work, rel=1e-6)
    delivered = np.array([plant.power(x, u)[0] for x, u in zip(X, traj.u)])
    np.testing.assert_allclose(delivered, motor_power, atol=1e-6 * np.abs(motor_power).max())


def test_user_actuators_hold_the_elbow_at_rest_from_the_default_holding():
    arm = rd.arms.elbow()
    plant = rd.actuated(arm, [TorqueLag(0.02), SeriesElastic(k=40.0, Jm=0.01, k3=50.0)])
    q = np.array([0.3, 0.5])
    z, u = plant.holding(q)
    G = arm.G(q)
    np.testing.assert_allclose(u, G, atol=1e-10)  # both pass their input through at rest
    delta = z[1]
    assert 40.0 * delta + 50.0 * delta**3 == pytest.approx(G[1], rel=1e-10)
    traj = rd.simulate(
        plant, q, [0, 0], 0.3, dt=1e-4, controller=lambda t, q_, qd: u, actuator_state0=z
    )
    np.testing.assert_allclose(traj.q[-1], q, atol=1e-9)


@pytest.mark.slow
def test_user_actuators_show_in_the_plot_and_have_no_motor_currents(tmp_path):
    plant = rd.actuated(rd.arms.elbow(), [TorqueLag(0.02), DCMotor(Km=0.05, Kb=0.05, R=2.0)])
    traj = rd.simulate(plant, [0.1, 0.2], [0, 0], 0.05, dt=1e-3, controller=lambda t, q, qd: [1, 2])
    names, currents = plant.motor_currents(traj.qd, traj.actuator_state, traj.u)
    assert names == ["theta2.i"] and currents.shape == (len(traj.t), 1)
    assert plant.state_units == ["1"]
    traj.plot(tmp_path / "run.png", None, (names, currents))
    assert (tmp_path / "run.png").stat().st_size > 10_000


def test_voltage_inverts_a_user_actuator_and_refuses_those_without_an_inversion():
    arm = rd.arms.elbow()
    law = rd.control.PDGravity(arm, 10.0, 2.0, [0.3, 0.5])
    lagged = rd.actuated(arm, [TorqueLag(0.02), None])
    q, qd = np.array([0.1, 0.2]), np.array([0.3, -0.1])
    np.testing.assert_allclose(rd.control.Voltage(lagged, law)(0.0, q, qd), law(0.0, q, qd))
    elastic = rd.actuated(arm, [None, SeriesElastic(40.0, 0.01)])
    with pytest.raises(rd.RobodynError, match=r"joints theta2 \(SeriesElastic\) have no inversion"):
        rd.control.Voltage(elastic, law)
    cylinder = Hydraulic(area=1e-5, volume=1e-4, bulk_modulus=1.4e9, flow_gain=1e-4)
    with pytest.raises(rd.RobodynError, match=r"joints theta1 \(Hydraulic\) have no inversion"):
        rd.control.CurrentLoop(rd.actuated(arm, [cylinder, None]), law)


def test_no_isinstance_dispatch_on_actuator_kinds_outside_their_own_classes():
    import pathlib
    import re

    root = pathlib.Path(rd.__file__).parent
    pattern = re.compile(r"isinstance\([^)]*(DCMotor|Hydraulic)")
    offenders = [
        f"{path.relative_to(root)}:{i}"
        for path in root.rglob("*.py")
        for i, line in enumerate(path.read_text().splitlines(), 1)
        if pattern.search(line)
    ]
    assert offenders == []


# --- faults -----------------------------------------------------------------------------------

MOTOR = dict(Km=0.05, Kb=0.05, R=2.0, Jm=2e-5, Bm=1e-5, gear=10.0)
CYLINDER = dict(area=1e-3, volume=2e-4, bulk_modulus=1.4e9, flow_gain=2e-4)
BAD = [math.nan, math.inf, -math.inf, -1.0, True, "1", None, [1.0]]


@pytest.mark.parametrize("bad", BAD, ids=repr)
@pytest.mark.parametrize("name", list(MOTOR) + ["L", "voltage_limit", "current_limit"])
def test_every_motor_parameter_refuses_nan_infinity_negatives_bools_and_strings(name, bad):
    if bad is None and name.endswith("_limit") or (bad == -1.0 and name == "gear"):
        return  # None: no limit; a negative gear reverses the drive
    with pytest.raises(rd.RobodynError, match=name):
        DCMotor(**{**MOTOR, name: bad})


@pytest.mark.parametrize("bad", BAD, ids=repr)
@pytest.mark.parametrize(
    "name", list(CYLINDER) + ["pressure_gain", "leakage", "valve_time_constant", "opening_limit"]
)
def test_every_cylinder_parameter_refuses_nan_infinity_negatives_bools_and_strings(name, bad):
    if bad is None and name == "opening_limit":
        return
    with pytest.raises(rd.RobodynError, match=name):
        Hydraulic(**{**CYLINDER, name: bad})


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: DCMotor(**{**MOTOR, "Km": 1e-300, "gear": 1e-300}), r"gear \* Km = 0"),
        (lambda: DCMotor(**{**MOTOR, "R": 1e-320}), r"R / \(gear Km\) = "),
        (lambda: DCMotor(**{**MOTOR, "Km": 1e-320}), r"gear \* Km = "),
        (lambda: DCMotor(**{**MOTOR, "L": 1e-320}), r"L / R = "),
        (lambda: DCMotor(**{**MOTOR, "gear": 1e40}), r"gear\^2 Jm = "),
        (lambda: Hydraulic(**{**CYLINDER, "volume": 5e-324}), r"volume / \(4 bulk_modulus\) = 0"),
        (
            lambda: Hydraulic(**{**CYLINDER, "bulk_modulus": 1e-320}),
            r"volume / \(4 bulk_modulus\) = inf",
        ),
        (lambda: Hydraulic(**{**CYLINDER, "area": 1e45}), r"area / capacitance = "),
        (
            lambda: Hydraulic(**{**CYLINDER, "valve_time_constant": 1e-320}),
            r"1 / valve_time_constant = ",
        ),
    ],
)
def test_parameters_whose_products_underflow_or_overflow_are_refused(make, match):
    with pytest.raises(rd.InputError, match=match):
        make()


def test_a_tiny_cylinder_volume_is_refused_before_rd_actuated_divides_by_it():
    with pytest.raises(rd.InputError, match="would divide by 0"):
        rd.actuated(_turntable(), [Hydraulic(**{**CYLINDER, "volume": 5e-324})])


def test_holding_refuses_a_state_that_is_not_finite():
    class Weak(TorqueLag):
        def holding(self, tau):
            return np.array([tau]), math.inf

    plant = rd.actuated(rd.arms.elbow(), [Weak(0.1), None])
    with pytest.raises(rd.RobodynError, match="cannot be held at q"):
        plant.holding([0.3, 0.5])


def test_holding_is_finite_for_every_motor_the_constructor_accepts():
    weak = DCMotor(Km=1e-25, Kb=0.0, R=1.0, gear=1e-25)  # gear Km = 1e-50, the smallest
    z, u = rd.actuated(rd.arms.elbow(), [weak, None]).holding([0.3, 0.5])
    assert np.isfinite(u).all() and u[0] > 1e40


def test_holding_says_so_when_an_actuator_cannot_hold_its_torque():
    class Clutch(TorqueLag):  # the torque saturates: no state holds more than 0.1
        is_linear = False  # tanh: TorqueLag's linear fast path would be wrong

        def torque(self, qd, z, u):
            return float(0.1 * np.tanh(z[0]))

    plant = rd.actuated(rd.arms.elbow(), [Clutch(0.1), None])
    with pytest.raises(rd.RobodynError, match="Clutch has no state holding a torque"):
        plant.holding([0.3, 0.5])


def _plant() -> rd.actuators.Plant:
    return rd.actuated(rd.arms.elbow(), [DCMotor(**MOTOR, L=1e-3), DCMotor(**MOTOR)])


@pytest.mark.parametrize(
    ("QD", "Z", "U", "match"),
    [
        (
            np.zeros((3, 2)),
            np.zeros((3, 1)),
            np.zeros((3, 3)),
            r"U has shape \(3, 3\), expected shape \(3, 2\)",
        ),
        (
            np.zeros((3, 2)),
            np.zeros((4, 1)),
            np.zeros((3, 2)),
            r"Z has shape \(4, 1\), expected shape \(3, 1\)",
        ),
        (
            np.zeros((3, 2)),
            np.zeros((3, 2)),
            np.zeros((3, 2)),
            r"Z has shape \(3, 2\), expected shape \(3, 1\)",
        ),
        (
            np.full((3, 2), np.nan),
            np.zeros((3, 1)),
            np.zeros((3, 2)),
            "motor_currents: QD row 0 holds NaN",
        ),
        (np.zeros((3, 2)), np.zeros((3, 1)), [["a", "b"]] * 3, "U must hold real numbers"),
        (np.zeros((2, 3, 2)), np.zeros((3, 1)), np.zeros((3, 2)), r"QD has shape \(2, 3, 2\)"),
    ],
)
def test_motor_currents_checks_the_shapes_and_values_of_its_samples(QD, Z, U, match):
    with pytest.raises(rd.InputError, match=match):
        _plant().motor_currents(QD, Z, U)


def test_motor_currents_takes_one_sample_as_a_vector():
    names, currents = _plant().motor_currents([0.0, 1.0], [2.0], [0.0, 5.0])
    assert names == ["theta1.i", "theta2.i"]
    np.testing.assert_allclose(currents, [[2.0, (5.0 - 0.05 * 10.0 * 1.0) / 2.0]])


class _Good(TorqueLag):
    def __init__(self) -> None:
        super().__init__(0.1)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"state_names": ["tau"]}, "state_names must be a tuple"),
        ({"state_names": ("tau", "tau")}, "state_names must be distinct"),
        ({"input_name": 3}, "input_name must be a non-empty str"),
        ({"reflected_inertia": -1.0}, "reflected_inertia must be"),
        ({"damping": math.nan}, "damping must be"),
        ({"energy_weights": (1.0, 2.0)}, r"energy_weights must be None or 1 finite values"),
        ({"torque": lambda qd, z, u: None}, r"torque\(...\) at rest must be"),
        ({"torque": lambda qd, z, u: z[3]}, "fails at rest .*IndexError"),
        ({"derivative": lambda qd, z, u: np.zeros(2)}, r"derivative.*got shape \(2,\)"),
        ({"derivative": lambda qd, z, u: [math.nan]}, r"must return 1 finite values"),
        ({"stored_energy": lambda z: "x"}, r"stored_energy\(...\) at rest must be"),
    ],
)
def test_a_user_actuator_with_bad_attributes_or_methods_is_refused_by_actuated(change, match):
    actuator = _Good()
    for name, value in change.items():
        setattr(actuator, name, value)
    with pytest.raises(rd.InputError, match=match):
        rd.actuated(rd.arms.elbow(), [None, actuator])


def test_an_actuator_that_defines_no_stored_energy_is_refused():
    class Forgetful(Actuator):
        state_names = ("x",)

        def torque(self, qd, z, u):
            return 0.0

        def derivative(self, qd, z, u):
            return np.zeros(1)

    with pytest.raises(rd.InputError, match="defines neither stored_energy"):
        rd.actuated(_turntable(), [Forgetful()])
    with pytest.raises(rd.InputError, match="must be an rd.actuators.Actuator"):
        rd.actuated(_turntable(), [object()])


@pytest.mark.parametrize(
    ("returns", "got"),
    [(None, "None"), (np.zeros(3), r"shape \(3,\)"), ([np.nan, 0.0], "nan"), ("ab", "'ab'")],
)
def test_a_torque_law_inside_voltage_returning_garbage_stops_simulate_clearly(returns, got):
    plant = rd.actuated(rd.arms.elbow(), [DCMotor(**MOTOR), None])
    law = rd.control.Voltage(plant, lambda t, q, qd: returns)
    with pytest.raises(
        rd.SimulationError, match=rf"at t = 0 s the torque law returned .*{got}.*shape \(2,\)"
    ):
        rd.simulate(plant, [0.1, 0.2], [0, 0], 0.01, controller=law)


# --- the protocol's checks: what a user calling an actuator gets -----------------------------

_PROTOCOL_ACTUATORS = {
    "DCMotor": lambda: DCMotor(**MOTOR, L=1e-3),
    "Hydraulic": lambda: Hydraulic(**CYLINDER, valve_time_constant=0.01),
    "user's TorqueLag": lambda: TorqueLag(0.1),
    "the base's defaults": lambda: _Stateless(),
}


class _Stateless(Actuator):
    """A torque source without states that keeps every default but torque."""

    def torque(self, qd, z, u):
        return float(u)


def _rest(actuator: Actuator) -> np.ndarray:
    return np.full(len(actuator.state_names), 0.5)


@pytest.mark.parametrize("kind", _PROTOCOL_ACTUATORS)
@pytest.mark.parametrize("method", ["torque", "derivative", "current", "power_loss", "input_power"])
@pytest.mark.parametrize(
    ("bad", "match"),
    [
        ({"qd": math.nan}, "qd must be a finite number"),
        ({"u": "1"}, "u must be a finite number"),
        ({"u": True}, "u must be a finite number"),
        ({"z": "z"}, r"z \(the states .*\) must hold real numbers"),
        ({"z": [0.5] * 3}, r"z \(the states .*\) has shape \(3,\)"),
    ],
)
def test_the_protocol_methods_refuse_garbage_saying_what_came(kind, method, bad, match):
    actuator = _PROTOCOL_ACTUATORS[kind]()
    arguments = {"qd": 0.1, "z": _rest(actuator), "u": 0.2, **bad}
    with pytest.raises(rd.InputError, match=match):
        getattr(actuator, method)(arguments["qd"], arguments["z"], arguments["u"])


@pytest.mark.parametrize("kind", ["DCMotor", "Hydraulic", "user's TorqueLag"])
@pytest.mark.parametrize("method", ["torque", "derivative", "current", "power_loss", "input_power"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, 1e300])
def test_the_protocol_methods_refuse_states_that_are_not_finite(kind, method, bad):
    actuator = _PROTOCOL_ACTUATORS[kind]()
    z = _rest(actuator)
    z[-1] = bad
    with pytest.raises(rd.InputError, match=r"z \(the states .*\) holds NaN, infinity"):
        getattr(actuator, method)(0.1, z, 0.2)


@pytest.mark.parametrize("kind", _PROTOCOL_ACTUATORS)
def test_stored_energy_refuses_states_of_the_wrong_shape_or_not_finite(kind):
    actuator = _PROTOCOL_ACTUATORS[kind]()
    k = len(actuator.state_names)
    with pytest.raises(rd.InputError, match=rf"has shape \({k + 1},\), expected \({k},\)"):
        actuator.stored_energy(np.zeros(k + 1))
    with pytest.raises(rd.InputError, match="must hold real numbers"):
        actuator.stored_energy("z")
    if k:
        with pytest.raises(rd.InputError, match="holds NaN"):
            actuator.stored_energy([math.nan] * k)


def test_the_motors_voltage_and_the_valves_opening_refuse_what_is_not_a_finite_number():
    with pytest.raises(rd.InputError, match="v must be a finite number"):
        DCMotor(**MOTOR).voltage(math.nan)
    cylinder = Hydraulic(**CYLINDER, valve_time_constant=0.01)
    with pytest.raises(rd.InputError, match="u must be a finite number"):
        cylinder.opening(math.inf, [0.0, 0.1])
    with pytest.raises(rd.InputError, match=r"has shape \(1,\), expected \(2,\)"):
        cylinder.opening(0.1, [0.0])
    assert cylinder.opening(0.3, [0.0, 0.1]) == 0.1  # the valve's state, not the input
    assert Hydraulic(**CYLINDER, opening_limit=0.2).opening(0.3, [0.0]) == 0.2


def test_a_user_subclass_keeps_its_own_signatures_and_values_under_the_checks():
    """The checks wrap what the subclass defines, without a super() call: same signature,
    same values (from lists too), the closed form of the lag: T tau' = u - tau."""
    lag = TorqueLag(0.1)
    for name in ("torque", "derivative", "stored_energy"):
        raw = vars(TorqueLag)[name].__wrapped__
        assert inspect.signature(getattr(TorqueLag, name)) == inspect.signature(raw)
    assert lag.torque(0.0, [0.7], 1.0) == 0.7
    np.testing.assert_allclose(lag.derivative(0.0, [0.7], 1.0), [(1.0 - 0.7) / 0.1])
    assert lag.stored_energy([0.7]) == 0.0


@pytest.mark.parametrize(
    ("returns", "got"),
    [(None, "None"), (math.nan, "nan"), ("ab", "'ab'"), (math.inf, "inf")],
)
def test_a_user_actuator_returning_garbage_when_called_is_an_input_error(returns, got):
    class Broken(TorqueLag):
        def torque(self, qd, z, u):
            return returns

        def derivative(self, qd, z, u):
            return [returns]

    with pytest.raises(rd.InputError, match=rf"Broken.torque returned {got} at qd = 0.1"):
        Broken(0.1).torque(0.1, [0.0], 0.0)
    with pytest.raises(rd.InputError, match="Broken.derivative returned .* expected 1 finite"):
        Broken(0.1).derivative(0.1, [0.0], 0.0)


def test_the_kernels_are_the_protocol_as_written_without_checks():
    from robodyn.actuators.base import actuator_kernels

    motor = DCMotor(**MOTOR, L=1e-3)
    unchecked = actuator_kernels(motor)
    z = np.array([0.4])
    assert unchecked.torque(0.1, z, 0.2) == motor.torque(0.1, z, 0.2)
    np.testing.assert_array_equal(unchecked.derivative(0.1, z, 0.2), motor.derivative(0.1, z, 0.2))
    assert math.isnan(unchecked.torque(math.nan, z, 0.2))  # nothing checked: NaN in, NaN out
    lag = TorqueLag(0.1)
    lag.torque = lambda qd, z, u: 2.0  # an instance's own method is its kernel as it is
    assert actuator_kernels(lag).torque(0.0, z, 0.0) == 2.0


def test_the_plant_steps_through_the_kernels_without_the_protocols_checks(monkeypatch):
    """Simulating plants whose actuators go through the per-actuator path (a voltage-limited
    motor, a user's nonlinear drive) calls no protocol check once rd.actuated has built it."""
    import robodyn.actuators.base as base

    limited = DCMotor(**MOTOR, L=1e-3, voltage_limit=5.0)
    plant = rd.actuated(rd.arms.elbow(), [limited, SeriesElastic(k=4.0, Jm=0.01, k3=30.0)])
    assert plant.linear_actuators() is None
    calls = []
    monkeypatch.setattr(base, "check_states", lambda *a: calls.append(a))
    traj = rd.simulate(plant, [0.1, 0.2], [0, 0], 0.01, dt=1e-4, controller=lambda t, q, qd: [1, 0])
    assert len(traj.t) == 101 and calls == []
    rd.simulate_batch(plant, [[0.1, 0.2]] * 2, [[0, 0]] * 2, 0.005, dt=1e-4)
    assert calls == []
