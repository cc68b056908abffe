"""The PI current loop (rd.control.CurrentLoop) as a Controller with memory: its output and
state derivative against the motor equations, anti-windup at the voltage limit, one torque-law
call per evaluation, and the integral removing the steady error a wrong resistance leaves."""

from __future__ import annotations

import numpy as np
import pytest

import robodyn as rd
from robodyn.actuators import DCMotor

MOTOR = dict(Km=0.05, Kb=0.05, R=2.0, Jm=2e-5, Bm=1e-5, gear=10.0, L=2e-3)
Q_REF = np.array([0.3, 0.5])
KQ, KV = 100.0, 20.0  # the outer PD's gains


def _plant(R: float = MOTOR["R"], **extra) -> rd.actuators.Plant:
    motor = DCMotor(**{**MOTOR, "R": R, **extra})
    return rd.actuated(rd.arms.elbow(), [motor, DCMotor(**MOTOR)])


class Counting:
    def __init__(self, law):
        self.law, self.calls = law, 0

    def __call__(self, t, q, qd):
        self.calls += 1
        return self.law(t, q, qd)


def test_the_loop_is_a_controller_with_one_integral_per_inductive_motor():
    plant = rd.actuated(rd.arms.elbow(), [DCMotor(**MOTOR), DCMotor(**{**MOTOR, "L": 0.0})])
    loop = rd.control.CurrentLoop(plant, rd.control.PDGravity(plant, KQ, KV, Q_REF))
    assert isinstance(loop, rd.control.Controller) and loop.uses_actuator_state
    assert loop.state_size == 1 and loop.state_names == ["theta1.i_error"]
    assert loop.period is None
    np.testing.assert_array_equal(loop.initial_state(Q_REF, np.zeros(2)), [0.0])


def test_output_and_derivative_follow_the_pi_law_from_the_motor_equations(rng):
    plant = _plant()
    law = rd.control.PDGravity(plant, KQ, KV, Q_REF)
    Kp, Ki = 20.0, 500.0
    loop = rd.control.CurrentLoop(plant, law, gain=Kp, integral_gain=Ki)
    q, qd = rng.normal(size=2), rng.normal(size=2)
    z, s = rng.normal(size=2), rng.normal(size=2)
    g, Km, Kb, R = MOTOR["gear"], MOTOR["Km"], MOTOR["Kb"], MOTOR["R"]
    i_ref = law(0.0, q, qd) / (g * Km)
    expected = R * i_ref + Kb * g * qd + Kp * (i_ref - s) + Ki * z
    np.testing.assert_allclose(loop.output(0.0, q, qd, z, s=s), expected, rtol=1e-12)
    np.testing.assert_allclose(loop.derivative(0.0, q, qd, z, s=s), i_ref - s, rtol=1e-12)
    # without the actuator states: the quasi-static voltage of Voltage
    np.testing.assert_allclose(
        loop.output(0.0, q, qd, z), rd.control.Voltage(plant, law)(0.0, q, qd), rtol=1e-12
    )


def test_the_integral_stops_while_the_voltage_is_at_its_limit_in_the_errors_direction():
    plant = _plant(voltage_limit=5.0)
    loop = rd.control.CurrentLoop(plant, lambda t, q, qd: np.array([50.0, 0.0]), 20, 100)
    q, qd, z = np.zeros(2), np.zeros(2), np.zeros(2)
    s = np.zeros(2)  # the current lags far behind i_ref = 100 A: the voltage saturates
    v = loop.output(0.0, q, qd, z, s=s)
    assert v[0] == 5.0  # clipped at the limit
    zdot = loop.derivative(0.0, q, qd, z, s=s)
    assert zdot[0] == 0.0  # no windup
    # the current overshot a little: still at the limit (R i_ref + Kp e = 100 V), but the
    # error now pulls the voltage back: it integrates again
    s_over = np.array([105.0, 0.0])
    assert loop.derivative(0.0, q, qd, z, s=s_over)[0] == pytest.approx(100.0 - 105.0)
    assert loop.output(0.0, q, qd, z, s=-s)[0] == 5.0


def test_the_torque_law_is_called_once_per_evaluation():
    plant = _plant()
    law = Counting(rd.control.PDGravity(plant, KQ, KV, Q_REF))
    loop = rd.control.CurrentLoop(plant, law, integral_gain=100.0)
    q, qd, z, s = Q_REF + 0.01, np.zeros(2), np.zeros(2), np.ones(2)
    loop.output(0.1, q, qd, z, s=s)
    loop.derivative(0.1, q, qd, z, s=s)
    assert law.calls == 1
    loop.output(0.2, q, qd, z, s=s)
    assert law.calls == 2


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"gain": -1.0}, "gain must be a finite number >= 0"),
        ({"integral_gain": float("nan")}, "integral_gain must be a finite number >= 0"),
        ({"integral_gain": True}, "integral_gain must be"),
    ],
)
def test_bad_gains_are_refused(kwargs, match):
    plant = _plant()
    with pytest.raises(rd.InputError, match=match):
        rd.control.CurrentLoop(plant, rd.control.PDGravity(plant, KQ, KV, Q_REF), **kwargs)


def test_actuator_states_of_the_wrong_shape_are_refused():
    plant = _plant()
    loop = rd.control.CurrentLoop(plant, rd.control.PDGravity(plant, KQ, KV, Q_REF))
    with pytest.raises(rd.InputError, match=r"s \(the plant's actuator states\) has shape"):
        loop.output(0.0, Q_REF, np.zeros(2), np.zeros(2), s=np.zeros(3))


def _steady_error_of_the_p_loop(nominal: rd.actuators.Plant, R_true: float, Kp: float):
    """At rest the running motor draws i = v / R_true with v = R i_ref + Kp (i_ref - i), so
    i_ref = i (R_true + Kp) / (R + Kp); holding needs gear Km i = G(q) and the outer law
    gives gear Km i_ref = KQ (q_ref - q) + G(q): KQ e = G(q) (R_true - R) / (R + Kp) on the
    motor whose resistance is off, 0 on the other (solved for q by fixed-point iteration)."""
    R = MOTOR["R"]
    q = Q_REF.copy()
    for _ in range(50):
        e = np.array([nominal.G(q)[0] * (R_true - R) / ((R + Kp) * KQ), 0.0])
        q = Q_REF - e
    return e


@pytest.mark.slow
def test_the_integral_removes_the_steady_error_of_a_resistance_the_model_gets_30_percent_wrong():
    nominal, R_true, Kp = _plant(), 1.3 * MOTOR["R"], 20.0
    running = _plant(R=R_true)
    predicted = _steady_error_of_the_p_loop(nominal, R_true, Kp)
    assert 2e-3 < abs(predicted[0]) < 1e-2  # millirad: what the proportional loop leaves
    z0 = running.holding(Q_REF)[0]
    errors = []
    for Ki in (0.0, 2000.0):
        loop = rd.control.CurrentLoop(
            nominal, rd.control.PDGravity(nominal, KQ, KV, Q_REF), gain=Kp, integral_gain=Ki
        )
        traj = rd.simulate(
            running, Q_REF, [0, 0], 3.0, dt=1e-4, controller=loop, actuator_state0=z0
        )
        errors.append(Q_REF - traj.q[-1])
    np.testing.assert_allclose(errors[0], predicted, rtol=1e-3, atol=1e-6)
    assert np.abs(errors[1]).max() < 0.01 * abs(predicted[0])
