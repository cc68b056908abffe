"""Garbage into every public function: only a RobodynError (or FileNotFoundError) comes out.

Each public function and method gets arguments drawn from a strategy of wrong things (None,
booleans, strings, bytes, huge ints, NaN, infinity, complex numbers, ragged and deep lists,
dicts, arbitrary objects, arrays of the wrong shape or dtype, stacked blocks, callables returning
nothing). A call may succeed where the garbage happens to be valid, and then its result must be
valid too: no NaN or infinity anywhere in it. A NaN or an infinity in any argument must raise.
Which names must be fed is found by inspection of the public modules and classes.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import os
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import robodyn as rd
import robodyn.actuators.spec
import robodyn.description
from robodyn.actuators import Actuator, Inversion

NAN, INF = float("nan"), float("inf")
GARBAGE = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=6),
    st.binary(max_size=6),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.floats(allow_nan=True, allow_infinity=True),
    st.complex_numbers(),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=7),
    st.lists(st.lists(st.integers(-3, 3), max_size=3), max_size=3),
    st.lists(st.booleans(), min_size=2, max_size=3),
    st.lists(st.text(max_size=2), min_size=1, max_size=3),
    st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
    st.just(object()),
    st.builds(np.array, st.lists(st.floats(allow_nan=True), max_size=7)),
    st.sampled_from(
        [
            np.zeros((2, 3)),
            np.zeros((2, 2, 2)),
            np.array(["a", "b"]),
            np.array([1 + 2j, 3j]),
            np.array([True, False]),
            np.array([1e300, -1e300]),
            np.array([[1.0, 2.0]]),
            np.array([[0.1, NAN], [0.2, 0.3]]),
            np.full((3, 2), 0.1),
            np.zeros((0, 2)),
            np.eye(4),
            np.zeros(0),
            lambda *args: None,
            lambda *args: "tau",
            NAN,
            -1,
            0,
        ]
    ),
)


def stacked(n: int) -> st.SearchStrategy[Any]:
    """Blocks of N rows of n entries (N in 0..3) whose entries are mostly fine numbers and now
    and then NaN, infinity or 1e300, the same as nested lists, blocks one entry too wide, and
    the garbage above."""
    entry = st.one_of(
        st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3), st.sampled_from([NAN, INF, 1e300])
    )
    rows = st.integers(0, 3)
    return st.one_of(
        rows.flatmap(lambda N: arrays(np.float64, (N, n), elements=entry)),
        rows.flatmap(lambda N: arrays(np.float64, (N, n), elements=entry)),
        rows.flatmap(lambda N: arrays(np.float64, (N, n), elements=entry).map(np.ndarray.tolist)),
        rows.flatmap(lambda N: arrays(np.float64, (N, n + 1), elements=entry)),
        GARBAGE,
    )


ACCEPTED = (rd.RobodynError, FileNotFoundError)
EXAMPLES = int(os.environ.get("ROBODYN_GARBAGE_EXAMPLES", "25"))


class Call(NamedTuple):
    """A public callable, how many garbage arguments it takes and the garbage to draw them from."""

    function: Callable[..., Any]
    count: int
    garbage: st.SearchStrategy[Any] = GARBAGE


@pytest.fixture(scope="module", autouse=True)
def _in_a_scratch_folder(tmp_path_factory):
    """Garbage paths that happen to be writable land in a folder of their own."""
    before = os.getcwd()
    os.chdir(tmp_path_factory.mktemp("garbage"))
    yield
    os.chdir(before)


class _TorqueLag(Actuator):
    """A user's actuator: a torque source with a lag, 0.01 tau' = u - tau, that keeps the base's
    defaults for everything else (stored energy by its weight, holding, input power)."""

    state_names = ("tau",)
    input_name = "tau_cmd"
    energy_weights = (0.01,)

    def torque(self, qd: float, z: Any, u: float) -> float:
        return float(z[0])

    def derivative(self, qd: float, z: Any, u: float) -> Any:
        return np.array([(u - z[0]) / 0.01])


class _Memory(rd.control.Controller):
    """A user's sampled controller with one state that keeps the base's defaults (z0 = 0,
    zdot = 0, the Euler update) and a PD output."""

    state_size = 1
    state_names = ["z"]
    period = 0.01

    def output(self, t: Any, q: Any, qd: Any, z: Any, **kwargs: Any) -> Any:
        return rd.control.PD(1.0, 1.0, [0.0, 0.0])(t, q, qd)


_ELBOW = rd.arms.elbow()
_UR5 = rd.load("ur5")
_TRAJ = rd.simulate(_ELBOW, [0.1, 0.2], [0.0, 0.0], 0.02)
_VIEWER = rd.Viewer(_ELBOW, live=False)
_BATCH = rd.simulate_batch(_ELBOW, [[0.1, 0.2]], [[0.0, 0.0]], 0.01)
_DERIVATION = rd.symbolic.derive(_ELBOW)
_LAMBDIFIED = _DERIVATION.lambdify()
_MOTOR = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, L=1e-3, gear=50)
_CYLINDER = rd.actuators.Hydraulic(area=1e-3, volume=1e-4, bulk_modulus=1e9, flow_gain=1e-3)
_PLANT = rd.actuated(_ELBOW, [_MOTOR, None])
_PID = rd.control.PID(_ELBOW, [0.2, 0.1], 5.0, 1.0, 1.0)
_TARGET = _ELBOW.frame_pose([0.3, 0.5])
_ROBUST = rd.control.Robust(_ELBOW, rd.trajectory.sinusoid([0, 0], [1, 1], 0.5), 2.0, 3.0, 1.0)
_SLOTINE = rd.control.SlotineLi(_ELBOW, [0.1, 0.2], 2.0, 3.0, 1.0, projection=True)
_ROBUST_OF_STATE = rd.control.Robust(_ELBOW, [0.1, 0.2], 2.0, 3.0, lambda t, q, qd: 1.0)
_CONTROLLERS: dict[str, Any] = {
    "PD": rd.control.PD(1.0, 1.0, [0.0, 0.0]),
    "PDGravity": rd.control.PDGravity(_ELBOW, 1.0, 1.0, [0.0, 0.0]),
    "ComputedTorque": rd.control.ComputedTorque(_ELBOW, [0.0, 0.0], 1.0, 1.0),
    "PID": _PID,
    "Robust": _ROBUST,
    "PassivityBased": rd.control.PassivityBased(_ELBOW, [0.1, 0.2], 2.0, 3.0),
    "SlotineLi": _SLOTINE,
    "CurrentLoop": rd.control.CurrentLoop(_PLANT, rd.control.PD(1.0, 1.0, [0.0, 0.0]), 20.0, 5.0),
    "Controller": _Memory(),
}
_REFERENCES: dict[str, Any] = {
    "Quintic": rd.trajectory.quintic([0, 0], [1, 1], 1.0),
    "Hold": rd.trajectory.hold([0.1, 0.2]),
    "Sinusoid": rd.trajectory.sinusoid([0, 0], [1, 1], 1.0),
    "ViaPoints": rd.trajectory.via_points([0.0, 1.0], [[0, 0], [1, 1]]),
    "PoseQuintic": rd.trajectory.pose_quintic(_TARGET, _ELBOW.frame_pose([0.4, 0.6]), 1.0),
}


#: Methods whose every argument is a joint vector (or stacked rows of them), with their count.
_ROW_METHODS = (
    ("M", 1),
    ("V", 2),
    ("C", 2),
    ("G", 1),
    ("F", 1),
    ("inverse_dynamics", 3),
    ("forward_dynamics", 3),
    ("kinetic_energy", 2),
    ("potential_energy", 1),
    ("momentum", 2),
    ("hamiltonian", 2),
    ("hamiltonian_dynamics", 3),
    ("regressor", 3),
    ("reference_regressor", 4),
    ("to_pinocchio", 1),
    ("from_pinocchio", 1),
)


def _arm_calls(arm: rd.Manipulator | Any, owner: str, variant: str = "") -> dict[str, Call]:
    """The dynamics, kinematics and variants of a Manipulator or a Plant, one garbage argument
    per positional parameter; ``(stacked)`` forms draw blocks of rows of the arm's width."""
    rows = stacked(arm.n)
    suffix = f"({variant})" if variant else ""
    calls = {
        f"{owner}.{method}{suffix}": Call(getattr(arm, method), count)
        for method, count in (
            *_ROW_METHODS,
            ("linearize", 3),
            ("state_space", 1),
            ("frame_index", 1),
            ("frame_pose", 2),
            ("jacobian", 2),
            ("jacobian_dot_qd", 3),
            ("manipulability", 3),
            ("task_axes", 1),
            ("task_space", 4),
            ("inverse_kinematics", 3),
            ("with_payload", 3),
            ("locked", 1),
            ("acceleration_function", 1),
        )
        if hasattr(arm, method)  # a plant's state is [q, qd, z]: Plant.dynamics
    }
    calls[f"{owner}.with_joint_dynamics{suffix}"] = Call(
        lambda a, d, f: arm.with_joint_dynamics(armature=a, damping=d, friction=f), 3
    )
    calls[f"{owner}.task_space(expressed_in){suffix}"] = Call(
        lambda T: arm.task_space([0.3] * arm.n, [0] * arm.n, expressed_in=T), 1
    )
    calls[f"{owner}.inverse_kinematics(options){suffix}"] = Call(
        lambda tol, it, r: arm.inverse_kinematics(
            arm.frame_pose([0.3] * arm.n), tolerance=tol, max_iterations=it, restarts=r
        ),
        3,
    )
    if variant:
        return calls
    for method, count in (
        *_ROW_METHODS,
        ("frame_pose", 1),
        ("jacobian", 1),
        ("jacobian_dot_qd", 2),
        ("manipulability", 1),
        ("linearize", 1),
        ("task_space", 2),
    ):
        if hasattr(arm, method):
            calls[f"{owner}.{method}(stacked)"] = Call(getattr(arm, method), count, rows)
    if hasattr(arm, "state_space"):
        calls[f"{owner}.state_space(stacked)"] = Call(arm.state_space, 1, stacked(2 * arm.n))
    calls[f"{owner}.inverse_kinematics(stacked)"] = Call(
        lambda T, Q0: arm.inverse_kinematics(T, Q0),
        2,
        st.one_of(st.just(np.stack([arm.frame_pose([0.3] * arm.n)] * 2)), rows),
    )
    calls[f"{owner}.acceleration_function()"] = Call(arm.acceleration_function(), 3)
    return calls


