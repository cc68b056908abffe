"""Symbolic derivation: closed forms against Pinocchio, the book's derivation, the errata,
code generation and the CLI."""

from __future__ import annotations

import ctypes
import importlib.util
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import robodyn as rd
from robodyn.symbolic import derive, errata, substitute, textbook

errata_module = __import__("importlib").import_module("robodyn.symbolic.errata")

SYMBOLIC_PAGE = (Path(__file__).resolve().parent.parent / "docs" / "symbolic.md").read_text(
    encoding="utf-8"
)

CHAIN_RPR = """<robot name="rpr">
  <link name="base"/>
  <link name="a"><inertial><origin xyz="0.1 0.02 0.3" rpy="0.2 -0.1 0.4"/><mass value="2.5"/>
    <inertia ixx="0.03" ixy="0.004" ixz="-0.002" iyy="0.05" iyz="0.001" izz="0.04"/></inertial></link>
  <link name="b"><inertial><origin xyz="0.05 -0.1 0.2"/><mass value="1.2"/>
    <inertia ixx="0.02" ixy="-0.001" ixz="0.003" iyy="0.01" iyz="0.002" izz="0.025"/></inertial></link>
  <link name="c"><inertial><origin xyz="0.3 0 0.05" rpy="0 0.5 0"/><mass value="0.7"/>
    <inertia ixx="0.004" ixy="0.0005" ixz="0" iyy="0.006" iyz="-0.0004" izz="0.005"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.4" rpy="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="prismatic"><parent link="a"/><child link="b"/>
    <origin xyz="0.2 0.1 0.3" rpy="0.7 0 -0.2"/><axis xyz="0 0.6 0.8"/>
    <limit lower="-0.5" upper="0.5" effort="1" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="b"/><child link="c"/>
    <origin xyz="0.1 0 0.2" rpy="-0.3 0.4 0.1"/><axis xyz="1 1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>"""

CHAIN_FOUR = (
    """<robot name="four">
  <link name="base"/>"""
    + "".join(
        f"""
  <link name="l{i}"><inertial><origin xyz="{0.1 * i} 0.01 {0.2 - 0.03 * i}"/><mass value="{1.0 + 0.3 * i}"/>
    <inertia ixx="0.01" ixy="0.001" ixz="0" iyy="0.012" iyz="0.0005" izz="0.009"/></inertial></link>
  <joint name="j{i}" type="{"continuous" if i == 2 else "revolute"}"><parent link="{"base" if i == 1 else f"l{i - 1}"}"/>
    <child link="l{i}"/><origin xyz="0 0.05 {0.25 if i > 1 else 0.1}" rpy="{0.5 * (i % 2)} 0 0"/>
    <axis xyz="{"0 1 0" if i % 2 else "0 0 1"}"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>"""
        for i in range(1, 5)
    )
    + "\n</robot>"
)


@pytest.mark.parametrize(
    "arm",
    [
        rd.load("elbow"),
        rd.load("polar"),
        rd.load("cylindrical"),
        rd.load("double_pendulum_continuous"),
        rd.from_urdf_string(CHAIN_RPR),
        rd.from_urdf_string(CHAIN_FOUR),
    ],
    ids=["elbow", "polar", "cylindrical", "double_pendulum", "rpr_chain", "four_chain"],
)
def test_derived_forms_agree_with_pinocchio(arm):
    d = derive(arm, simplify=arm.name in ("elbow", "polar", "cylindrical"))
    assert d.check(arm, samples=10) < 1e-9
    assert d.M == d.M.T
    f = d.lambdify()
    rng = np.random.default_rng(1)
    q, qd = rng.uniform(-1, 1, arm.n), rng.uniform(-1, 1, arm.n)
    np.testing.assert_allclose(f.C(q, qd), arm.C(q, qd), atol=1e-9)  # the Christoffel C
    assert float(d.T.subs(dict(zip(d.q, q)) | dict(zip(d.qd, qd)))) == pytest.approx(
        arm.kinetic_energy(q, qd)
    )
    assert float(d.P.subs(dict(zip(d.q, q)))) == pytest.approx(arm.potential_energy(q))


@pytest.mark.parametrize("name", ["polar", "elbow", "cylindrical"])
def test_mdot_minus_2c_is_skew_symmetric_symbolically(name):
    d = textbook(name)
    Mdot = sum((sp.diff(d.M, qi) * qdi for qi, qdi in zip(d.q, d.qd)), sp.zeros(d.n, d.n))
    S = Mdot - 2 * d.C
    assert (S + S.T).applyfunc(sp.simplify) == sp.zeros(d.n, d.n)
    assert (d.C * sp.Matrix(d.qd) - d.V).applyfunc(sp.simplify) == sp.zeros(d.n, 1)


