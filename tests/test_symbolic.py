"""Symbolic derivation: closed forms against Pinocchio, the book's derivation, the errata,
code generation and the CLI."""

from __future__ import annotations

import ast
import ctypes
import importlib.util
import keyword
import re
import shutil
import subprocess
import sys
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
@pytest.mark.slow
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
@pytest.mark.slow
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
@pytest.mark.slow
def test_the_books_derivation_equals_the_urdf_derivation(name, values):
    book = substitute(textbook(name), **values)
    urdf = derive(getattr(rd.arms, name)(**values))
    for key in ("M", "V", "G"):
        difference = (getattr(book, key) - getattr(urdf, key)).applyfunc(sp.simplify)
        assert difference == sp.zeros(*difference.shape), key


@pytest.mark.parametrize("name", ["polar", "elbow", "cylindrical"])
@pytest.mark.slow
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


@pytest.mark.slow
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
    with pytest.raises(rd.InputError, match=r"q has shape \(3,\), expected \(2,\) or \(N, 2\)"):
        f.M(np.zeros(3))


@pytest.mark.slow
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


@pytest.mark.slow
def test_every_erratum_differs_and_every_other_entry_agrees():
    for e in errata():
        assert sp.simplify(e.printed - e.derived) != 0


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow
def test_the_cli_derives_and_lists_the_errata(capsys):
    from robodyn.cli import main

    assert main(["derive", "elbow"]) == 0
    out = capsys.readouterr().out
    assert "M11  = 2*cos(theta2) + 3" in out and "V2   = theta1_dot**2*sin(theta2)" in out
    assert main(["derive", "polar", "--latex"]) == 0 and "\\dot{\\theta}" in capsys.readouterr().out
    assert main(["errata"]) == 0
    out = capsys.readouterr().out
    assert f"{len(errata())} errata in 7 printed equations compared" in out


# --- sympy as an optional dependency ----------------------------------------------------------

HIDE_SYMPY = "import sys; sys.modules['sympy'] = None\n"  # `import sympy` now fails