def _plant_calls() -> dict[str, Call]:
    """What a plant adds to the arm's members: its state, inputs and actuators."""
    rows = stacked(_PLANT.n)
    calls = _arm_calls(_PLANT, "Plant")
    for method, count in (
        ("dynamics", 2),
        ("energy", 1),
        ("power", 2),
        ("holding", 1),
        ("actuator_energy", 1),
        ("actuator_energies", 1),
        ("actuator_torques", 3),
        ("actuator_derivative", 3),
        ("joint_torques", 3),
        ("joint_torques_of", 3),
        ("motor_currents", 3),
    ):
        calls[f"Plant.{method}"] = Call(getattr(_PLANT, method), count)
    calls["Plant.linearize"] = Call(lambda q, qd, u, z: _PLANT.linearize(q, qd, u, z0=z), 4)
    calls["Plant.energy(stacked)"] = Call(_PLANT.energy, 1, stacked(2 * _PLANT.n + 1))
    calls["Plant.motor_currents(stacked)"] = Call(_PLANT.motor_currents, 3, rows)
    return calls


def _controller_calls() -> dict[str, Call]:
    """Controllers: built from garbage, and each one's protocol fed garbage states."""
    calls = {
        "control.PD": Call(rd.control.PD, 3),
        "control.PDGravity": Call(lambda *a: rd.control.PDGravity(_ELBOW, *a), 3),
        "control.ComputedTorque": Call(lambda *a: rd.control.ComputedTorque(_ELBOW, *a), 3),
        "control.PID": Call(lambda *a: rd.control.PID(_ELBOW, *a[:4], integral_limit=a[4]), 5),
        "control.PID(period)": Call(
            lambda p: rd.control.PID(_ELBOW, [0, 0], 1.0, 1.0, 1.0, period=p), 1
        ),
        "control.PID(arm)": Call(lambda a: rd.control.PID(a, [0, 0], 1.0, 1.0, 1.0), 1),
        "control.TaskSpaceComputedTorque": Call(
            lambda *a: rd.control.TaskSpaceComputedTorque(_ELBOW, *a), 5
        ),
        "control.TaskSpacePD": Call(lambda *a: rd.control.TaskSpacePD(_ELBOW, *a), 5),
        "control.Voltage": Call(rd.control.Voltage, 2),
        "control.CurrentLoop": Call(lambda *a: rd.control.CurrentLoop(_PLANT, *a), 3),
        "control.CurrentLoop(plant)": Call(
            lambda p: rd.control.CurrentLoop(p, _CONTROLLERS["PD"]), 1
        ),
        "control.demo_controller": Call(lambda *a: rd.control.demo_controller(_ELBOW, *a), 4),
        "control.demo_controller(arm)": Call(
            lambda a: rd.control.demo_controller(a, "pd", [0, 0], [1, 1], 1.0), 1
        ),
    }
    for name, controller in _CONTROLLERS.items():
        calls[f"{name}.__call__"] = Call(controller, 3)
        calls[f"{name}.initial_state"] = Call(controller.initial_state, 2)
        for method in ("output", "derivative", "update", "evaluate"):
            calls[f"{name}.{method}"] = Call(getattr(controller, method), 4)
    calls["PID.error"] = Call(_PID.error, 3)
    calls["control.PassivityBased"] = Call(lambda *a: rd.control.PassivityBased(_ELBOW, *a), 3)
    calls["control.PassivityBased(arm)"] = Call(
        lambda a: rd.control.PassivityBased(a, [0, 0], 1.0, 1.0), 1
    )
    calls["PassivityBased.lyapunov"] = Call(_CONTROLLERS["PassivityBased"].lyapunov, 5)
    calls["control.SlotineLi"] = Call(
        lambda *a: rd.control.SlotineLi(_ELBOW, *a[:5], projection=a[5]), 6
    )
    calls["control.SlotineLi(arm)"] = Call(
        lambda a: rd.control.SlotineLi(a, [0, 0], 1.0, 1.0, 1.0), 1
    )
    calls["SlotineLi.evaluate"] = Call(_SLOTINE.evaluate, 4)
    calls["SlotineLi.lyapunov"] = Call(_SLOTINE.lyapunov, 5)
    calls["SlotineLi.consistent"] = Call(_SLOTINE.consistent, 1)
    calls["SlotineLi.payload_mass"] = Call(_SLOTINE.payload_mass, 1)
    calls["control.Robust"] = Call(
        lambda *a: rd.control.Robust(_ELBOW, *a[:4], boundary_layer=a[4]), 5
    )
    calls["control.Robust(arm)"] = Call(lambda a: rd.control.Robust(a, [0, 0], 1.0, 1.0, 1.0), 1)
    calls["Robust.references"] = Call(_ROBUST.references, 3)
    calls["Robust.lyapunov"] = Call(_ROBUST.lyapunov, 5)
    calls["Robust.ultimate_bound"] = Call(
        lambda p, r: _ROBUST_OF_STATE.ultimate_bound(p, rho=r, samples=5), 2
    )
    calls["Robust.check"] = Call(_ROBUST.check, 2)
    calls["Robust.check(run)"] = Call(lambda tr: _ROBUST.check(tr, _ELBOW), 1)
    calls["Robust.bound_from"] = Call(
        lambda s, x: rd.control.Robust.bound_from(
            _ELBOW, _ELBOW, speed=s, acceleration=x, samples=5
        ),
        2,
    )
    calls["Robust.bound_from(arms)"] = Call(
        lambda a, b: rd.control.Robust.bound_from(a, b, speed=1.0, acceleration=1.0, samples=5), 2
    )
    voltage = rd.control.Voltage(_PLANT, _CONTROLLERS["PD"])
    calls["Voltage.__call__"] = Call(voltage, 3)
    calls["Voltage.torques"] = Call(voltage.torques, 3)
    calls["Voltage.current_reference"] = Call(voltage.current_reference, 1)
    remembering = rd.control.Voltage(_PLANT, _SLOTINE)  # forwards the law's memory
    for method, count in [("output", 4), ("derivative", 4), ("update", 4), ("evaluate", 4)]:
        calls[f"Voltage.{method}"] = Call(getattr(remembering, method), count)
    calls["Voltage.initial_state"] = Call(remembering.initial_state, 2)
    for kind in ("TaskSpaceComputedTorque", "TaskSpacePD"):
        reference = rd.trajectory.pose_quintic(_TARGET, _ELBOW.frame_pose([0.4, 0.6]), 1.0)
        controller = getattr(rd.control, kind)(_ELBOW, reference, 10.0, 5.0)
        calls[f"{kind}.__call__"] = Call(controller, 3)
        calls[f"{kind}.initial_state"] = Call(controller.initial_state, 2)
        for method in ("output", "derivative", "update", "evaluate"):
            calls[f"{kind}.{method}"] = Call(getattr(controller, method), 4)
    return calls