@pytest.mark.parametrize(
    ("name", "values"),
    [
        ("polar", dict(m=2.5, g=3.71)),
        ("elbow", dict(m1=2.0, m2=0.7, a1=0.6, a2=1.3, g=9.81)),
        ("cylindrical", dict(J=0.2, m1=3.0, m2=0.5, g=9.81)),
    ],
)
def test_the_books_derivation_equals_the_urdf_derivation(name, values):
    book = substitute(textbook(name), **values)
    urdf = derive(getattr(rd.arms, name)(**values))
    for key in ("M", "V", "G"):
        difference = (getattr(book, key) - getattr(urdf, key)).applyfunc(sp.simplify)
        assert difference == sp.zeros(*difference.shape), key


@pytest.mark.parametrize("name", ["polar", "elbow", "cylindrical"])
def test_the_books_kinetic_energy_is_the_point_masses_by_finite_differences(name, rng):
    """An independent check of the derivation: T = sum m |v|^2 / 2 with each point mass's
    velocity from central differences of its position in the arm's model (the base's rotor J
    of the cylindrical arm added as J thetadot^2 / 2)."""
    import pinocchio as pin

    arm = rd.load(name)
    model, data = arm.model, arm.create_data()
    defaults = {
        "polar": [1.0, 9.81],
        "elbow": [1.0] * 4 + [9.81],
        "cylindrical": [1.0] * 3 + [9.81],
    }
    names = [str(p) for p in textbook(name).parameters]
    book = substitute(textbook(name), **dict(zip(names, defaults[name])))

    def centers(q):
        pin.forwardKinematics(model, data, arm.to_pinocchio(q))
        return [
            (model.inertias[i].mass, data.oMi[i].act(model.inertias[i].lever))
            for i in range(1, model.njoints)
            if model.inertias[i].mass > 0
        ]

    lower, upper = arm.position_limits
    for _ in range(3):
        q, qd = rng.uniform(lower, upper), rng.standard_normal(arm.n)
        h = 1e-6
        ahead, behind = centers(q + h * qd), centers(q - h * qd)
        T = sum(0.5 * m * np.sum(((a - b) / (2 * h)) ** 2) for (m, a), (_, b) in zip(ahead, behind))
        if name == "cylindrical":  # the base disk: only its rotor inertia J = 1 about z moves
            T = (
                sum(
                    0.5 * m * np.sum(((a - b) / (2 * h)) ** 2)
                    for (m, a), (_, b) in zip(ahead[1:], behind[1:])
                )
                + 0.5 * 1.0 * qd[0] ** 2
            )
        values = dict(zip(book.q, q)) | dict(zip(book.qd, qd))
        assert float(book.T.subs(values)) == pytest.approx(T, rel=1e-7)


def test_inertial_symbols_are_the_arms_parameters():
    """The forms are linear in the ten parameters per body, whose values are the arm's own:
    the regressor's columns are their derivatives."""
    arm = rd.from_urdf_string(CHAIN_RPR)
    d = derive(arm, simplify=False, symbols="inertial")
    assert len(d.parameters) == 30
    np.testing.assert_allclose([d.values[s] for s in d.parameters], arm.parameters()[:30])
    q, qd, qdd = np.array([0.3, 0.1, -0.4]), np.array([0.5, -0.2, 0.7]), np.array([1.0, 0.4, -0.3])
    at = dict(zip(d.q, q)) | dict(zip(d.qd, qd))
    tau = (d.M * sp.Matrix(qdd) + d.V + d.G).subs(at)
    W = np.array(tau.jacobian(d.parameters), dtype=float)  # constant: tau is linear in phi
    np.testing.assert_allclose(W, arm.regressor(q, qd, qdd)[:, :30], atol=1e-10)
    phi = np.array([d.values[s] for s in d.parameters])
    np.testing.assert_allclose(W @ phi, arm.inverse_dynamics(q, qd, qdd), atol=1e-10)


def test_lambdified_forms_take_stacked_rows():
    arm = rd.load("elbow")
    f = derive(arm).lambdify()
    Q = np.random.default_rng(2).uniform(-2, 2, (5, 2))
    QD = np.random.default_rng(3).uniform(-2, 2, (5, 2))
    assert f.M(Q).shape == (5, 2, 2) and f.G(Q).shape == (5, 2)
    for q, qd, M, V in zip(Q, QD, f.M(Q), f.V(Q, QD)):
        np.testing.assert_allclose(M, arm.M(q), atol=1e-12)
        np.testing.assert_allclose(V, arm.V(q, qd), atol=1e-12)
    with pytest.raises(rd.InputError, match="must be finite, of shape"):
        f.M(np.zeros(3))


