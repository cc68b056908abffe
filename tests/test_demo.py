"""The demonstration controllers of ``robodyn simulate --controller``: their arguments are
checked before any is built, whichever kind is asked for."""

from __future__ import annotations

import numpy as np
import pytest

import robodyn as rd
from robodyn.control import CONTROLLERS, demo_controller


@pytest.mark.parametrize("kind", CONTROLLERS)
@pytest.mark.parametrize(
    ("arguments", "match"),
    [
        ({"arm": "elbow"}, "demo_controller needs an arm .* got str"),
        ({"q0": [0.1, np.nan]}, "q0 holds NaN or infinity"),
        ({"q1": [0.1]}, r"q1 has shape \(1,\), expected shape \(2,\)"),
        ({"duration": np.nan}, "duration must be a finite time"),
        ({"duration": 0.0}, "duration must be a finite time >= 1e-09"),
    ],
)
def test_demo_controller_checks_every_argument_for_every_kind(kind, arguments, match):
    given = {"arm": rd.arms.elbow(), "q0": [0.0, 0.1], "q1": [0.5, 0.6], "duration": 1.0}
    with pytest.raises(rd.InputError, match=match):
        demo_controller(**{**given, "kind": kind, **arguments})


@pytest.mark.parametrize("kind", [np.array(["pd", "pd"]), None, 3, "PD"])
def test_demo_controller_refuses_a_kind_that_is_none_of_its_names(kind):
    with pytest.raises(rd.InputError, match="controller .* is unknown; valid: computed-torque"):
        demo_controller(rd.arms.elbow(), kind, [0.0, 0.1], [0.5, 0.6], 1.0)


def test_the_demo_controllers_bring_the_elbow_to_q1():
    arm, q1 = rd.arms.elbow(), np.array([0.5, 0.6])
    for kind in ("computed-torque", "pd-gravity"):
        controller, _, _ = demo_controller(arm, kind, [0.0, 0.1], q1, 1.0)
        traj = rd.simulate(arm, [0.0, 0.1], [0.0, 0.0], 3.0, controller=controller)
        np.testing.assert_allclose(traj.q[-1], q1, atol=1e-3, err_msg=kind)