def _actuator_calls() -> dict[str, Call]:
    """Actuators: built from garbage, and each one's protocol fed garbage."""
    calls = {
        "actuators.DCMotor": Call(rd.actuators.DCMotor, 9),
        "actuators.Hydraulic": Call(rd.actuators.Hydraulic, 8),
        "actuators.Inversion": Call(Inversion, 5),
        "actuators.Plant": Call(rd.actuators.Plant, 2),
        "actuated": Call(rd.actuated, 2),
        "actuated(actuators)": Call(lambda a: rd.actuated(_ELBOW, a), 1),
        "actuated(user actuator)": Call(lambda a: rd.actuated(a, [_TorqueLag(), None]), 1),
        "actuators.spec.load_spec": Call(lambda p: robodyn.actuators.spec.load_spec(p, ["a"]), 1),
    }
    for name, actuator in (
        ("DCMotor", _MOTOR),
        ("Hydraulic", _CYLINDER),
        ("Actuator", _TorqueLag()),
    ):
        for method, count in (
            ("torque", 3),
            ("derivative", 3),
            ("current", 3),
            ("power_loss", 3),
            ("input_power", 3),
            ("stored_energy", 1),
            ("holding", 1),
        ):
            calls[f"{name}.{method}"] = Call(getattr(actuator, method), count)
    calls["DCMotor.voltage"] = Call(_MOTOR.voltage, 1)
    calls["Hydraulic.natural_frequency"] = Call(_CYLINDER.natural_frequency, 1)
    calls["Hydraulic.opening"] = Call(_CYLINDER.opening, 2)
    return calls