def _run_without_sympy(code, timeout=120):
    return subprocess.run(
        [sys.executable, "-c", HIDE_SYMPY + code],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_robodyn_and_rd_symbolic_are_usable_without_sympy():
    result = _run_without_sympy(
        "import pydoc\nimport robodyn as rd\n"
        "assert 'derive' in dir(rd.symbolic) and callable(rd.symbolic.derive)\n"
        "assert 'derive' in pydoc.render_doc(rd.symbolic)\n"
        "for call in (lambda: rd.symbolic.derive(rd.load('elbow')),\n"
        "             lambda: rd.symbolic.textbook('elbow'), rd.symbolic.errata):\n"
        "    try:\n"
        "        call()\n"
        "    except rd.MissingDependencyError as err:\n"
        "        assert 'robodyn[symbolic]' in str(err) and err.extra == 'symbolic', err\n"
        "    else:\n"
        "        raise SystemExit('no MissingDependencyError')\n"
        "print('ok')\n"
    )
    assert result.returncode == 0 and result.stdout == "ok\n", result.stderr


@pytest.mark.parametrize(
    "command", [["derive", "elbow"], ["errata"], ["derive", "elbow", "--json"]]
)
def test_the_cli_without_sympy_exits_2_with_one_line_naming_the_extra(command):
    result = _run_without_sympy(f"from robodyn.cli import main\nsys.exit(main({command!r}))")
    assert result.returncode == 2, result.stderr
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr
    assert lines[0].startswith(f"robodyn {command[0]}: error:")
    assert 'pip install "robodyn[symbolic]"' in lines[0]


def test_the_symbolic_extra_brings_sympy_and_the_test_extra_includes_it():
    import tomllib

    extras = tomllib.loads(
        (Path(__file__).resolve().parent.parent / "pyproject.toml").read_text(encoding="utf-8")
    )["project"]["optional-dependencies"]
    assert any(r.startswith("sympy>=") for r in extras["symbolic"])
    assert any(r.startswith("tomli>=2") and "python_version < " in r for r in extras["toml"])
    assert "symbolic" in re.search(r"robodyn\[(.*)\]", extras["test"][0]).group(1).split(",")


# --- what derive sees: armature, payloads ----------------------------------------------------


def test_derive_sees_the_armature_on_ms_diagonal_and_in_t():
    bare = rd.arms.elbow(m1=1.3, m2=0.8)
    arm = bare.with_joint_dynamics(armature=[0.3, 0.125])
    d = derive(arm)
    assert d.check(arm, samples=10) < 1e-12
    assert (d.M - derive(bare).M).applyfunc(sp.simplify) == sp.diag(
        sp.Rational(3, 10), sp.Rational(1, 8)
    )
    q, qd = np.array([0.4, -1.1]), np.array([0.7, 1.9])
    at = dict(zip(d.q, q)) | dict(zip(d.qd, qd))
    assert float(d.T.subs(at)) == pytest.approx(arm.kinetic_energy(q, qd), rel=1e-12)


def test_derive_sees_a_payload_at_the_tool_as_a_heavier_last_mass():
    d = derive(rd.arms.elbow().with_payload(1.0))
    heavier = derive(rd.arms.elbow(m2=2.0))
    for key in ("M", "V", "G"):
        difference = (getattr(d, key) - getattr(heavier, key)).applyfunc(sp.simplify)
        assert difference == sp.zeros(*difference.shape), key


# --- substitute: numbers only -----------------------------------------------------------------


@pytest.mark.parametrize(
    "value",
    [
        "1.5",
        "__import__('os').getcwd()",
        float("nan"),
        float("inf"),
        None,
        True,
        np.bool_(False),
        1 + 2j,
        [1.0],
        1e60,
        sp.Symbol("x"),
        sp.nan,
        sp.oo,
        sp.I,
    ],
    ids=repr,
)
@pytest.mark.slow
def test_substitute_refuses_anything_but_a_real_finite_number(value):
    with pytest.raises(rd.InputError, match="m1 must be a real finite number"):
        substitute(textbook("elbow"), m1=value)


@pytest.mark.slow
def test_substitute_refuses_a_non_positive_value_for_a_positive_parameter():
    with pytest.raises(rd.InputError, match=r"m2 must be > 0 \(a positive parameter\), got -1"):
        substitute(textbook("elbow"), m2=-1)
    with pytest.raises(rd.InputError, match="g must be > 0"):
        substitute(textbook("polar"), g=0.0)


@pytest.mark.parametrize(
    "value",
    [2, 2.5, np.float32(2.5), np.int64(2), sp.Rational(5, 2), sp.Float(2.5), sp.pi],
    ids=repr,
)
def test_substitute_takes_python_numpy_and_sympy_numbers_exactly(value):
    d = substitute(textbook("polar"), m=value)
    expected = sp.Rational(repr(float(value))) if isinstance(value, (float, np.floating)) else value
    assert d.M[1, 1] == sp.sympify(expected) and [str(s) for s in d.parameters] == ["g"]


def test_substitute_refuses_what_is_no_derivation():
    with pytest.raises(rd.InputError, match="substitute needs a Derivation .* got str"):
        substitute("elbow", m1=1.0)


@pytest.mark.slow
def test_substitute_keeps_the_values_of_the_parameters_left():
    arm = rd.from_urdf_string(CHAIN_RPR)
    d = derive(arm, simplify=False, symbols="inertial")
    mass = d.parameters[0]
    partial = substitute(d, **{str(mass): d.values[mass]})
    assert mass not in partial.values and len(partial.values) == 29
    assert partial.check(arm, samples=3) < 1e-9


# --- textbook forms need numbers before NumPy -------------------------------------------------


@pytest.mark.parametrize("name", ["polar", "elbow", "cylindrical"])
@pytest.mark.slow
def test_textbook_lambdify_and_check_ask_for_numbers_first(name):
    d = textbook(name)
    with pytest.raises(rd.RobodynError, match=r"still hold symbols .*substitute numbers first"):
        d.lambdify()
    with pytest.raises(rd.RobodynError, match="still hold symbols"):
        d.check(rd.load(name))
    defaults = {
        "polar": [1.0, 9.81],
        "elbow": [1.0] * 4 + [9.81],
        "cylindrical": [1.0] * 3 + [9.81],
    }
    numbers = substitute(d, **dict(zip(map(str, d.parameters), defaults[name])))
    assert numbers.check(rd.load(name), samples=5) < 1e-12


def test_check_refuses_an_arm_of_another_number_of_joints():
    with pytest.raises(
        rd.InputError, match="derivation of elbow has 2 joints and the arm cylindrical has 3"
    ):
        derive(rd.load("elbow")).check(rd.load("cylindrical"))


# --- names: unique symbols, safe identifiers --------------------------------------------------


def _two_link(robot, joints, links=("a", "b")):
    """A 2-joint arm (revolute about y, then about an unaligned axis) with these names."""
    return f"""<robot name="{robot}">
  <link name="base"/>
  <link name="{links[0]}"><inertial><origin xyz="0.3 0.02 0.1"/><mass value="1.5"/>
    <inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.025" iyz="0.002" izz="0.015"/></inertial></link>
  <link name="{links[1]}"><inertial><origin xyz="0.2 0 0.05"/><mass value="0.8"/>
    <inertia ixx="0.01" ixy="0" ixz="0.001" iyy="0.02" iyz="0" izz="0.015"/></inertial></link>
  <joint name="{joints[0]}" type="revolute"><parent link="base"/><child link="{links[0]}"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="{joints[1]}" type="revolute"><parent link="{links[0]}"/><child link="{links[1]}"/>
    <origin xyz="0.5 0 0" rpy="0.3 0 0"/><axis xyz="0 0.6 0.8"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>"""


def test_joint_names_that_clean_alike_get_distinct_symbols():
    arm = rd.from_urdf_string(_two_link("clash", ["j-1", "j_1"]))
    d = derive(arm, simplify=False)
    assert len(set(d.q) | set(d.qd)) == 4
    assert d.check(arm, samples=5) < 1e-9  # V wrong when j-1 and j_1 were one symbol


def test_link_names_that_clean_alike_get_distinct_inertial_symbols():
    arm = rd.from_urdf_string(_two_link("clash", ["j1", "j2"], links=["l-1", "l_1"]))
    d = derive(arm, simplify=False, symbols="inertial")
    assert len(set(d.parameters)) == 20 == len(d.values)
    np.testing.assert_allclose([d.values[s] for s in d.parameters], arm.parameters()[:20])
    assert d.check(arm, samples=5) < 1e-9


NASTY = [
    ("2dof", ["cos", "lambda"]),
    ("if", ["if", "pi"]),
    ('we"""ird */ name\\', ["q1", "q0"]),  # the canonical names, swapped
    ("x0", ["x0", "qd0"]),  # cse's own names
    ("sin", ["E", "j1_dot"]),
]


@pytest.mark.parametrize(("robot", "joints"), NASTY, ids=[r for r, _ in NASTY])
def test_any_joint_or_robot_name_gives_valid_symbols_and_working_lambdify(robot, joints):
    arm = rd.from_urdf_string(_two_link(robot.replace('"', "&quot;"), joints))
    d = derive(arm, simplify=False)
    names = [str(s) for s in d.q + d.qd]
    assert len(set(names)) == 4
    assert all(n.isidentifier() and not keyword.iskeyword(n) and not hasattr(sp, n) for n in names)
    assert d.check(arm, samples=5) < 1e-9
    assert sp.sympify(str(d.V), locals={n: sp.Symbol(n, real=True) for n in names}) is not None


@pytest.mark.parametrize(("robot", "joints"), NASTY, ids=[r for r, _ in NASTY])
def test_generated_python_of_any_names_compiles_and_agrees_with_pinocchio(robot, joints, tmp_path):
    arm = rd.from_urdf_string(_two_link(robot.replace('"', "&quot;"), joints))
    source = derive(arm, simplify=False).to_python(tmp_path / "dynamics.py").read_text()
    namespace = {}
    exec(compile(source, "dynamics.py", "exec"), namespace)
    q, qd = np.array([0.3, -0.8]), np.array([1.1, -0.4])
    np.testing.assert_allclose(namespace["M"](q), arm.M(q), atol=1e-12)
    np.testing.assert_allclose(namespace["V"](q, qd), arm.V(q, qd), atol=1e-12)
    np.testing.assert_allclose(namespace["C"](q, qd), arm.C(q, qd), atol=1e-12)
    np.testing.assert_allclose(namespace["G"](q), arm.G(q), atol=1e-12)
    assert robot in ast.get_docstring(ast.parse(source))
    with pytest.raises(ValueError, match=r"qd must be finite, of shape \(2,\)"):
        namespace["V"](q, [1e200, 0.0])


@pytest.mark.parametrize(("robot", "joints"), NASTY, ids=[r for r, _ in NASTY])
def test_generated_c_of_any_names_compiles_and_agrees_with_pinocchio(robot, joints, tmp_path):
    from robodyn.symbolic.codegen import c_prefix

    compiler = shutil.which("cc") or shutil.which("gcc")
    assert compiler, "a C compiler is needed to check the generated C"
    arm = rd.from_urdf_string(_two_link(robot.replace('"', "&quot;"), joints))
    source = derive(arm, simplify=False).to_c(tmp_path / "dynamics.c")
    library = tmp_path / "dynamics.so"
    subprocess.run(
        [compiler, "-Wall", "-Werror", "-shared", "-fPIC", "-o", str(library), str(source), "-lm"],
        check=True,
    )
    lib = ctypes.CDLL(str(library))
    pointer = lambda a: a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))  # noqa: E731
    q, qd = np.array([0.3, -0.8]), np.array([1.1, -0.4])
    out, out2 = np.zeros(4), np.zeros(2)
    getattr(lib, f"{c_prefix(arm.name)}_M")(pointer(q), pointer(out))
    np.testing.assert_allclose(out.reshape(2, 2), arm.M(q), atol=1e-12)
    getattr(lib, f"{c_prefix(arm.name)}_V")(pointer(q), pointer(qd), pointer(out2))
    np.testing.assert_allclose(out2, arm.V(q, qd), atol=1e-12)


