"""The shared argument checks (robodyn.checks): rigid transforms and callables."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st

import robodyn as rd
from robodyn.checks import check_callable, rigid_transform

_vectors = st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3).map(np.array)


@given(_vectors, _vectors)
def test_every_rotation_and_position_is_a_rigid_transform_and_its_mirror_is_not(w, p):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = pin.exp3(w), p
    np.testing.assert_array_equal(rigid_transform(T.tolist(), "T"), T)
    T[:3, 0] *= -1.0
    with pytest.raises(rd.InputError, match="T's rotation block .* a reflection"):
        rigid_transform(T, "T")


def test_a_rotation_off_by_more_than_the_tolerance_is_refused_and_within_it_accepted():
    T = np.eye(4)
    T[0, 0] = 1.0 + 1e-8
    rigid_transform(T, "T")
    T[0, 0] = 1.0 + 1e-4
    with pytest.raises(rd.InputError, match="not orthonormal: \\|R\\^T R - I\\| = 0.0002"):
        rigid_transform(T, "T")


@pytest.mark.parametrize("value", [None, 3.0, "f", [1, 2]])
def test_check_callable_refuses_what_cannot_be_called(value):
    with pytest.raises(rd.InputError, match="controller must be a callable \\(t, q, qd\\) -> tau"):
        check_callable(value, "controller", "(t, q, qd) -> tau")
    assert check_callable(print, "controller", "(t, q, qd) -> tau") is print


@pytest.mark.parametrize("value", [1 + 0j, np.complex128(2.0), np.complex64(1 + 1j)])
def test_check_scalar_refuses_complex_numbers_even_without_an_imaginary_part(value):
    from robodyn.checks import check_scalar

    with pytest.raises(rd.InputError, match="must be a finite number"):
        check_scalar(value, "damping")


def test_check_arm_takes_a_plant_only_where_plants_are_taken():
    from robodyn.checks import ModelKind, check_arm

    elbow = rd.arms.elbow()
    plant = rd.actuated(elbow, [rd.actuators.DCMotor(Km=0.1, Kb=0.1, R=1.0), None])
    assert isinstance(elbow, ModelKind) and not elbow.actuated and plant.actuated
    check_arm(elbow, "x")
    check_arm(plant, "x", plants=True)
    with pytest.raises(rd.InputError, match="x needs an arm .*, got Plant") as info:
        check_arm(plant, "x")
    assert (info.value.argument, info.value.got) == ("arm", "Plant")
    with pytest.raises(rd.InputError, match="or a plant from rd.actuated\\), got str"):
        check_arm("elbow", "x", plants=True)


def test_checks_import_nothing_above_errors():
    import ast
    import inspect

    import robodyn.checks

    tree = ast.parse(inspect.getsource(robodyn.checks))
    imported = {
        node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module
    }
    assert {m for m in imported if m.startswith("robodyn")} == {"robodyn.errors"}


def test_the_sentence_helpers_keep_what_came():
    from robodyn.checks import check_block, check_instance, check_names, check_positive

    with pytest.raises(rd.InputError, match="motor must be an rd.actuators.Actuator, got int"):
        check_instance(3, rd.actuators.Actuator, "motor", "an rd.actuators.Actuator")
    with pytest.raises(rd.InputError, match="names names 'a' more than once") as info:
        check_names(["a", "b", "a"], "names")
    assert info.value.got == "a"
    assert check_names(("a", "b"), "names") == ["a", "b"]
    with pytest.raises(rd.InputError, match="names must be a list of non-empty str names"):
        check_names(["a", ""], "names")
    block = check_block([[1.0, 2.0], [3.0, 4.0]], "X", 2)
    assert block.shape == (2, 2) and block.dtype == np.float64
    with pytest.raises(rd.InputError, match="X row 1 holds NaN, infinity"):
        check_block([[1.0, 2.0], [np.nan, 4.0]], "X", 2)
    with pytest.raises(rd.InputError, match=r"X has shape \(2, 2\), expected shape \(3, 2\)"):
        check_block(block, "X", 2, rows=3)
    assert check_positive(2, "Kp") == 2.0
    for bad in (0.0, -1.0, np.nan, "1"):
        with pytest.raises(rd.InputError, match="Kp must be a finite number > 0"):
            check_positive(bad, "Kp")


def test_an_unwritable_path_is_a_path_error_keeping_the_path(tmp_path):
    from robodyn.checks import check_writable
    from robodyn.errors import PathError

    with pytest.raises(PathError, match="cannot write .*: it is a folder") as info:
        check_writable(tmp_path)
    assert info.value.path == tmp_path and info.value.reason == "it is a folder"
    assert isinstance(info.value, rd.RobodynError)


def test_errors_keep_their_values_as_attributes_and_pickle_whole():
    import pickle

    error = rd.RobodynError("the run stopped", t=0.5, q=[1.0])
    assert (error.t, error.q, str(error)) == (0.5, [1.0], "the run stopped")
    for original in (
        error,
        rd.InputError("q is bad", argument="q", expected="shape (2,)", got="shape (3,)"),
        rd.SimulationError("diverged", t=1.0, q=[0.0], qd=[1.0]),
    ):
        copy = pickle.loads(pickle.dumps(original))
        assert type(copy) is type(original) and str(copy) == str(original)
        assert vars(copy) == vars(original)