def _simulation_calls() -> dict[str, Call]:
    """Runs, batches and the records they make."""
    pd = _CONTROLLERS["PD"]
    return {
        "simulate": Call(lambda *a: rd.simulate(_ELBOW, *a), 6),
        "simulate(method, rtol, atol)": Call(
            lambda m, r, a: rd.simulate(_ELBOW, [0, 0], [0, 0], 0.01, method=m, rtol=r, atol=a),
            3,
        ),
        "simulate(disturbance)": Call(
            lambda d: rd.simulate(_ELBOW, [0, 0], [0, 0], 0.01, disturbance=d), 1
        ),
        "simulate(arm)": Call(lambda a: rd.simulate(a, [0, 0], [0, 0], 0.01), 1),
        "simulate(plant)": Call(lambda *a: rd.simulate(_PLANT, *a), 4),
        "simulate(actuator_state0)": Call(
            lambda z: rd.simulate(_PLANT, [0, 0], [0, 0], 0.01, actuator_state0=z), 1
        ),
        "simulate(controller with memory)": Call(
            lambda q0, qd0, d, cdt: rd.simulate(_ELBOW, q0, qd0, d, 1e-3, _PID, cdt), 4
        ),
        "simulate(sampled controller)": Call(
            lambda q0, m: rd.simulate(_ELBOW, q0, [0, 0], 0.02, controller=_Memory(), method=m),
            2,
        ),
        "simulate(current loop)": Call(
            lambda q0, z: rd.simulate(
                _PLANT, q0, [0, 0], 0.01, controller=_CONTROLLERS["CurrentLoop"], actuator_state0=z
            ),
            2,
        ),
        "simulate_batch": Call(lambda *a: rd.simulate_batch(_ELBOW, *a), 6),
        "Limits": Call(rd.Limits, 5),
        "Limits.from_arm": Call(rd.Limits.from_arm, 2),
        "Limits.check": Call(lambda n, p: rd.Limits(upper=[1.0, 2.0]).check(n, p), 2),
        "Limits.velocities": Call(lambda n: rd.Limits(velocity=[1.0, 2.0]).velocities(n), 1),
        "simulate(limits)": Call(
            lambda q0, qd0, lim: rd.simulate(_ELBOW, q0, qd0, 0.01, limits=lim), 3
        ),
        "Sensor": Call(rd.Sensor, 4),
        "Sensor.quantize": Call(rd.Sensor(resolution=1e-3).quantize, 1),
        "Sensor.reading": Call(rd.Sensor(noise=0.1).reading, 4),
        "Sensor.row": Call(rd.Sensor(noise=0.1).row, 1),
        "simulate(compiled)": Call(
            lambda x: rd.simulate(_ELBOW, [0.1, 0.2], [0.0, 0.0], 0.01, compiled=x), 1
        ),
        "simulate(sensor)": Call(
            lambda q0, cdt, sensor: rd.simulate(
                _ELBOW,
                q0,
                [0, 0],
                0.01,
                controller=_CONTROLLERS["PD"],
                control_dt=cdt,
                sensor=sensor,
            ),
            3,
        ),
        "simulate_batch(stacked)": Call(
            lambda Q0, QD0: rd.simulate_batch(_ELBOW, Q0, QD0, 0.01), 2, stacked(2)
        ),
        "simulate_batch(plant)": Call(
            lambda Q0, QD0, Z0, d: rd.simulate_batch(
                _PLANT, Q0, QD0, 0.01, actuator_state0=Z0, disturbance=d
            ),
            4,
        ),
        "simulate_batch(plant, stacked)": Call(
            lambda Q0, Z0: (
                rd.simulate_batch(
                    _PLANT, Q0, np.zeros((len(np.atleast_2d(Q0)), 2)), 0.01, actuator_state0=Z0
                )
                if isinstance(Q0, np.ndarray) and Q0.ndim == 2
                else rd.simulate_batch(_PLANT, Q0, Q0, 0.01, actuator_state0=Z0)
            ),
            2,
            stacked(2),
        ),
        "simulate_batch(controller with memory)": Call(
            lambda c, z: rd.simulate_batch(
                _PLANT, [[0.1, 0.2]], [[0, 0]], 0.01, controller=c, actuator_state0=z
            ),
            2,
            st.one_of(st.sampled_from([_CONTROLLERS["CurrentLoop"], pd, _Memory()]), GARBAGE),
        ),
        "simulate_batch(disturbance)": Call(
            lambda d: rd.simulate_batch(_ELBOW, [[0, 0]], [[0, 0]], 0.01, disturbance=d), 1
        ),
        "Trajectory.load": Call(rd.Trajectory.load, 1),
        "Trajectory.save": Call(_TRAJ.save, 1),
        "Trajectory.to_csv": Call(_TRAJ.to_csv, 1),
        "Trajectory.plot": Call(_TRAJ.plot, 1),
        "Trajectory.plot(reference, currents)": Call(
            lambda r, c: _TRAJ.plot("run.png", reference=r, currents=c), 2
        ),
        "BatchTrajectory.load": Call(rd.BatchTrajectory.load, 1),
        "BatchTrajectory.save": Call(_BATCH.save, 1),
        "BatchTrajectory[b]": Call(lambda b: _BATCH[b], 1),
        "BatchTrajectory.plot": Call(_BATCH.plot, 1),
        "BatchTrajectory.plot(spread)": Call(lambda s: _BATCH.plot(spread=s), 1),
        "Trajectory": Call(rd.Trajectory, 6),
        "BatchTrajectory": Call(rd.BatchTrajectory, 7),
    }