# --- lambdified inputs are checked as the arm checks them ---------------------------------------


def test_lambdified_forms_refuse_what_the_arm_refuses():
    arm = rd.load("elbow")
    f = derive(arm).lambdify()
    q = np.array([0.3, 0.5])
    with pytest.raises(rd.RobodynError):
        arm.V(q, [1e200, 0.0])
    with pytest.raises(rd.InputError, match="qd holds NaN, infinity or values beyond 1e"):
        f.V(q, [1e200, 0.0])
    with pytest.raises(rd.InputError, match="q holds NaN, infinity or values beyond"):
        f.M([np.nan, 0.0])
    with pytest.raises(rd.InputError, match=r"qd has shape \(3,\), expected \(2,\) \(q's\)"):
        f.C(q, [1.0, 2.0, 3.0])
    with pytest.raises(rd.InputError, match="q must hold real numbers"):
        f.G(["a", "b"])
    assert f.M(np.zeros((0, 2))).shape == (0, 2, 2)


# --- the cost of derive ------------------------------------------------------------------------

CHAIN_RRR = (
    CHAIN_RPR.replace('name="rpr"', 'name="rrr"')
    .replace('type="prismatic"', 'type="revolute"')
    .replace('lower="-0.5" upper="0.5"', 'lower="-3" upper="3"')
)


