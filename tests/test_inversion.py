"""actuators.Inversion, an actuator's steady input law u = per_torque tau + per_rate qd: its
fields are checked when it is made."""

from __future__ import annotations

import math

import pytest

import robodyn as rd
from robodyn.actuators import Inversion


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"per_torque": math.nan}, "per_torque must be a finite number"),
        ({"per_torque": 0.0}, r"per_torque must be nonzero, of magnitude in \[1e-50, 1e\+50\]"),
        ({"per_torque": 5e-324}, r"per_torque must be nonzero, of magnitude in \[1e-50"),
        ({"per_rate": math.inf}, "per_rate must be a finite number"),
        ({"per_rate": "1"}, "per_rate must be a finite number"),
        ({"state": -1}, r"state must be an integer in \[0, "),
        ({"state": 1.5}, r"state must be an integer in \[0, "),
        ({"state_per_torque": math.nan}, "state_per_torque must be a finite number"),
        ({"limit": 0.0}, "limit must be a finite number > 0"),
        ({"limit": math.nan}, "limit must be a finite number > 0"),
    ],
)
def test_an_inversion_with_bad_fields_is_refused(fields, match):
    with pytest.raises(rd.InputError, match=match):
        Inversion(**{"per_torque": 2.0, **fields})


def test_an_inversion_keeps_its_fields_as_floats_and_an_int():
    inversion = Inversion(2, per_rate=1, state=0, state_per_torque=3, limit=24)
    assert inversion == Inversion(2.0, 1.0, 0, 3.0, 24.0)
    assert type(inversion.per_torque) is float and type(inversion.state) is int
    assert Inversion(1.0).limit is None and Inversion(1.0).state is None