def _symbolic_calls() -> dict[str, Call]:
    """Derivations, their numbers and their code."""
    calls = {
        "symbolic.derive": Call(rd.symbolic.derive, 3),
        "symbolic.derive(simplify, symbols)": Call(
            lambda s, y: rd.symbolic.derive(_ELBOW, s, y), 2
        ),
        "symbolic.textbook": Call(rd.symbolic.textbook, 1),
        "symbolic.substitute": Call(lambda d, m: rd.symbolic.substitute(d, m1=m), 2),
        "symbolic.substitute(values)": Call(
            lambda m, g: rd.symbolic.substitute(rd.symbolic.textbook("polar"), m=m, g=g), 2
        ),
        "symbolic.errata": Call(rd.symbolic.errata, 1),
        "Derivation.check": Call(_DERIVATION.check, 3),
        "Derivation.to_python": Call(_DERIVATION.to_python, 1),
        "Derivation.to_c": Call(_DERIVATION.to_c, 1),
    }
    for method, count in (("M", 1), ("V", 2), ("C", 2), ("G", 1)):
        calls[f"LambdifiedDynamics.{method}"] = Call(getattr(_LAMBDIFIED, method), count)
    return calls


def _fast() -> rd.Compiled:
    """The elbow arm compiled once (rd.compile caches its code)."""
    global _FAST
    if _FAST is None:
        _FAST = rd.compile(_ELBOW)
    return _FAST


_FAST: rd.Compiled | None = None