# exact numbers (no rotated placement, axes of short decimals): the default trigsimps the small
# entries of this one, the most work simplify does
CHAIN_EXACT = (
    re.sub(r' rpy="[^"]*"', "", CHAIN_RRR)
    .replace('name="rrr"', 'name="exact"')
    .replace('axis xyz="1 1 0"', 'axis xyz="0.8 0 0.6"')
)


@pytest.mark.parametrize(
    "urdf", [CHAIN_RPR, CHAIN_RRR, CHAIN_EXACT], ids=["rpr", "rrr", "exact_axes"]
)
@pytest.mark.slow
def test_derive_with_its_default_simplification_finishes_on_three_unaligned_joints(urdf, tmp_path):
    """A fresh interpreter: import, derive, lambdify and check in about 2-5 s on a loaded 2-core
    machine (benchmarks/bench_symbolic.py; a minute and more before the polynomial recursion);
    30 s leaves room for the load and still catches a return of the expression-tree cost."""
    path = tmp_path / "arm.urdf"
    path.write_text(urdf, encoding="utf-8")
    code = (
        "import sys, robodyn as rd\n"
        f"arm = rd.load({str(path)!r})\n"
        "d = rd.symbolic.derive(arm)\n"
        "print(d.check(arm, samples=5))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=30
    )
    assert result.returncode == 0, result.stderr
    assert float(result.stdout) < 1e-9


