"""check_properties: every property holds on every model, and every check can fail."""

from __future__ import annotations

import json

import numpy as np
import pytest

import robodyn as rd

SAMPLES = 60


def test_every_property_holds_on_every_model(arm):
    report = rd.check_properties(arm, samples=SAMPLES, seed=1)
    assert report.ok, str(report)
    assert report.names == [
        "inertia",
        "coriolis_vector",
        "skew_symmetry",
        "v_bound",
        "christoffel",
        "gravity",
        "linearity",
        "energy_balance",
        "dissipation",
    ]


def test_report_quantifies_the_bounds_of_the_elbow_arm():
    """Elbow arm, m = a = 1: M's eigenvalues span [3 - 2 sqrt 2, 3 + 2 sqrt 2] over theta2."""
    report = rd.check_properties(rd.arms.elbow(), samples=400, seed=0)
    m1, m2 = report["inertia"].figures["m1"], report["inertia"].figures["m2"]
    assert 3 - 2 * np.sqrt(2) <= m1 < 3 - 2 * np.sqrt(2) + 0.02
    assert 3 + 2 * np.sqrt(2) - 0.02 < m2 <= 3 + 2 * np.sqrt(2)
    # ||G|| <= g (m1 a1 + m2 (a1 + a2)) = 3 g, reached with both links horizontal
    assert 0.9 * 3 * 9.81 < report["gravity"].figures["g_b"] <= np.sqrt(2 * 9.81**2 + 29.43**2)


def test_report_notes_where_prismatic_joints_make_bounds_range_dependent():
    report = rd.check_properties(rd.arms.polar(), samples=10)
    assert "r in [0.1, 2] m" in report["inertia"].note
    assert "sines and cosines" in rd.check_properties(rd.arms.elbow(), samples=5)["inertia"].note


def test_friction_dissipation_is_quantified_on_an_arm_with_friction():
    report = rd.check_properties(rd.arms.elbow(damping=0.2, friction=0.1), samples=50)
    assert report.ok and report["dissipation"].figures["min qd^T F"] > 0


def test_report_is_json_ready_and_readable():
    report = rd.check_properties(rd.arms.cylindrical(), samples=20, seed=3)
    doc = json.loads(json.dumps(report.to_dict()))
    assert doc["ok"] is True and doc["samples"] == 20 and doc["seed"] == 3
    assert {"name", "title", "ok", "error", "tolerance", "figures", "worst", "note"} <= set(
        doc["items"][0]
    )
    assert len(doc["items"][0]["worst"]["q"]) == 3
    text = str(report)
    assert "all properties hold" in text and "Mdot - 2C skew-symmetric" in text


def test_report_is_reproducible_from_its_seed():
    a = rd.check_properties(rd.arms.elbow(), samples=15, seed=7).to_dict()
    b = rd.check_properties(rd.arms.elbow(), samples=15, seed=7).to_dict()
    assert a == b


def test_unknown_property_name_lists_the_known_ones():
    report = rd.check_properties(rd.arms.elbow(), samples=2)
    with pytest.raises(KeyError, match="no property 'nope'; properties: inertia"):
        report["nope"]


# --- every check can fail -------------------------------------------------------------------


def _broken(method, make):
    """An elbow arm (with friction) whose ``method`` is replaced by ``make(original)``."""
    arm = rd.arms.elbow(m1=1.3, m2=0.8, damping=0.2, friction=0.1)
    setattr(arm, method, make(getattr(arm, method)))
    return arm


BREAKAGES = {
    "inertia": ("M", lambda M: lambda q: M(q) - np.diag([0.0, 5.0])),
    "coriolis_vector": ("C", lambda C: lambda q, qd: 1.1 * C(q, qd)),
    "skew_symmetry": ("C", lambda C: lambda q, qd: C(q, qd) + np.diag(qd)),
    "v_bound": ("V", lambda V: lambda q, qd: V(q, qd) + 0.1 * np.asarray(qd)),
    # C(q, x) y gains x^T J y, with J antisymmetric: no longer symmetric in x and y
    "christoffel": ("C", lambda C: lambda q, qd: C(q, qd) + np.outer([1, 0], [-qd[1], qd[0]])),
    "gravity": ("G", lambda G: lambda q: 1.05 * G(q)),
    "linearity": ("regressor", lambda W: lambda q, qd, qdd: W(q, qd, qdd) * 1.01),
    "energy_balance": ("forward_dynamics", lambda FD: lambda q, qd, tau: 1.02 * FD(q, qd, tau)),
    "dissipation": ("F", lambda F: lambda qd: -F(qd)),
}


@pytest.mark.parametrize("prop", list(BREAKAGES))
def test_each_check_fails_on_an_arm_whose_method_is_wrong(prop):
    method, make = BREAKAGES[prop]
    report = rd.check_properties(_broken(method, make), samples=30)
    assert not report.ok
    assert prop in [item.name for item in report.failed]
    item = report[prop]
    assert item.error > item.tolerance and item.worst["q"]
    assert "FAILED: " in str(report) and prop in str(report).split("FAILED: ")[-1]


def test_non_positive_definite_m_fails_at_any_tolerance():
    report = rd.check_properties(_broken(*BREAKAGES["inertia"]), samples=30)
    assert report["inertia"].figures["m1"] < 0 and report["inertia"].error >= 1


@pytest.mark.parametrize("samples", [0, -5, 2.5, "ten", True])
def test_samples_must_be_a_positive_integer(samples):
    with pytest.raises(rd.InputError, match="samples must be an integer in"):
        rd.check_properties(rd.arms.elbow(), samples=samples)


@pytest.mark.parametrize("seed", [-1, "x", 2.5, True, None])
def test_seed_must_be_a_non_negative_integer(seed):
    with pytest.raises(rd.InputError, match="seed must be an integer in"):
        rd.check_properties(rd.arms.elbow(), samples=2, seed=seed)


def test_an_ill_conditioned_physical_arm_passes_every_check():
    """pr2 (M's condition number ~1e7) failed the energy balance on finite-difference error
    alone; derivatives with the step scaled to the state and Richardson extrapolation do not."""
    arm = rd.load("pr2", validate_inertia=False)
    report = rd.check_properties(arm, samples=300, seed=0)
    assert report.ok, str(report)
    assert report["energy_balance"].error < report["energy_balance"].tolerance / 3


NO_JOINTS = (
    '<robot name="statue"><link name="base"/><link name="head"><inertial><mass value="1"/>'
    '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
    '<joint name="neck" type="fixed"><parent link="base"/><child link="head"/></joint></robot>'
)


def test_an_arm_without_moving_joints_is_refused_by_what_needs_them():
    arm = rd.from_urdf_string(NO_JOINTS)
    assert arm.n == 0 and arm.M([]).shape == (0, 0)
    with pytest.raises(rd.RobodynError, match="check_properties needs moving joints"):
        rd.check_properties(arm, samples=3)
    with pytest.raises(rd.RobodynError, match="regressor needs moving joints"):
        arm.regressor([], [], [])
    with pytest.raises(rd.RobodynError, match="identify needs moving joints"):
        rd.identify(arm, np.zeros((3, 0)), np.zeros((3, 0)), np.zeros((3, 0)), np.zeros((3, 0)))


@pytest.mark.parametrize("progress", [float("nan"), 1, "yes", None])
def test_check_properties_takes_only_a_bool_as_progress(progress):
    with pytest.raises(rd.InputError, match="progress must be True or False"):
        rd.check_properties(rd.arms.elbow(), 2, 0, progress=progress)
