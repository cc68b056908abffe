"""robodyn's own laws declare whether they take stacked rows (``takes_rows``): each that says
True answers a stack of 3 different states (B, n) row for row as it answers each state alone
(to 1e-12), through ``evaluate`` and, when sampled, ``update``; one that cannot says False."""

from __future__ import annotations

import numpy as np
import pytest

import robodyn as rd
from robodyn.control.base import controller_layout

ROWS = 3
MOTOR = dict(Km=0.5, Kb=0.5, R=1.0, Jm=1e-3, Bm=1e-3, gear=10.0)


def _arm():
    return rd.arms.elbow()


def _reference():
    return rd.trajectory.sinusoid([0.3, -0.2], [0.4, 0.5], [0.5, 0.8])


def _plant():
    motor = rd.actuators.DCMotor(**MOTOR)
    return rd.actuated(rd.arms.elbow(), [motor, motor])


def _laws():
    arm, ref = _arm(), _reference()
    task = quintic_xz(arm)  # the tool's (x, z)
    plant = _plant()
    return {
        "PD": lambda: rd.control.PD(100.0, 20.0, ref),
        "PDGravity": lambda: rd.control.PDGravity(arm, [100.0, 80.0], 20.0, [0.3, 0.4]),
        "ComputedTorque": lambda: rd.control.ComputedTorque(arm, ref, 100.0, 20.0),
        "PID": lambda: rd.control.PID(arm, ref, 100.0, 50.0, 20.0, integral_limit=0.05),
        "PID sampled": lambda: rd.control.PID(arm, ref, 100.0, 50.0, 20.0, period=0.01),
        "PassivityBased": lambda: rd.control.PassivityBased(arm, ref, 5.0, 20.0),
        "SlotineLi": lambda: rd.control.SlotineLi(arm, ref, 5.0, 20.0, 2.0, projection=True),
        "Robust": lambda: rd.control.Robust(arm, ref, 5.0, 20.0, 3.0, boundary_layer=0.05),
        "TaskSpaceComputedTorque": lambda: rd.control.TaskSpaceComputedTorque(
            arm, task, 100.0, 20.0
        ),
        "TaskSpacePD": lambda: rd.control.TaskSpacePD(arm, [1.2, 0.9], 200.0, 30.0),
        "Voltage of PD": lambda: rd.control.Voltage(
            plant, rd.control.PDGravity(plant, 100.0, 20.0, [0.3, 0.4])
        ),
        "Voltage of SlotineLi": lambda: rd.control.Voltage(
            plant, rd.control.SlotineLi(plant, ref, 5.0, 20.0, 2.0)
        ),
    }


def quintic_xz(arm):
    q0, q1 = np.array([0.3, 0.6]), np.array([0.5, 0.9])
    y0, y1 = (arm.frame_pose(q)[[0, 2], 3] for q in (q0, q1))
    return rd.trajectory.quintic(y0, y1, 1.0)


LAWS = list(_laws())


def _states(law, seed=0):
    rng = np.random.default_rng(seed)
    n = 2
    q = rng.uniform(0.2, 0.9, (ROWS, n))
    qd = rng.uniform(-1.0, 1.0, (ROWS, n))
    layout = controller_layout(law)
    z = np.array([law.initial_state(q[b], qd[b]) for b in range(ROWS)])
    z = z + rng.uniform(-0.01, 0.01, z.shape) * (z.size > 0)
    return q, qd, z, layout


@pytest.mark.parametrize("name", LAWS)
def test_each_own_law_declares_it_takes_rows(name):
    law = _laws()[name]()
    assert law.takes_rows is True
    assert controller_layout(law).takes_rows is True


@pytest.mark.parametrize("name", LAWS)
@pytest.mark.parametrize("t", [0.0, 0.37])
def test_a_stack_of_three_states_is_answered_row_for_row(name, t):
    law = _laws()[name]()
    q, qd, z, layout = _states(law)
    u, zdot = law.evaluate(t, q, qd, z)
    alone = [law.evaluate(t, q[b], qd[b], z[b]) for b in range(ROWS)]
    np.testing.assert_allclose(u, np.array([a[0] for a in alone]), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(
        np.reshape(zdot, (ROWS, -1)),
        np.array([a[1] for a in alone]).reshape(ROWS, -1),
        rtol=1e-12,
        atol=1e-12,
    )
    if layout.period is not None and layout.size:
        stacked = law.update(t, q, qd, z)
        rows = np.array([law.update(t, q[b], qd[b], z[b]) for b in range(ROWS)])
        np.testing.assert_allclose(stacked, rows, rtol=1e-12, atol=1e-12)


def test_the_rows_differ_so_the_comparison_means_something():
    law = _laws()["SlotineLi"]()
    q, qd, z, _ = _states(law)
    u, zdot = law.evaluate(0.1, q, qd, z)
    assert np.ptp(u, axis=0).min() > 1e-3 and np.ptp(zdot, axis=0).max() > 1e-3


def test_a_current_loop_says_it_takes_one_row():
    motor = rd.actuators.DCMotor(**MOTOR, L=2e-3)
    plant = rd.actuated(rd.arms.elbow(), [motor, motor])
    loop = rd.control.CurrentLoop(plant, rd.control.PDGravity(plant, 100.0, 20.0, [0.3, 0.4]))
    assert loop.takes_rows is False


def test_a_voltage_takes_rows_as_its_torque_law_does():
    plant = _plant()

    def law(t, q, qd):
        return -q

    assert rd.control.Voltage(plant, law).takes_rows is False
    law.takes_rows = True  # type: ignore[attr-defined]
    assert rd.control.Voltage(plant, law).takes_rows is True


def test_the_demo_laws_take_rows():
    arm = _arm()
    for kind in rd.control.CONTROLLERS:
        law, _, _ = rd.control.demo_controller(arm, kind, [0.3, 0.6], [0.5, 0.9], 1.0)
        if law is not None:
            assert controller_layout(law).takes_rows is True, kind
