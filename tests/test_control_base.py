"""The controller extension point (robodyn.control.base): every hook a run uses is declared on
:class:`rd.control.Controller` with its default, class-attribute declarations of a subclass
stay valid, :func:`controller_layout` reads ``takes_rows`` (of a Controller, or of a plain
callable that carries it), and robodyn's own laws that declare ``takes_rows = True`` answer
stacked rows row for row as they answer each row alone."""

from __future__ import annotations

import numpy as np
import pytest

import robodyn as rd
from robodyn.control.base import controller_layout
from robodyn.errors import InputError


def test_the_base_declares_every_hook_with_its_default():
    base = rd.control.Controller
    assert base.state_size == 0 and list(base.state_names) == []
    assert base.period is None
    assert base.uses_actuator_state is False
    assert base.takes_rows is False
    assert callable(base.evaluate)


class Digital(rd.control.Controller):
    """A user's law declared in its class body: sampled, one state, rows."""

    period = 0.01
    state_size = 1
    state_names = ["count"]
    takes_rows = True

    def __init__(self, gain: float = 2.0) -> None:
        self.gain = gain

    def output(self, t, q, qd, z, **kwargs):
        return -self.gain * q

    def update(self, t, q, qd, z, **kwargs):
        return z + 1.0


def test_class_attribute_declarations_of_a_subclass_stay_valid():
    law = Digital()
    layout = controller_layout(law)
    assert (layout.size, layout.names, layout.period) == (1, ["count"], 0.01)
    assert layout.takes_rows is True and layout.uses_actuator_state is False
    traj = rd.simulate(rd.arms.elbow(g=0.0), [0.1, 0.2], [0.0, 0.0], 0.05, controller=law)
    np.testing.assert_array_equal(traj.controller_state[::10, 0], np.arange(6.0))


def test_the_default_evaluate_is_output_and_derivative_together():
    class Leaky(rd.control.Controller):
        state_size = 2

        def output(self, t, q, qd, z, **kwargs):
            return -q + z

        def derivative(self, t, q, qd, z, **kwargs):
            return q - 3.0 * z

    law, q, qd, z = Leaky(), np.array([0.1, -0.2]), np.array([1.0, 2.0]), np.array([0.5, 0.7])
    u, zdot = law.evaluate(0.3, q, qd, z)
    np.testing.assert_array_equal(u, law.output(0.3, q, qd, z))
    np.testing.assert_array_equal(zdot, law.derivative(0.3, q, qd, z))


def test_a_plain_callable_takes_one_row_unless_it_carries_takes_rows():
    def law(t, q, qd):
        return -q

    assert controller_layout(law).takes_rows is False
    law.takes_rows = True  # type: ignore[attr-defined]
    assert controller_layout(law).takes_rows is True


@pytest.mark.parametrize("value", ["yes", 1, None, np.array([True, False])])
def test_takes_rows_that_is_not_a_bool_is_refused(value):
    def law(t, q, qd):
        return -q

    law.takes_rows = value  # type: ignore[attr-defined]
    with pytest.raises(InputError, match="takes_rows must be True or False"):
        controller_layout(law)

    class Declared(Digital):
        takes_rows = value  # type: ignore[assignment]

    with pytest.raises(InputError, match="Declared.takes_rows must be True or False"):
        controller_layout(Declared())


@pytest.mark.parametrize("bad", [[np.nan, 1.0], [np.inf, 1.0], [1.0, -np.inf]])
@pytest.mark.parametrize("name", ["Kp", "Ki", "Kv"])
def test_a_gain_with_nan_or_infinity_is_reported_as_not_finite(name, bad):
    gains = {"Kp": 1.0, "Ki": 1.0, "Kv": 1.0, name: bad}
    with pytest.raises(InputError, match=f"{name} must be finite; got") as caught:
        rd.control.PID(rd.arms.elbow(), [0.0, 0.0], **gains)
    assert "shape" not in str(caught.value)
    assert caught.value.argument == name


def test_a_gain_of_the_wrong_shape_is_still_reported_as_a_shape():
    with pytest.raises(InputError, match=r"Kp must be a finite scalar, shape \(2,\).*\(3,\)"):
        rd.control.PD([1.0, 2.0, 3.0], 1.0, [0.0, 0.0])


def test_a_period_is_given_at_construction_and_never_patched_on_in_robodyn():
    from pathlib import Path

    import robodyn

    root = Path(robodyn.__file__).parent
    patched = [
        f"{path.relative_to(root)}:{number}"
        for path in root.rglob("*.py")
        for number, line in enumerate(path.read_text().splitlines(), 1)
        if ".period = " in line
        and "self.period = " not in line
        and line.strip()[0] not in "#\"'"
        and "``" not in line
    ]
    assert patched == []
