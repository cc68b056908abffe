"""A new user attacking issue 16's surface: controllers with memory written badly, actuators
written badly, records with controller states, the CLI's spec files. Every bad input is a clear
rd.RobodynError saying what was expected and what came."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest

import robodyn as rd
from robodyn.errors import InputError

ELBOW = rd.arms.elbow()


def _controller(**attributes: Any) -> rd.control.Controller:
    """A user's controller with one state (zdot = q1) and a PD output, with ``attributes``
    overriding the class's."""

    def output(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN202
        return -10.0 * np.asarray(q) - 2.0 * np.asarray(qd)

    def derivative(self, t, q, qd, z, **kwargs):  # noqa: ANN001, ANN202
        return np.asarray(q)[..., :1]

    body = {"state_size": 1, "state_names": ["e"], "output": output, "derivative": derivative}
    body.update(attributes)
    return type("User", (rd.control.Controller,), body)()


def _run(controller: Any) -> rd.Trajectory:
    return rd.simulate(ELBOW, [0.1, 0.2], [0.0, 0.0], 0.01, controller=controller)


@pytest.mark.parametrize(
    ("attributes", "message"),
    [
        ({"state_size": "1"}, r"User.state_size must be an integer .*got '1'"),
        ({"state_size": 1.0}, r"User.state_size must be an integer .*got 1.0"),
        ({"state_size": True}, r"User.state_size must be an integer .*got True"),
        ({"state_size": None}, r"User.state_size must be an integer .*got None"),
        ({"state_size": -1}, r"User.state_size must be an integer .*got -1"),
        ({"state_names": "e"}, r"User.state_names must be a list of 1 non-empty str, got 'e'"),
        ({"state_names": None}, r"User.state_names must be a list .*got None"),
        ({"state_names": [1]}, r"User.state_names must be a list .*got \[1\]"),
        ({"state_names": [""]}, r"User.state_names must be a list of 1 non-empty str"),
        (
            {"state_size": 2, "state_names": ["e", "e"]},
            r"state_names has 2 names for state_size = 2; expected 2 distinct names",
        ),
        ({"uses_actuator_state": "no"}, r"User.uses_actuator_state must be True or False"),
        ({"period": "0.002"}, r"User.period must be a finite time .*got '0.002'"),
        ({"period": 0.0}, r"User.period must be a finite time >= 1e-09"),
        ({"output": rd.control.Controller.output}, r"User defines no output\(self, t, q, qd"),
        (
            {"output": lambda self, t, q, qd: q},
            r"User.output must take \(t, q, qd, z\); its signature does not",
        ),
        (
            {"derivative": lambda self, t, q: q},
            r"User.derivative must take \(t, q, qd, z\); its signature does not",
        ),
        (
            {"initial_state": lambda self, q0: np.zeros(1)},
            r"User.initial_state must take \(q0, qd0\); its signature does not",
        ),
    ],
)
def test_a_controller_declared_wrong_is_refused_before_the_run_naming_the_attribute(
    attributes: dict[str, Any], message: str
) -> None:
    with pytest.raises(InputError, match=message):
        _run(_controller(**attributes))


@pytest.mark.parametrize(
    ("z0", "message"),
    [
        ("e", r"User.initial_state's z0 must hold real numbers, got 'e'"),
        ([True], r"User.initial_state's z0 must hold real numbers, got \[True\]"),
        ([1j], r"User.initial_state's z0 must hold real numbers, got \[1j\]"),
    ],
)
def test_an_initial_state_of_strings_bools_or_complex_is_refused(z0: Any, message: str) -> None:
    with pytest.raises(InputError, match=message):
        _run(_controller(initial_state=lambda self, q0, qd0: z0))


def test_a_plain_controller_of_the_wrong_signature_is_refused_before_the_run() -> None:
    with pytest.raises(InputError, match=r"taking 3 positional arguments; .*\(t, q\) does not"):
        _run(lambda t, q: -q)


@pytest.mark.parametrize("value", [None, [None, 1.0], np.array([1, "2"], dtype=object)])
def test_none_and_strings_in_an_object_array_are_no_numbers(value: Any) -> None:
    """NumPy reads None as NaN and the object "2" as 2.0."""
    with pytest.raises(InputError, match="x must hold real numbers"):
        rd.checks.as_float_array(value, "x")


@pytest.mark.parametrize("runs", [None, 3])
@pytest.mark.parametrize(
    ("disturbance", "message"),
    [
        (lambda: np.zeros(2), r"taking 1 positional argument; .*\(\) does not"),
        (lambda t: None, "disturbance must hold real numbers, got None"),
        (lambda t: [np.nan, 0.0], r"returned NaN or infinity \(\[nan  0\.\]\)"),
        (lambda t: np.zeros((1, 2)), r"returned shape \(1, 2\)"),
    ],
)
def test_a_disturbance_of_the_wrong_signature_or_output_is_refused_saying_what_came(
    disturbance: Any, message: str, runs: int | None
) -> None:
    with pytest.raises(InputError, match=message):
        if runs is None:
            rd.simulate(ELBOW, [0.1, 0.2], [0, 0], 0.01, disturbance=disturbance)
        else:
            Z = np.zeros((3, 2))
            rd.simulate_batch(ELBOW, Z, Z, 0.01, disturbance=disturbance)


_PID = rd.control.PID(ELBOW, [0.4, -0.3], Kp=100.0, Ki=10.0, Kv=20.0)


@pytest.mark.parametrize("method", ["output", "derivative", "update"])
@pytest.mark.parametrize(
    ("q", "z", "message"),
    [
        (np.zeros(2), np.zeros(3), r"PID got z of shape \(3,\) with q of shape \(2,\)"),
        (np.zeros((3, 2)), np.zeros((4, 2)), r"PID got z of shape \(4, 2\) .*expected \(3, 2\)"),
        (np.zeros(2), [np.nan, 0.0], "PID got z with NaN or infinity"),
        (np.zeros(2), "ab", "z must hold real numbers"),
        (np.zeros((2, 3, 2)), np.zeros((2, 3, 2)), r"PID got q of shape \(2, 3, 2\)"),
    ],
)
def test_pid_called_directly_checks_its_state_against_q(
    method: str, q: Any, z: Any, message: str
) -> None:
    """A z of another shape broadcast into numpy's error, or went in unchecked."""
    with pytest.raises(InputError, match=message):
        getattr(_PID, method)(0.0, q, np.zeros_like(q), z)


def _pid_run() -> rd.Trajectory:
    return rd.simulate(ELBOW, [0.0, 0.0], [0.0, 0.0], 0.02, controller=_PID)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"controller_state": None}, r"controller_state is missing for its 2 names"),
        (
            {"controller_state_names": np.array(["a", "a"])},
            "controller_state_names must be distinct, got 'a' twice",
        ),
    ],
)
def test_a_trajectory_file_without_its_controller_state_or_with_repeated_names_is_refused(
    tmp_path: Any, change: dict[str, Any], message: str
) -> None:
    """Loaded, the missing state came back as zeros; repeated names made CSV columns collide."""
    path = _pid_run().save(tmp_path / "run.npz")
    with np.load(path) as data:
        arrays = dict(data)
    for key, value in change.items():
        if value is None:
            del arrays[key]
        else:
            arrays[key] = value
    np.savez(path, **arrays)
    with pytest.raises(rd.RobodynError, match=message):
        rd.Trajectory.load(path)


