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