def _calls() -> dict[str, Call]:
    """name -> Call: 'module.function', 'Class.method', and '(variant)' forms of either."""
    calls: dict[str, Call] = {
        "load": Call(rd.load, 1),
        "load(gravity)": Call(lambda x: rd.load("elbow", gravity=x), 1),
        "load(validate_inertia)": Call(lambda x: rd.load("elbow", validate_inertia=x), 1),
        "from_urdf_string": Call(rd.from_urdf_string, 1),
        "from_urdf_string(name)": Call(lambda x: rd.from_urdf_string(_ELBOW.urdf, name=x), 1),
        "Manipulator": Call(rd.Manipulator, 1),
        "compile": Call(rd.compile, 1),
        "Compiled": Call(rd.Compiled, 1),
        "Compiled.M": Call(_fast().M, 1),
        "Compiled.V": Call(_fast().V, 2),
        "Compiled.G": Call(_fast().G, 1),
        "Compiled.inverse_dynamics": Call(_fast().inverse_dynamics, 3),
        "Compiled.forward_dynamics": Call(_fast().forward_dynamics, 3),
        "Compiled.linearize": Call(_fast().linearize, 3),
        "Manipulator(options)": Call(
            lambda *a: rd.Manipulator(_ELBOW.urdf, name=a[0], gravity=a[1], package_dirs=a[2]), 3
        ),
        "Manipulator.from_description": Call(rd.Manipulator.from_description, 1),
        "Plant.from_description": Call(rd.actuators.Plant.from_description, 1),
        "Manipulator.from_description(fields)": Call(
            lambda g, a, p: rd.Manipulator.from_description(
                dataclasses.replace(_ELBOW.description, gravity=g, armature=a, payloads=p)
            ),
            3,
        ),
        "description.ArmDescription": Call(robodyn.description.ArmDescription, 9),
        "description.Payload": Call(robodyn.description.Payload, 3),
        "arms.polar": Call(rd.arms.polar, 2),
        "arms.elbow": Call(rd.arms.elbow, 5),
        "arms.cylindrical": Call(rd.arms.cylindrical, 4),
        "arms.elbow(damping, friction)": Call(lambda d, f: rd.arms.elbow(damping=d, friction=f), 2),
        "arms.polar_urdf": Call(rd.arms.polar_urdf, 1),
        "arms.elbow_urdf": Call(rd.arms.elbow_urdf, 4),
        "arms.cylindrical_urdf": Call(rd.arms.cylindrical_urdf, 3),
        "arms.default_urdf": Call(rd.arms.default_urdf, 1),
        "arms.write_models": Call(rd.arms.write_models, 1),
        "check_properties": Call(lambda s, seed: rd.check_properties(_ELBOW, s, seed), 2),
        "check_properties(arm)": Call(lambda a: rd.check_properties(a, 2), 1),
        "check_properties(progress)": Call(
            lambda p: rd.check_properties(_ELBOW, 2, 0, progress=p), 1
        ),
        "identify": Call(lambda *a: rd.identify(_ELBOW, *a), 5),
        "identify(arm)": Call(lambda a: rd.identify(a, *np.zeros((4, 3, 2))), 1),
        "trajectory.quintic": Call(rd.trajectory.quintic, 3),
        "trajectory.hold": Call(rd.trajectory.hold, 1),
        "trajectory.sinusoid": Call(rd.trajectory.sinusoid, 4),
        "trajectory.via_points": Call(rd.trajectory.via_points, 2),
        "trajectory.pose_quintic": Call(rd.trajectory.pose_quintic, 3),
        "trajectory.default_goal": Call(rd.trajectory.default_goal, 1),
        "TaskSpace.force": Call(_ELBOW.task_space([0.3, 0.5], [0, 0]).force, 1),
        "TaskSpace.torque": Call(_ELBOW.task_space([0.3, 0.5], [0, 0]).torque, 1),
        "set_threads": Call(lambda k: rd.set_threads(k) and rd.set_threads(1), 1),
        "sweep": Call(lambda f, g, c: rd.sweep(f, g, client=5, chunk=c), 3),
        "sweep(progress)": Call(lambda g, p: rd.sweep(lambda **k: {}, g, progress=p), 2),
        "Viewer": Call(lambda a: rd.Viewer(a, live=False), 1),
        "Viewer(url)": Call(lambda u: rd.Viewer(_ELBOW, url=u if u is not None else "x"), 1),
        "Viewer(port)": Call(lambda p: rd.Viewer(_ELBOW, port=p) if p is not None else None, 1),
        "Viewer.show": Call(_VIEWER.show, 1),
        "Viewer.play": Call(lambda s: _VIEWER.play(_TRAJ, speed=s), 1),
        "Viewer.play(traj)": Call(_VIEWER.play, 1),
        "Viewer.animate": Call(_VIEWER.animate, 2),
        "Viewer.draw_path": Call(_VIEWER.draw_path, 3),
        "Viewer.draw_trail": Call(_VIEWER.draw_trail, 1),
        "Viewer.show_frames": Call(_VIEWER.show_frames, 2),
        "Viewer.save_html": Call(lambda p, s: _VIEWER.save_html(p, _TRAJ, speed=s), 2),
        "Viewer.save_html(traj)": Call(lambda t: _VIEWER.save_html("page.html", t), 1),
        "Viewer.save_html(options)": Call(
            lambda t, f: _VIEWER.save_html("page.html", _TRAJ, trail=t, frames=f), 2
        ),
    }
    for name, reference in _REFERENCES.items():
        kind = getattr(rd.trajectory, name)
        calls[f"trajectory.{name}"] = Call(kind, len(inspect.signature(kind).parameters))
        calls[f"{name}.__call__"] = Call(reference, 1)
    calls.update(_arm_calls(_ELBOW, "Manipulator"))
    calls.update(_arm_calls(_UR5, "Manipulator", "ur5"))
    for part in (
        _plant_calls,
        _controller_calls,
        _actuator_calls,
        _simulation_calls,
        _symbolic_calls,
    ):
        calls.update(part())
    return calls