def test_a_batch_file_without_its_controller_state_is_refused(tmp_path: Any) -> None:
    batch = rd.simulate_batch(ELBOW, np.zeros((2, 2)), np.zeros((2, 2)), 0.02, controller=_PID)
    path = batch.save(tmp_path / "batch.npz")
    with np.load(path) as data:
        arrays = {key: value for key, value in data.items() if key != "controller_state"}
    np.savez(path, **arrays)
    with pytest.raises(rd.RobodynError, match="controller_state is missing for its 2 names"):
        rd.BatchTrajectory.load(path)


def test_a_trajectory_built_with_state_names_but_no_states_is_refused() -> None:
    run = _pid_run()
    with pytest.raises(rd.RobodynError, match="controller_state is missing for its 2 names"):
        rd.Trajectory(
            run.t,
            run.q,
            run.qd,
            run.qdd,
            run.tau,
            run.energy,
            run.robot,
            run.joint_names,
            controller_state_names=run.controller_state_names,
        )


class _Lag(rd.actuators.Actuator):
    """A torque source with a lag: z' = (u - z) / 0.01, the joint receives z."""

    state_names = ("tau",)

    def torque(self, qd, z, u):  # noqa: ANN001, ANN201
        return float(z[0])

    def derivative(self, qd, z, u):  # noqa: ANN001, ANN201
        return np.array([(u - z[0]) / 0.01])

    def stored_energy(self, z):  # noqa: ANN001, ANN201
        return 0.0


def _lag(**attributes: Any) -> rd.actuators.Actuator:
    return type("Lag", (_Lag,), attributes)()