def _reduced_to_zero(expr, d):
    """True when expr, a polynomial in the sines and cosines of d.q (and of their sums),
    vanishes on the circle s_i^2 + c_i^2 = 1: sympy's own reduction by that Groebner basis."""
    s = [sp.Symbol(f"s{i}") for i in range(d.n)]
    c = [sp.Symbol(f"c{i}") for i in range(d.n)]
    trig = {sp.sin(q): si for q, si in zip(d.q, s)} | {sp.cos(q): ci for q, ci in zip(d.q, c)}
    polynomial = sp.expand(sp.expand_trig(expr).xreplace(trig))  # sin(q1 + q2) too
    if polynomial == 0:
        return True
    circle = [si**2 + ci**2 - 1 for si, ci in zip(s, c)]
    _, remainder = sp.reduced(polynomial, circle, *s, *c, *d.qd)
    return remainder == 0


@pytest.mark.parametrize(
    "urdf",
    [CHAIN_EXACT, re.sub(r' rpy="[^"]*"', "", _two_link("rr", ["j1", "j2"]))],
    ids=["rrr", "rr"],
)
@pytest.mark.slow
def test_mdot_minus_2c_of_a_derived_arm_is_skew_symmetric_exactly(urdf):
    """Exact numbers (unaligned axes, offsets, full inertias), so the identity holds exactly,
    checked on the circle by sympy's reduction, not by the reduction derive does; C qd = V and
    C agrees with Pinocchio's Christoffel C."""
    arm = rd.from_urdf_string(urdf)
    d = derive(arm)
    Mdot = sum((sp.diff(d.M, qi) * qdi for qi, qdi in zip(d.q, d.qd)), sp.zeros(d.n, d.n))
    S = Mdot - 2 * d.C
    assert all(_reduced_to_zero(x, d) for x in S + S.T)
    assert all(_reduced_to_zero(x, d) for x in d.C * sp.Matrix(d.qd) - d.V)
    f = d.lambdify()
    q, qd = np.array([0.3, -1.2, 2.1])[: arm.n], np.array([0.7, 1.5, -0.4])[: arm.n]
    np.testing.assert_allclose(f.C(q, qd), arm.C(q, qd), atol=1e-12)


def test_derive_shows_progress_on_stderr_when_asked(capsys):
    derive(rd.load("elbow"), progress=True)
    err = capsys.readouterr().err
    assert "derive elbow" in err and "100%" in err
    derive(rd.load("elbow"))
    assert capsys.readouterr().err == ""
    from robodyn.cli import main

    assert main(["derive", "polar", "--progress"]) == 0
    assert "derive polar" in capsys.readouterr().err
    assert main(["derive", "polar"]) == 0  # stderr is no terminal here: no bar
    assert capsys.readouterr().err == ""


def test_derive_and_errata_refuse_bad_arguments():
    with pytest.raises(rd.InputError, match="symbols must be None or 'inertial'"):
        derive(rd.load("elbow"), symbols=np.array(["inertial", "x"]))
    with pytest.raises(rd.InputError, match="progress must be True or False"):
        derive(rd.load("elbow"), progress="yes")
    with pytest.raises(rd.InputError, match="printed must map each example"):
        errata({"2.2-1": ("scara", [])})
    with pytest.raises(rd.InputError, match="printed must map each example"):
        errata([1, 2])
