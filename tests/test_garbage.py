"""Garbage into every public function: only a RobodynError (or FileNotFoundError) comes out.

Each public function and method gets arguments drawn from a strategy of wrong things (None,
booleans, strings, bytes, huge ints, NaN, infinity, complex numbers, ragged and deep lists,
dicts, arbitrary objects, arrays of the wrong shape or dtype, callables returning nothing). A
call may succeed where the garbage happens to be valid; it may never raise anything else.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import robodyn as rd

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
            np.zeros(0),
            lambda *args: None,
            lambda *args: "tau",
            float("nan"),
            -1,
            0,
        ]
    ),
)
ACCEPTED = (rd.RobodynError, FileNotFoundError)
EXAMPLES = int(os.environ.get("ROBODYN_GARBAGE_EXAMPLES", "25"))


@pytest.fixture(scope="module", autouse=True)
def _in_a_scratch_folder(tmp_path_factory):
    """Garbage paths that happen to be writable land in a folder of their own."""
    before = os.getcwd()
    os.chdir(tmp_path_factory.mktemp("garbage"))
    yield
    os.chdir(before)


_ELBOW = rd.arms.elbow()
_UR5 = rd.load("ur5")
_TRAJ = rd.simulate(_ELBOW, [0.1, 0.2], [0.0, 0.0], 0.02)
_VIEWER = rd.Viewer(_ELBOW, live=False)
_BATCH = rd.simulate_batch(_ELBOW, [[0.1, 0.2]], [[0.0, 0.0]], 0.01)
_LAMBDIFIED = rd.symbolic.derive(_ELBOW).lambdify()
_PLANT = rd.actuated(_ELBOW, [rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, L=1e-3, gear=50), None])


def _calls() -> dict[str, tuple[Callable[..., Any], int]]:
    """name -> (callable, how many garbage arguments it takes)."""
    calls: dict[str, tuple[Callable[..., Any], int]] = {
        "load": (rd.load, 1),
        "load(gravity)": (lambda x: rd.load("elbow", gravity=x), 1),
        "load(validate_inertia)": (lambda x: rd.load("elbow", validate_inertia=x), 1),
        "from_urdf_string": (rd.from_urdf_string, 1),
        "from_urdf_string(name)": (lambda x: rd.from_urdf_string(_ELBOW.urdf, name=x), 1),
        "arms.polar": (rd.arms.polar, 2),
        "arms.elbow": (rd.arms.elbow, 5),
        "arms.cylindrical": (rd.arms.cylindrical, 4),
        "arms.elbow(damping, friction)": (
            lambda d, f: rd.arms.elbow(damping=d, friction=f),
            2,
        ),
        "check_properties": (lambda s, seed: rd.check_properties(_ELBOW, s, seed), 2),
        "check_properties(arm)": (lambda a: rd.check_properties(a, 2), 1),
        "identify": (lambda *a: rd.identify(_ELBOW, *a), 5),
        "simulate": (lambda *a: rd.simulate(_ELBOW, *a), 6),
        "simulate(method, rtol, atol)": (
            lambda m, r, a: rd.simulate(_ELBOW, [0, 0], [0, 0], 0.01, method=m, rtol=r, atol=a),
            3,
        ),
        "simulate(disturbance)": (
            lambda d: rd.simulate(_ELBOW, [0, 0], [0, 0], 0.01, disturbance=d),
            1,
        ),
        "simulate(arm)": (lambda a: rd.simulate(a, [0, 0], [0, 0], 0.01), 1),
        "trajectory.quintic": (rd.trajectory.quintic, 3),
        "trajectory.hold": (rd.trajectory.hold, 1),
        "trajectory.sinusoid": (rd.trajectory.sinusoid, 4),
        "trajectory.via_points": (rd.trajectory.via_points, 2),
        "control.PD": (rd.control.PD, 3),
        "control.PD()": (lambda t, q, qd: rd.control.PD(1.0, 1.0, [0, 0])(t, q, qd), 3),
        "control.PDGravity": (lambda *a: rd.control.PDGravity(_ELBOW, *a), 3),
        "control.ComputedTorque": (lambda *a: rd.control.ComputedTorque(_ELBOW, *a), 3),
        "trajectory.pose_quintic": (rd.trajectory.pose_quintic, 3),
        "control.TaskSpaceComputedTorque": (
            lambda *a: rd.control.TaskSpaceComputedTorque(_ELBOW, *a),
            5,
        ),
        "control.TaskSpacePD": (lambda *a: rd.control.TaskSpacePD(_ELBOW, *a), 5),
        "task_space(expressed_in)": (
            lambda T: _ELBOW.task_space([0.3, 0.5], [0, 0], expressed_in=T),
            1,
        ),
        "inverse_kinematics(options)": (
            lambda tol, it, r: _ELBOW.inverse_kinematics(
                [1.0, 0.0, 1.0], tolerance=tol, max_iterations=it, restarts=r
            ),
            3,
        ),
        "TaskSpace.force": (_ELBOW.task_space([0.3, 0.5], [0, 0]).force, 1),
        "TaskSpace.torque": (_ELBOW.task_space([0.3, 0.5], [0, 0]).torque, 1),
        "actuated": (rd.actuated, 2),
        "actuated(arm)": (lambda a: rd.actuated(_ELBOW, a), 1),
        "actuators.DCMotor": (rd.actuators.DCMotor, 7),
        "actuators.Hydraulic": (rd.actuators.Hydraulic, 7),
        "Plant.dynamics": (_PLANT.dynamics, 2),
        "Plant.linearize": (lambda q, qd, u, z: _PLANT.linearize(q, qd, u, z0=z), 4),
        "Plant.energy": (_PLANT.energy, 1),
        "Plant.power": (_PLANT.power, 2),
        "Plant.holding": (_PLANT.holding, 1),
        "Plant.M": (_PLANT.M, 1),
        "simulate(plant)": (lambda *a: rd.simulate(_PLANT, *a), 4),
        "simulate(actuator_state0)": (
            lambda z: rd.simulate(_PLANT, [0, 0], [0, 0], 0.01, actuator_state0=z),
            1,
        ),
        "control.Voltage": (rd.control.Voltage, 2),
        "control.CurrentLoop": (lambda *a: rd.control.CurrentLoop(_PLANT, *a), 2),
        "actuators.spec.load_spec": (
            lambda p: __import__("robodyn.actuators.spec").actuators.spec.load_spec(p, ["a"]),
            1,
        ),
        "symbolic.derive": (rd.symbolic.derive, 3),
        "symbolic.textbook": (rd.symbolic.textbook, 1),
        "symbolic.lambdify().M": (_LAMBDIFIED.M, 1),
        "symbolic.lambdify().V": (_LAMBDIFIED.V, 2),
        "set_threads": (lambda k: rd.set_threads(k) and rd.set_threads(1), 1),
        "with_payload": (_ELBOW.with_payload, 3),
        "simulate_batch": (lambda *a: rd.simulate_batch(_ELBOW, *a), 5),
        "BatchTrajectory.load": (rd.BatchTrajectory.load, 1),
        "BatchTrajectory[b]": (lambda b: _BATCH[b], 1),
        "sweep": (lambda f, g, c: rd.sweep(f, g, client=5, chunk=c), 3),
        "Trajectory.load": (rd.Trajectory.load, 1),
        "Trajectory.save": (_TRAJ.save, 1),
        "Trajectory.to_csv": (_TRAJ.to_csv, 1),
        "Trajectory.plot": (_TRAJ.plot, 1),
        "Viewer(url)": (lambda u: rd.Viewer(_ELBOW, url=u if u is not None else "x"), 1),
        "Viewer(port)": (lambda p: rd.Viewer(_ELBOW, port=p) if p is not None else None, 1),
        "Viewer.show": (_VIEWER.show, 1),
        "Viewer.play": (lambda s: _VIEWER.play(_TRAJ, speed=s), 1),
        "Viewer.play(traj)": (_VIEWER.play, 1),
        "Viewer.show_frames": (_VIEWER.show_frames, 2),
        "Viewer.save_html": (lambda p, s: _VIEWER.save_html(p, _TRAJ, speed=s), 2),
        "Viewer.save_html(traj)": (lambda t: _VIEWER.save_html("page.html", t), 1),
    }
    for arm in (_ELBOW, _UR5):
        for method, count in (
            ("M", 1),
            ("V", 2),
            ("C", 2),
            ("G", 1),
            ("F", 1),
            ("inverse_dynamics", 3),
            ("forward_dynamics", 3),
            ("kinetic_energy", 2),
            ("potential_energy", 1),
            ("state_space", 1),
            ("linearize", 3),
            ("momentum", 2),
            ("hamiltonian", 2),
            ("hamiltonian_dynamics", 3),
            ("regressor", 3),
            ("to_pinocchio", 1),
            ("from_pinocchio", 1),
            ("frame_pose", 2),
            ("jacobian", 2),
            ("jacobian_dot_qd", 3),
            ("manipulability", 3),
            ("task_axes", 1),
            ("task_space", 4),
            ("inverse_kinematics", 3),
        ):
            calls[f"{arm.name}.{method}"] = (getattr(arm, method), count)
    return calls


CALLS = _calls()


@pytest.mark.parametrize("name", sorted(CALLS))
def test_garbage_gives_a_robodyn_error_or_a_result(name):
    function, count = CALLS[name]

    @settings(
        max_examples=EXAMPLES,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    )
    @given(st.lists(GARBAGE, min_size=count, max_size=count))
    def check(arguments: list[Any]) -> None:
        try:
            function(*arguments)
        except ACCEPTED:
            pass

    check()


def test_every_public_callable_of_the_api_is_fed_garbage():
    """The names above cover robodyn.__all__'s callables and every dynamics method."""
    covered = {name.split("(")[0].split(".")[0] for name in CALLS}
    public = {
        name
        for name in rd.__all__
        if callable(getattr(rd, name))
        and not isinstance(getattr(rd, name), type)
        or name in ("Trajectory", "Viewer")
    }
    missing = public - covered - {"available"}
    assert not missing, missing