CALLS = _calls()

# Calls that may succeed although an argument holds NaN or infinity, each with its reason.
IGNORES_NON_FINITE: dict[str, str] = {}

# Faults this test finds that are not fixed yet (see the report of issue 16): each must fail,
# not strict: garbage is drawn at random, and a rare fault may not show in one run.
KNOWN_FAULTS: dict[str, str] = {}


def _non_finite(value: Any, depth: int = 0) -> bool:
    """Whether a garbage argument holds NaN or infinity anywhere (numbers, arrays, lists, dict
    values)."""
    if depth > 6 or isinstance(value, (bool, np.bool_, str, bytes)):
        return False
    if isinstance(value, (float, complex, np.floating, np.complexfloating)):
        return not np.isfinite(value)
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fc":
            return not bool(np.isfinite(value).all())
        return value.dtype.kind == "O" and any(_non_finite(v, depth + 1) for v in value.flat)
    if isinstance(value, (list, tuple)):
        return any(_non_finite(v, depth + 1) for v in value)
    if isinstance(value, dict):
        return any(_non_finite(v, depth + 1) for v in value.values())
    return False


def _check_finite(value: Any, where: str, seen: set[int], depth: int = 0) -> None:
    """Fail on NaN or infinity anywhere in a result: numbers, arrays, containers, dataclasses,
    robodyn objects' public attributes; an arm's parameters and M, G at q = 0; a reference at
    its start and end."""
    if depth > 5 or id(value) in seen or value is None:
        return
    seen.add(id(value))
    if isinstance(value, (bool, np.bool_, int, np.integer, str, bytes, Path)):
        return
    if isinstance(value, (float, complex, np.floating, np.complexfloating)):
        assert np.isfinite(value), f"{where} is {value}"
        return
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fc":
            assert np.isfinite(value).all(), f"{where} holds non-finite entries: {value}"
        elif value.dtype.kind == "O":
            for i, v in enumerate(value.flat):
                _check_finite(v, f"{where}.flat[{i}]", seen, depth + 1)
        return
    if isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _check_finite(v, f"{where}[{i}]", seen, depth + 1)
        return
    if isinstance(value, dict):
        for k, v in value.items():
            _check_finite(v, f"{where}[{k!r}]", seen, depth + 1)
        return
    if not type(value).__module__.startswith("robodyn"):
        return
    if dataclasses.is_dataclass(value):
        for f in dataclasses.fields(value):
            _check_finite(getattr(value, f.name), f"{where}.{f.name}", seen, depth + 1)
    for name, v in vars(value).items() if hasattr(value, "__dict__") else ():
        if not name.startswith("_") and not (name == "duration" and v == math.inf):
            _check_finite(v, f"{where}.{name}", seen, depth + 1)  # a periodic one lasts for ever
    if isinstance(value, (rd.Manipulator, rd.actuators.Plant)):
        zero = np.zeros(value.n)
        _check_finite(value.parameters(), f"{where}.parameters()", seen, depth + 1)
        _check_finite(value.M(zero), f"{where}.M(0)", seen, depth + 1)
        _check_finite(value.G(zero), f"{where}.G(0)", seen, depth + 1)
    if type(value).__module__ == "robodyn.trajectory" and callable(value):
        duration = min(getattr(value, "duration", 1.0), 1.0)
        for t in (0.0, 0.5 * duration, duration):
            _check_finite(value(t), f"{where}({t})", seen, depth + 1)


def _nan_probes(count: int) -> list[list[Any]]:
    """Arguments tried on every call besides the drawn ones: valid-looking 2-vectors (the
    elbow's width) and the same with a NaN, and all NaN."""
    return [[[0.1, 0.2]] * count, [[0.1, NAN]] * count, [NAN] * count]


def feed_garbage(name: str, call: Call, examples: int = EXAMPLES) -> None:
    """Draw garbage arguments for ``call``: each call raises a RobodynError (or
    FileNotFoundError) or returns a finite result, and raises when an argument is non-finite."""

    def check(arguments: list[Any]) -> None:
        try:
            result = call.function(*arguments)
        except ACCEPTED:
            return
        assert not any(map(_non_finite, arguments)) or name in IGNORES_NON_FINITE, (
            f"{name} accepted a NaN or infinity in {arguments!r}: it returned {result!r}"
        )
        _check_finite(result, f"{name}(...)", set())

    strategy = given(st.lists(call.garbage, min_size=call.count, max_size=call.count))(check)
    for probe in _nan_probes(call.count):
        strategy = example(probe)(strategy)
    settings(
        max_examples=examples,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
        database=None,
    )(strategy)()


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(n, marks=pytest.mark.xfail(reason=KNOWN_FAULTS[n], strict=False))
        if n in KNOWN_FAULTS
        else n
        for n in sorted(CALLS)
    ],
)
def test_garbage_gives_a_robodyn_error_or_a_finite_result(name):
    feed_garbage(name, CALLS[name])


def _g_returning_nan(q: Any) -> Any:
    return _ELBOW.G(q) * NAN


def _pd_passing_nan(t: Any, q: Any, qd: Any) -> Any:
    rd.control.PD(1.0, 1.0, [0, 0])(0.0, [0.0, 0.0], [0.0, 0.0])  # its checks, then no more
    return 1.0 * (np.zeros(2) - np.asarray(q, dtype=float)) - np.asarray(qd, dtype=float)


