"""Faults the garbage test found (controller and actuator protocols, references, the
Manipulator constructor), each with its InputError."""

from __future__ import annotations

import numpy as np
import pytest

import robodyn as rd

NAN = float("nan")
ELBOW = rd.arms.elbow()
MOTOR = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, L=1e-3, gear=50)
PLANT = rd.actuated(ELBOW, [MOTOR, None])


class _Memory(rd.control.Controller):
    state_size, state_names, period = 1, ["z"], 0.01

    def output(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN201
        return np.zeros(2)


def test_the_controller_defaults_refuse_a_nan_state_instead_of_ignoring_it():
    with pytest.raises(rd.InputError, match="q with NaN or infinity"):
        rd.control.PD(1.0, 1.0, [0, 0]).derivative(0.0, [NAN, 0.0], [0.0, 0.0], np.zeros(0))
    with pytest.raises(rd.InputError, match="qd with NaN or infinity"):
        _Memory().initial_state([0.0, 0.0], [0.0, NAN])


def test_the_default_update_refuses_a_state_of_another_size_or_nan():
    with pytest.raises(rd.InputError, match=r"state of PD.*shape \(2,\), expected \(0,\)"):
        rd.control.PD(1.0, 1.0, [0, 0]).update(0.0, [0.0, 0.0], [0.0, 0.0], [1.0, 2.0])
    with pytest.raises(rd.InputError, match="state of _Memory.*NaN"):
        _Memory().update(0.0, [0.0, 0.0], [0.0, 0.0], [NAN])
    with pytest.raises(rd.InputError, match="t must be a finite time"):
        _Memory().update(NAN, [0.0, 0.0], [0.0, 0.0], [0.0])


def test_the_current_loops_derivative_without_actuator_states_is_an_input_error_not_zero():
    loop = rd.control.CurrentLoop(PLANT, rd.control.PD(1.0, 1.0, [0, 0]), 20.0, 5.0)
    with pytest.raises(rd.InputError, match="needs s="):
        loop.derivative(0.0, [0.1, 0.2], [0.0, 0.0], [0.0])


def test_voltage_current_reference_refuses_nan_torques():
    voltage = rd.control.Voltage(PLANT, rd.control.PD(1.0, 1.0, [0, 0]))
    with pytest.raises(rd.InputError, match="tau holds NaN"):
        voltage.current_reference([NAN, 0.0])


@pytest.mark.parametrize("kind", ["TaskSpacePD", "TaskSpaceComputedTorque"])
@pytest.mark.parametrize(
    ("q", "qd", "message"),
    [
        ([[0.1], [0.2, 0.3]], [0.0, 0.0], "real numbers"),
        ([0.1, 0.2], None, "qd must hold real numbers, got None"),
        ([0.1, 0.2], np.array([0.0, None]), "qd must hold real numbers"),
        ([0.1, 0.2], [NAN, 0.0], "NaN or infinity"),
    ],
)
def test_task_space_controllers_refuse_ragged_missing_or_nan_states(kind, q, qd, message):
    T0, T1 = ELBOW.frame_pose([0.3, 0.5]), ELBOW.frame_pose([0.4, 0.6])
    controller = getattr(rd.control, kind)(
        ELBOW, rd.trajectory.pose_quintic(T0, T1, 1.0), 10.0, 5.0
    )
    with pytest.raises(rd.InputError, match=message):
        controller(0.1, q, qd)


@pytest.mark.parametrize(
    "reference",
    [
        rd.trajectory.hold([0.1, 0.2]),
        rd.trajectory.via_points([0.0, 1.0], [[0, 0], [1, 1]]),
        rd.trajectory.sinusoid([0, 0], [1, 1], 1.0),
    ],
    ids=["hold", "via_points", "sinusoid"],
)
@pytest.mark.parametrize("t", [NAN, 10**400, np.array([0.5]), "0.5", True])
def test_references_refuse_a_time_that_is_no_finite_number(reference, t):
    with pytest.raises(rd.InputError, match="t must be a finite time"):
        reference(t)


@pytest.mark.parametrize(
    "actuator",
    [MOTOR, rd.actuators.Hydraulic(area=1e-3, volume=1e-4, bulk_modulus=1e9, flow_gain=1e-3)],
    ids=["DCMotor", "Hydraulic"],
)
@pytest.mark.parametrize("tau", [NAN, [1.0, 2.0], "1"])
def test_holding_refuses_a_torque_that_is_no_finite_number(actuator, tau):
    with pytest.raises(rd.InputError, match="tau must be a finite number"):
        actuator.holding(tau)


def test_the_default_holding_of_a_users_actuator_refuses_nan():
    class Lag(rd.actuators.Actuator):
        state_names = ("tau",)

        def torque(self, qd, z, u):  # noqa: ANN001, ANN201
            return float(z[0])

        def derivative(self, qd, z, u):  # noqa: ANN001, ANN201
            return np.array([(u - z[0]) / 0.01])

    with pytest.raises(rd.InputError, match="tau must be a finite number"):
        Lag().holding(NAN)


@pytest.mark.parametrize("package_dirs", [None, "", b"models", 5, [None], [""]])
def test_a_manipulator_refuses_package_dirs_that_are_no_list_of_folders(package_dirs):
    with pytest.raises(rd.InputError, match="package_dirs"):
        rd.Manipulator(ELBOW.urdf, package_dirs=package_dirs)