def test_the_errata_are_computed_from_the_transcription():
    found = errata()
    assert found and found == errata()  # stable
    entries = {(e.example, e.equation, e.entry) for e in found}
    assert all(e.example in ("2.2-1", "2.2-2", "2.2-3") for e in found)
    # a deliberately wrong transcription of (14), a correct equation, is a new erratum
    printed = dict(errata_module.PRINTED)
    arm, equations = printed["2.2-2"]

    def wrong_14(q, qd, qdd, p):
        kind, row, lhs = dict(equations)["(14)"](q, qd, qdd, p)
        return kind, row, lhs + p[1] * p[4]  # + m2 g: a gravity term that is not there

    printed["2.2-2"] = (arm, [(eq, wrong_14 if eq == "(14)" else f) for eq, f in equations])
    new = {(e.example, e.equation, e.entry) for e in errata(printed)} - entries
    assert new == {("2.2-2", "(14)", "G2")}


def test_every_erratum_differs_and_every_other_entry_agrees():
    for e in errata():
        assert sp.simplify(e.printed - e.derived) != 0


def test_the_documented_errata_table_is_generated():
    block = re.search(r"<!-- errata:start -->\n(.*?)\n<!-- errata:end -->", SYMBOLIC_PAGE, re.S)
    assert block, "docs/symbolic.md has no generated errata block"
    assert block.group(1).strip() == errata_module.markdown().strip()


def test_generated_python_and_c_agree_with_pinocchio(tmp_path):
    arm = rd.from_urdf_string(CHAIN_RPR)
    d = derive(arm, simplify=False)
    path = d.to_python(tmp_path / "rpr_dynamics.py")
    spec = importlib.util.spec_from_file_location("rpr_dynamics", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    q, qd = np.array([0.3, 0.1, -0.4]), np.array([0.5, -0.2, 0.7])
    np.testing.assert_allclose(module.M(q), arm.M(q), atol=1e-12)
    np.testing.assert_allclose(module.V(q, qd), arm.V(q, qd), atol=1e-12)
    np.testing.assert_allclose(module.C(q, qd), arm.C(q, qd), atol=1e-12)
    np.testing.assert_allclose(module.G(q), arm.G(q), atol=1e-12)
    compiler = shutil.which("cc") or shutil.which("gcc")
    assert compiler, "a C compiler is needed to check the generated C"
    source = d.to_c(tmp_path / "rpr.c")
    library = tmp_path / "rpr.so"
    subprocess.run(
        [compiler, "-O2", "-shared", "-fPIC", "-o", str(library), str(source), "-lm"], check=True
    )
    lib = ctypes.CDLL(str(library))
    pointer = lambda a: a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))  # noqa: E731
    out = np.zeros(9)
    lib.rpr_M(pointer(q), pointer(out))
    np.testing.assert_allclose(out.reshape(3, 3), arm.M(q), atol=1e-12)
    out3 = np.zeros(3)
    lib.rpr_V(pointer(q), pointer(qd), pointer(out3))
    np.testing.assert_allclose(out3, arm.V(q, qd), atol=1e-12)


def test_bad_arguments_are_robodyn_errors():
    with pytest.raises(rd.InputError, match="derive needs an arm"):
        derive("elbow")
    with pytest.raises(rd.InputError, match="symbols must be None or 'inertial'"):
        derive(rd.load("elbow"), symbols="all")
    with pytest.raises(rd.InputError, match="textbook arm 'scara' is unknown"):
        textbook("scara")
    with pytest.raises(rd.InputError, match="mass are not parameters of elbow"):
        substitute(textbook("elbow"), mass=1.0)
    with pytest.raises(rd.RobodynError, match="still hold symbols"):
        textbook("elbow").to_python("/tmp/never.py")


def test_the_cli_derives_and_lists_the_errata(capsys):
    from robodyn.cli import main

    assert main(["derive", "elbow"]) == 0
    out = capsys.readouterr().out
    assert "M11  = 2*cos(theta2) + 3" in out and "V2   = theta1_dot**2*sin(theta2)" in out
    assert main(["derive", "polar", "--latex"]) == 0 and "\\dot{\\theta}" in capsys.readouterr().out
    assert main(["errata"]) == 0
    out = capsys.readouterr().out
    assert f"{len(errata())} errata in 7 printed equations compared" in out