@pytest.mark.parametrize(
    ("attributes", "message"),
    [
        ({"is_linear": "no"}, r"\(Lag\): is_linear must be True or False, got 'no'"),
        (
            {"is_linear": True, "torque": lambda self, qd, z, u: float(np.tanh(z[0]))},
            r"says is_linear = True, but its torque and derivative are not linear",
        ),
        (
            {"is_linear": True, "torque": lambda self, qd, z, u: float(z[0]) + 1.0},
            r"says is_linear = True, but .*not linear",
        ),
        (
            {"stored_energy": lambda self, z: -1.0},
            r"stored_energy\(\.\.\.\) at rest must be a finite number >= 0, got -1.0",
        ),
    ],
)
def test_an_actuator_that_misdeclares_itself_is_refused_by_actuated(
    attributes: dict[str, Any], message: str
) -> None:
    """is_linear = "no" was read as True, and a nonlinear or affine actuator said linear was
    simulated by its slopes at rest: a silent wrong run."""
    with pytest.raises(InputError, match=message):
        rd.actuated(ELBOW, [_lag(**attributes), None])


def test_an_actuators_result_at_rest_is_no_longer_said_to_be_bounded_by_inf() -> None:
    with pytest.raises(InputError, match=r"torque\(\.\.\.\) at rest must be a finite number, got"):
        rd.actuated(ELBOW, [_lag(torque=lambda self, qd, z, u: None), None])


@pytest.mark.parametrize("inversion", [3, "v", rd.actuators.Inversion(1.0, state=1)])
def test_an_inversion_that_is_no_inversion_of_the_actuator_is_refused(inversion: Any) -> None:
    plant = rd.actuated(ELBOW, [_lag(inversion=lambda self: inversion), None])
    with pytest.raises(InputError, match=r"Lag.inversion\(\) must return None or an"):
        rd.control.Voltage(plant, rd.control.PD(1.0, 1.0, [0, 0]))


@pytest.mark.parametrize("held", [None, 3.0, (np.zeros(2), 0.0), (np.zeros(1), "u")])
def test_a_holding_state_that_is_no_pair_of_state_and_input_is_refused(held: Any) -> None:
    plant = rd.actuated(ELBOW, [_lag(holding=lambda self, tau: held), None])
    with pytest.raises(InputError, match=r"Lag.holding\(.*\) must return \(z, u\)"):
        plant.holding([0.3, 0.5])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", r"holds no actuator tables; expected \[default\] or one table per joint"),
        ("# only a comment\n", "holds no actuator tables"),
        ("[default]\nKm = 0.05\n", r"\[theta1\] dc actuator: DCMotor missing 2 required"),
    ],
)
def test_a_motors_file_without_tables_exits_2_instead_of_running_without_motors(
    capsys: Any, tmp_path: Any, text: str, message: str
) -> None:
    from robodyn.cli import main

    spec = tmp_path / "motors.toml"
    spec.write_text(text)
    code = main(["simulate", "elbow", "--duration", "0.01", "--no-progress", "--motors", str(spec)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1, err
    assert re.search(message, err), err


def test_actuator_states_beyond_1e50_are_refused_up_front_not_reported_as_stiff_electrics() -> None:
    motor = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, L=1e-3, gear=50)
    plant = rd.actuated(ELBOW, [motor, None])
    with pytest.raises(InputError, match=r"actuator_state0 must be finite \(magnitude <= 1e\+50"):
        rd.simulate(plant, [0, 0], [0, 0], 0.01, dt=1e-4, actuator_state0=[1e300])
    with pytest.raises(InputError, match=r"of shape \(1,\) or \(2, 1\) .*got NaN, infinity"):
        Z = np.zeros((2, 2))
        rd.simulate_batch(plant, Z, Z, 0.01, dt=1e-4, actuator_state0=[[1e300], [0.0]])


@pytest.mark.parametrize(
    "run",
    [
        lambda: rd.simulate(ELBOW, [0, 0], [0, 0], 0.05, control_dt=0.1),
        lambda: rd.simulate(ELBOW, [0, 0], [0, 0], 0.05, controller=_controller(period=1e9)),
        lambda: rd.simulate_batch(ELBOW, np.zeros((2, 2)), np.zeros((2, 2)), 0.05, control_dt=1.0),
    ],
)
def test_a_control_period_longer_than_the_run_is_refused(run: Any) -> None:
    """It sampled the control once, at t = 0, and held it: an open-loop run, silently."""
    with pytest.raises(InputError, match=r"control period .* is longer than the run \(0.05 s\)"):
        run()