def _g_ignoring_its_argument(q: Any) -> Any:
    return _ELBOW.G([0.1, 0.2])


@pytest.mark.parametrize(
    "broken",
    [Call(_g_returning_nan, 1), Call(_pd_passing_nan, 3), Call(_g_ignoring_its_argument, 1)],
    ids=["G returning NaN", "PD passing NaN through", "G ignoring its argument"],
)
def test_the_garbage_check_fails_on_a_call_that_returns_nan_or_ignores_a_nan(broken):
    with pytest.raises(AssertionError, match="non-finite|NaN or infinity|is nan"):
        feed_garbage("broken", broken, examples=1)


def test_the_garbage_check_fails_when_the_real_g_returns_nan(monkeypatch):
    G = _ELBOW.G
    monkeypatch.setattr(_ELBOW, "G", lambda q: G(q) * NAN, raising=False)
    with pytest.raises(AssertionError, match="non-finite"):
        feed_garbage("Manipulator.G", Call(_ELBOW.G, 1), examples=1)


# Public callables fed no garbage, each with its reason.
NOT_FED = {
    # take no arguments (their results are checked where they are used)
    "available": "no arguments",
    "Manipulator.create_data": "no arguments",
    "Manipulator.parameters": "no arguments",
    "Manipulator.parameter_names": "no arguments",
    "Plant.create_data": "no arguments",
    "Plant.parameters": "no arguments",
    "Plant.parameter_names": "no arguments",
    "Plant.linear_actuators": "no arguments",
    "Plant.drive": "no arguments",
    "Manipulator.drive": "no arguments",
    "TaskSpace.kinetic_energy": "no arguments",
    "Viewer.close": "no arguments",
    "Viewer.transforms": "no arguments",
    "Derivation.lambdify": "no arguments",
    "Derivation.latex": "no arguments",
    "Derivation.numeric_forms": "no arguments",
    "PropertyReport.to_dict": "no arguments",
    "PropertyReport.to_json": "no arguments",
    "PropertyCheck.to_dict": "no arguments",
    "DCMotor.inversion": "no arguments",
    "DCMotor.electrical_time_constant": "no arguments",
    "Hydraulic.inversion": "no arguments",
    "Hydraulic.electrical_time_constant": "no arguments",
    "Actuator.inversion": "no arguments",
    "Actuator.electrical_time_constant": "no arguments",
    # bases whose constructor takes nothing: their defaults are fed through a user's subclass
    "control.Controller": "no arguments",
    "actuators.Actuator": "no arguments",
    # records robodyn builds from checked values and hands out, never built by a user
    "TaskSpace": "a record that task_space builds",
    "Identification": "a record that identify builds",
    "PropertyCheck": "a record that check_properties builds",
    "PropertyReport": "a record that check_properties builds",
    "symbolic.Derivation": "a record that derive builds",
    "symbolic.Erratum": "a record that errata builds",
    "symbolic.LambdifiedDynamics": "built by Derivation.lambdify from sympy forms",
}


def _public_callables() -> set[str]:
    """Every public callable, found by inspection: the functions and classes of rd.__all__,
    rd.control, rd.actuators, rd.symbolic, rd.trajectory, rd.arms and rd.description (each
    object under its first name), and every public method (and __call__) of each class."""
    modules = {
        "": (rd, rd.__all__),
        "control.": (rd.control, rd.control.__all__),
        "actuators.": (rd.actuators, rd.actuators.__all__),
        "symbolic.": (rd.symbolic, rd.symbolic.__all__),
    }
    for prefix, module in (
        ("trajectory.", rd.trajectory),
        ("arms.", rd.arms),
        ("description.", robodyn.description),
    ):
        defined = [
            k
            for k, v in vars(module).items()
            if not k.startswith("_") and getattr(v, "__module__", None) == module.__name__
        ]
        modules[prefix] = (module, defined)
    names, seen, classes = set(), set(), []
    for prefix, (module, public) in modules.items():
        for attribute in public:
            value = getattr(module, attribute)
            # a module is no call, but rd.sweep is the callable module robodyn.sweep
            module_only = isinstance(value, types.ModuleType) and value is not rd.sweep
            if module_only or not callable(value) or id(value) in seen:
                continue
            seen.add(id(value))
            if isinstance(value, type) and issubclass(value, BaseException):
                continue  # errors: any message makes one
            names.add(prefix + attribute)
            if isinstance(value, type):
                classes.append(value)
    for cls in classes:
        for attribute in dir(cls):
            static = inspect.getattr_static(cls, attribute)
            own = attribute == "__call__" and any("__call__" in vars(c) for c in cls.__mro__[:-1])
            if (not attribute.startswith("_") or own) and (
                inspect.isfunction(static) or isinstance(static, (classmethod, staticmethod))
            ):
                names.add(f"{cls.__name__}.{attribute}")
    return names


def test_every_public_callable_is_fed_garbage():
    """Each public callable appears in CALLS under its exact name (variants add '(...)')."""
    public = _public_callables()
    missing = public - set(CALLS) - set(NOT_FED)
    assert not missing, sorted(missing)
    stale = (set(NOT_FED) - public) | (set(NOT_FED) & set(CALLS))
    assert not stale, sorted(stale)
