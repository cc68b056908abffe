"""The textbook arms against closed forms derived here from their kinetic and potential energy.

For each arm the positions of its masses are written down from the geometry in API.md; sympy
differentiates them into velocities, builds T and P, and derives
M = d^2 T / d qd^2, V = C qd with C from the Christoffel symbols of M, and G = dP/dq.
Nothing of the book's printed matrices is typed in.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from closed_forms import closed_form

import robodyn as rd
from robodyn import arms

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"


PARAMETER_SETS = {
    "polar": [dict(m=1.0, g=9.81), dict(m=2.5, g=3.71), dict(m=0.3, g=0.0)],
    "elbow": [
        dict(m1=1.0, m2=1.0, a1=1.0, a2=1.0, g=9.81),
        dict(m1=2.0, m2=0.7, a1=0.6, a2=1.3, g=9.81),
        dict(m1=0.4, m2=3.0, a1=1.7, a2=0.2, g=1.62),
    ],
    "cylindrical": [
        dict(J=1.0, m1=1.0, m2=1.0, g=9.81),
        dict(J=0.2, m1=3.0, m2=0.5, g=9.81),
        dict(J=0.0, m1=1.5, m2=2.2, g=24.8),
    ],
}
CASES = [(name, params) for name, sets in PARAMETER_SETS.items() for params in sets]


def _states(arm, rng, count=10):
    lower, upper = arm.position_limits
    for _ in range(count):
        yield rng.uniform(lower, upper), 2 * rng.standard_normal(arm.n)


@pytest.mark.parametrize(
    ("name", "params"),
    CASES,
    ids=[f"{n}-{i}" for n, s in PARAMETER_SETS.items() for i in range(len(s))],
)
def test_textbook_arm_matches_closed_form_from_its_energies(name, params, rng):
    arm = getattr(arms, name)(**params)
    M_, C_, V_, G_, T_, P_ = closed_form(name)
    values = list(params.values())
    for q, qd in _states(arm, rng):
        args = (q, qd, values)
        np.testing.assert_allclose(arm.M(q), np.array(M_(*args), dtype=float), atol=1e-12)
        np.testing.assert_allclose(arm.V(q, qd), np.ravel(V_(*args)), atol=1e-11)
        np.testing.assert_allclose(arm.G(q), np.ravel(G_(*args)), atol=1e-11)
        # Pinocchio's C is the Christoffel-symbol C of the derivation, not only C qd = V
        np.testing.assert_allclose(arm.C(q, qd), np.array(C_(*args), dtype=float), atol=1e-11)
        np.testing.assert_allclose(arm.kinetic_energy(q, qd), T_(*args), atol=1e-12)
        np.testing.assert_allclose(arm.potential_energy(q), P_(*args), atol=1e-12)


@pytest.mark.parametrize("name", ["polar", "cylindrical"])
def test_prismatic_velocity_terms_match_closed_form(name, rng):
    """The Coriolis term 2 m r rdot thetadot and the centripetal -m r thetadot^2 in isolation."""
    arm = getattr(arms, name)()
    _, _, V_, _, _, _ = closed_form(name)
    values = list(PARAMETER_SETS[name][0].values())
    r_index = arm.joint_names.index("r")
    for q, _ in _states(arm, rng, 5):
        qd = np.zeros(arm.n)
        qd[0], qd[r_index] = 1.3, -0.7
        np.testing.assert_allclose(arm.V(q, qd), np.ravel(V_(q, qd, values)), atol=1e-11)
        r, mass = q[r_index], PARAMETER_SETS[name][0]["m" if name == "polar" else "m2"]
        V = arm.V(q, qd)
        assert V[0] == pytest.approx(2 * mass * r * qd[r_index] * qd[0], rel=1e-9)
        assert V[r_index] == pytest.approx(-mass * r * qd[0] ** 2, rel=1e-9)


@pytest.mark.parametrize("name", arms.ARM_NAMES)
def test_models_folder_holds_the_generators_current_output(name):
    on_disk = (MODELS_DIR / f"{name}.urdf").read_text(encoding="utf-8")
    assert on_disk == arms.default_urdf(name), (
        f"models/{name}.urdf is out of date: run "
        "python -c \"import robodyn; robodyn.arms.write_models('models')\""
    )


@pytest.mark.parametrize("name", arms.ARM_NAMES)
def test_load_by_name_gives_the_default_parametric_arm(name, rng):
    by_name, generated = rd.load(name), getattr(arms, name)()
    assert by_name.joint_names == generated.joint_names
    for q, qd in _states(by_name, rng, 3):
        np.testing.assert_array_equal(by_name.M(q), generated.M(q))
        np.testing.assert_array_equal(by_name.V(q, qd), generated.V(q, qd))
        np.testing.assert_array_equal(by_name.G(q), generated.G(q))


def test_joint_order_and_names_follow_the_api():
    assert rd.arms.polar().joint_names == ["theta", "r"]
    assert rd.arms.elbow().joint_names == ["theta1", "theta2"]
    assert rd.arms.cylindrical().joint_names == ["theta", "h", "r"]
    assert rd.arms.cylindrical().joint_types == ["revolute", "prismatic", "prismatic"]


def test_prismatic_joint_limits_keep_the_radius_positive():
    for arm in (rd.arms.polar(), rd.arms.cylindrical()):
        lower, _ = arm.position_limits
        assert lower[arm.joint_names.index("r")] > 0


def test_gravity_parameter_scales_g_and_leaves_m_alone(rng):
    light, heavy = rd.arms.elbow(g=1.0), rd.arms.elbow(g=9.81)
    q = rng.uniform(-1, 1, 2)
    np.testing.assert_allclose(heavy.G(q), 9.81 * light.G(q), rtol=1e-12)
    np.testing.assert_array_equal(heavy.M(q), light.M(q))


def test_the_elbow_arm_hanging_down_feels_no_gravity_torque():
    arm = rd.arms.elbow()
    np.testing.assert_allclose(arm.G([-np.pi / 2, 0.0]), [0.0, 0.0], atol=1e-12)


def test_every_arm_urdf_carries_visual_geometry_sized_from_parameters():
    small, big = arms.elbow_urdf(m1=0.5, a1=0.5), arms.elbow_urdf(m1=8.0, a1=2.0)
    for text in (small, big):
        assert text.count("<visual>") >= 4 and "<sphere" in text and "<cylinder" in text
    assert 'length="2.0"' in big and 'length="0.5"' in small
    assert 'radius="0.16"' in big  # 8 kg: twice the 1 kg sphere's radius


@pytest.mark.parametrize(
    ("factory", "kwargs", "argument"),
    [
        (arms.polar, dict(m=0.0), "m"),
        (arms.polar, dict(m=-1.0), "m"),
        (arms.elbow, dict(a2=float("nan")), "a2"),
        (arms.elbow, dict(m1="heavy"), "m1"),
        (arms.elbow, dict(g=-9.81), "gravity"),
        (arms.cylindrical, dict(J=-0.1), "J"),
        (arms.cylindrical, dict(m2=float("inf")), "m2"),
        (arms.elbow, dict(damping=[0.1]), "damping"),
        (arms.elbow, dict(friction=[0.1, -0.2]), r"friction\[1\]"),
        (arms.elbow, dict(damping=None), r"damping\[0\]"),
        (arms.elbow, dict(damping="0.1"), r"damping\[0\]"),
        (arms.elbow, dict(m1=10**400), "m1"),
        (arms.elbow, dict(a1=1e10), "a1"),
        (arms.elbow, dict(g=10**400), "gravity"),
        (arms.polar, dict(m=True), "m"),
    ],
)
def test_arm_rejects_non_physical_parameters(factory, kwargs, argument):
    with pytest.raises(rd.InputError, match=argument):
        factory(**kwargs)


def test_arm_friction_parameters_reach_the_model():
    arm = rd.arms.cylindrical(damping=[0.1, 0.2, 0.3], friction=0.5)
    np.testing.assert_array_equal(arm.damping, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(arm.friction, [0.5, 0.5, 0.5])


@pytest.mark.parametrize("name", ["scara", ["elbow"], None, 3])
def test_default_urdf_refuses_a_name_that_is_no_textbook_arm(name):
    with pytest.raises(rd.InputError, match="textbook arm: cylindrical, elbow or polar"):
        arms.default_urdf(name)


@pytest.mark.parametrize("directory", [3, None, b"models", ""])
def test_write_models_refuses_what_is_no_folder_path(directory):
    with pytest.raises(rd.InputError, match="directory"):
        arms.write_models(directory)


def test_write_models_refuses_a_folder_it_cannot_make_or_write(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(rd.RobodynError, match="cannot write the textbook arms into .*file"):
        arms.write_models(tmp_path / "file")
    with pytest.raises(rd.RobodynError, match="cannot write the textbook arms into .*file"):
        arms.write_models(tmp_path / "file" / "below")


def test_write_models_writes_what_default_urdf_gives(tmp_path):
    paths = arms.write_models(tmp_path / "new")
    assert [p.name for p in paths] == ["cylindrical.urdf", "elbow.urdf", "polar.urdf"]
    assert paths[1].read_text() == arms.default_urdf("elbow")
