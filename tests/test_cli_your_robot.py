"""The command line on your own robot: ``--package-dir`` for its package:// meshes, ``--lock``
for joints held fixed, a velocity overrun said once, and every verb on a MuJoCo (MJCF) file,
checked against the two-link arm's closed forms (M and G from its kinetic and potential
energy, the tip's position and Jacobian from its geometry)."""

from __future__ import annotations

import base64
import json
import re
import struct
import warnings

import numpy as np
import pandas
import pytest
from test_cli_errors import assert_one_line_error

import robodyn as rd
from robodyn.cli import main
from robodyn.cli.simulate import SPEEDING

#: The two links: masses [kg], lengths [m], centres of mass along each link [m], inertias
#: about the hinge's axis through the centre of mass [kg m^2], the shoulder's height [m], and
#: the motors' gear and control range (their effort limit: gear * ctrl).
M1, M2, L1, L2, C1, C2, I1, I2, H = 2.0, 1.0, 0.4, 0.3, 0.2, 0.15, 0.03, 0.01, 0.5
GEAR, CTRL = (50.0, 20.0), 1.0
#: Joint ranges [rad].
RANGE = ((-2.5, 2.5), (-2.0, 2.0))
G0 = 9.81

#: A planar two-link arm in the x-z plane: hinges about -y (a positive angle lifts the link
#: from +x toward +z), an <inertial> in each body, ranges, motors with gear and ctrlrange.
MJCF = f"""<mujoco model="two_link">
  <compiler angle="radian"/>
  <worldbody>
    <body name="link1" pos="0 0 {H}">
      <joint name="shoulder" type="hinge" axis="0 -1 0" range="{RANGE[0][0]} {RANGE[0][1]}"/>
      <inertial pos="{C1} 0 0" mass="{M1}" diaginertia="0.01 {I1} {I1}"/>
      <geom type="capsule" fromto="0 0 0 {L1} 0 0" size="0.03"/>
      <body name="link2" pos="{L1} 0 0">
        <joint name="elbow" type="hinge" axis="0 -1 0" range="{RANGE[1][0]} {RANGE[1][1]}"/>
        <inertial pos="{C2} 0 0" mass="{M2}" diaginertia="0.005 {I2} {I2}"/>
        <geom type="capsule" fromto="0 0 0 {L2} 0 0" size="0.025"/>
        <site name="tip" pos="{L2} 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="shoulder" gear="{GEAR[0]}" ctrlrange="-{CTRL} {CTRL}"/>
    <motor joint="elbow" gear="{GEAR[1]}" ctrlrange="-{CTRL} {CTRL}"/>
  </actuator>
</mujoco>
"""


def mass_matrix(q):
    """M(q) of the two-link arm from its kinetic energy."""
    c2 = np.cos(q[1])
    m11 = I1 + I2 + M1 * C1**2 + M2 * (L1**2 + C2**2 + 2 * L1 * C2 * c2)
    m12 = I2 + M2 * (C2**2 + L1 * C2 * c2)
    return np.array([[m11, m12], [m12, I2 + M2 * C2**2]])


def gravity(q):
    """G(q) = dP/dq, P = g (m1 C1 sin q1 + m2 (L1 sin q1 + C2 sin(q1 + q2)))."""
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    return G0 * np.array([(M1 * C1 + M2 * L1) * c1 + M2 * C2 * c12, M2 * C2 * c12])


def tip(q):
    """The tip's position in the world [m]."""
    a, b = q[0], q[0] + q[1]
    return np.array([L1 * np.cos(a) + L2 * np.cos(b), 0.0, H + L1 * np.sin(a) + L2 * np.sin(b)])


def tip_jacobian(q):
    """d tip / dq, rows x, z."""
    a, b = q[0], q[0] + q[1]
    return np.array(
        [
            [-L1 * np.sin(a) - L2 * np.sin(b), -L2 * np.sin(b)],
            [L1 * np.cos(a) + L2 * np.cos(b), L2 * np.cos(b)],
        ]
    )


@pytest.fixture
def model(tmp_path):
    path = tmp_path / "two_link.xml"
    path.write_text(MJCF)
    return path


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def ok(capsys, *argv):
    code, out, err = run(capsys, *argv)
    assert code == 0, err
    return out, err


Q = np.array([0.3, 0.7])


# --- every verb on an MJCF file -------------------------------------------------------------


def test_dynamics_of_an_mjcf_file_is_the_closed_form(capsys, model):
    out, _ = ok(capsys, "dynamics", model, "--q", *Q, "--json")
    terms = json.loads(out)
    assert terms["joints"] == ["shoulder", "elbow"]
    np.testing.assert_allclose(terms["M"], mass_matrix(Q), atol=1e-12)
    np.testing.assert_allclose(terms["G"], gravity(Q), atol=1e-12)


def test_check_of_an_mjcf_file_passes(capsys, model):
    out, _ = ok(capsys, "check", model, "--samples", 20, "--json")
    assert json.loads(out)["ok"] is True


def test_taskspace_of_an_mjcf_file_is_the_tips_geometry(capsys, model):
    out, _ = ok(capsys, "taskspace", model, "--q", *Q, "--json")
    terms = json.loads(out)
    assert terms["frame"] == "tip" and terms["axes"] == ["x", "z"]  # a planar arm
    np.testing.assert_allclose(np.array(terms["pose"])[:3, 3], tip(Q), atol=1e-12)
    np.testing.assert_allclose(terms["J"], tip_jacobian(Q), atol=1e-12)


def test_ik_of_an_mjcf_file_puts_the_tip_at_the_target(capsys, model):
    target = tip(np.array([0.5, -0.9]))
    out, _ = ok(capsys, "ik", model, "--xyz", *target)
    (q,) = re.findall(r"^q\s+= \[(.*)\]$", out, flags=re.M)
    q = np.array([float(v) for v in q.split(",")])
    np.testing.assert_allclose(tip(q), target, atol=1e-9)
    assert "within limits   = yes" in out
    for value, (low, high) in zip(q, RANGE):
        assert low <= value <= high


def test_simulate_an_mjcf_file_held_at_q0_needs_exactly_gravity(capsys, model, tmp_path):
    q0 = ["--q0", *Q, "--q1", *Q]
    csv = tmp_path / "run.csv"
    ok(
        capsys,
        "simulate",
        model,
        "--controller",
        "pd-gravity",
        *q0,
        "--duration",
        0.2,
        "--no-progress",
        "--csv",
        csv,
    )
    run = pandas.read_csv(csv)
    q = run[["q_shoulder", "q_elbow"]].to_numpy()
    tau = run[["tau_shoulder", "tau_elbow"]].to_numpy()
    np.testing.assert_allclose(q, np.broadcast_to(Q, q.shape), atol=1e-12)
    np.testing.assert_allclose(tau, np.broadcast_to(gravity(Q), tau.shape), atol=1e-9)


def test_simulate_an_mjcf_file_under_its_motors_limits(capsys, model, tmp_path):
    csv = tmp_path / "run.csv"
    argv = ["simulate", model, "--controller", "pd", "--Kp", 2000, "--Kv", 50, "--limits"]
    out, _ = ok(capsys, *argv, "--duration", 0.3, "--no-progress", "--csv", csv)
    run = pandas.read_csv(csv)
    effort = np.array(GEAR) * CTRL  # MuJoCo's motor: gear times the control range
    peak = np.abs(run[["tau_shoulder", "tau_elbow"]].to_numpy()).max(axis=0)
    np.testing.assert_allclose(peak, effort, rtol=0, atol=1e-12)  # the clip acting
    assert re.search(r"saturated\s+= [1-9][\d.]*% of samples", out), out


def test_show_writes_a_page_of_an_mjcf_file(capsys, model, tmp_path):
    pytest.importorskip("meshcat")
    page = tmp_path / "arm.html"
    out, _ = ok(capsys, "show", model, "--q", *Q, "--html", page)
    assert "wrote" in out and page.stat().st_size > 1000


def test_lock_on_an_mjcf_file_leaves_the_free_joints_block(capsys, model):
    out, _ = ok(capsys, "dynamics", model, "--q", Q[0], "--lock", f"elbow={Q[1]}", "--json")
    terms = json.loads(out)
    assert terms["joints"] == ["shoulder"]
    np.testing.assert_allclose(terms["M"], mass_matrix(Q)[:1, :1], atol=1e-12)
    np.testing.assert_allclose(terms["G"], gravity(Q)[:1], atol=1e-12)


def test_derive_of_an_mjcf_file_is_the_closed_form(capsys, model):
    pytest.importorskip("sympy")
    import sympy

    out, _ = ok(capsys, "derive", model, "--json")
    terms = json.loads(out)
    symbols = sympy.symbols(terms["q"])
    values = dict(zip(symbols, Q))
    M = np.array([[float(sympy.sympify(e).subs(values)) for e in row] for row in terms["M"]])
    np.testing.assert_allclose(M, mass_matrix(Q), atol=1e-12)


def test_arms_help_names_list_urdf_and_mjcf(capsys):
    for verb in ("dynamics", "check", "simulate", "show", "taskspace", "ik", "derive"):
        with pytest.raises(SystemExit):
            main([verb, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        assert "'robodyn list'" in text and "URDF file" in text and "MJCF .xml" in text, verb
        assert "--package-dir DIR" in text and "--lock NAME=VALUE" in text, verb


# --- --lock -------------------------------------------------------------------------------------


def test_lock_gives_the_full_arms_rows_and_columns(capsys):
    full = rd.load("ur5")
    q = np.array([0.1, -0.7, 1.1, 0.4, -0.3, 0.9])
    held = ["--lock", f"wrist_2_joint={float(q[4])!r}", "--lock", f"elbow_joint={float(q[2])!r}"]
    keep = [0, 1, 3, 5]
    out, _ = ok(capsys, "dynamics", "ur5", "--q", *map(repr, q[keep].tolist()), *held, "--json")
    terms = json.loads(out)
    assert terms["joints"] == [full.joint_names[j] for j in keep]
    np.testing.assert_allclose(terms["M"], full.M(q)[np.ix_(keep, keep)], atol=1e-12)
    np.testing.assert_allclose(terms["G"], full.G(q)[keep], atol=1e-12)


#: pyproject.toml ignores the <mimic> warning in tests; these look at it.
shows_mimic = pytest.mark.filterwarnings("always:.*carr(y|ies) <mimic>")


@shows_mimic
def test_pandas_mimic_warning_points_at_lock(capsys):
    _, err = ok(capsys, "dynamics", "panda", "--q", *[0.0] * 9)
    assert "carries <mimic>" in err and "fix them with --lock NAME=VALUE" in err, err
    assert "rd.load" not in err


@shows_mimic
def test_locking_pandas_fingers_is_quiet_about_their_mimic(capsys):
    fingers = ["--lock", "panda_finger_joint1=0.02", "--lock", "panda_finger_joint2=0.02"]
    _, err = ok(capsys, "dynamics", "panda", "--q", *[0.0] * 7, *fingers)
    assert "mimic" not in err, err


VALID = "valid joints of elbow: theta1, theta2"


@pytest.mark.parametrize(
    ("locks", "message"),
    [
        (["theta1"], rf"--lock expects NAME=VALUE.*got 'theta1'; {VALID}"),
        (["theta1=abc"], rf"--lock expects NAME=VALUE.*got 'theta1=abc'; {VALID}"),
        (["=0.5"], rf"--lock expects NAME=VALUE.*; {VALID}"),
        (["theta1=nan"], rf"--lock expects NAME=VALUE.*finite.*; {VALID}"),
        (["shoulder=0.5"], rf"--lock shoulder=0.5: elbow has no joint 'shoulder'; {VALID}"),
        (["theta2=4"], r"--lock theta2=4: 4 is outside theta2's limits \[-3.14159, 3.14159\]"),
        (["theta1=0", "theta1=1"], r"--lock theta1 is given twice"),
        (["theta1=0", "theta2=1"], rf"--lock locks every joint of elbow.*; {VALID}"),
    ],
)
@pytest.mark.parametrize("verb", ["dynamics", "simulate", "ik"])
def test_a_bad_lock_is_one_line_naming_the_valid_joints(capsys, locks, message, verb):
    flags = {"dynamics": ["--q", "0"], "simulate": ["--duration", "0.01"], "ik": ["--xyz", 1, 0, 1]}
    argv = [verb, "elbow", *flags[verb], *[x for pair in locks for x in ("--lock", pair)]]
    code, out, err = run(capsys, *argv)
    assert_one_line_error(code, err, message)
    assert out == ""


def test_a_lock_outside_the_files_range_names_the_range(capsys, model):
    code, _, err = run(capsys, "dynamics", model, "--q", 0, "--lock", "elbow=2.5")
    assert_one_line_error(code, err, r"outside elbow's limits \[-2, 2\]")


@pytest.mark.parametrize(
    ("verb", "flag"),
    [("dynamics", "--q"), ("taskspace", "--q"), ("simulate", "--q0"), ("ik", "--q0")],
)
def test_q_of_the_full_arm_after_a_lock_names_the_joints_left(capsys, verb, flag):
    target = ["--xyz", 1, 0, 1] if verb == "ik" else []
    code, _, err = run(capsys, verb, "elbow", "--lock", "theta2=0", flag, 0, 0, *target)
    assert_one_line_error(code, err, rf"{flag} has shape \(2,\), expected shape \(1,\) .*theta1\)")


def test_simulate_with_a_lock_runs_the_arm_left(capsys, tmp_path):
    csv = tmp_path / "run.csv"
    out, _ = ok(
        capsys,
        "simulate",
        "elbow",
        "--lock",
        "theta2=0.5",
        "--duration",
        0.2,
        "--no-progress",
        "--csv",
        csv,
    )
    assert "q0              = [0.]" in out
    assert list(pandas.read_csv(csv).columns[1:2]) == ["q_theta1"]


# --- --package-dir ---------------------------------------------------------------------------


def tetrahedron_stl():
    """A 5 cm tetrahedron as binary STL."""
    a, b, c, d = (0, 0, 0), (0.05, 0, 0), (0, 0.05, 0), (0, 0, 0.05)
    faces = [(a, c, b), (a, b, d), (a, d, c), (b, c, d)]
    out = bytearray(b"robodyn cli test".ljust(80, b" ")) + struct.pack("<I", len(faces))
    for face in faces:
        out += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *v) for v in face)
        out += b"\0\0"
    return bytes(out)


URDF = """<robot name="one_link">
  <link name="base"/>
  <link name="arm">
    <inertial><origin xyz="0.1 0 0"/><mass value="1"/>
      <inertia ixx="0.001" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="package://my_arm/meshes/tet.stl"/></geometry></visual>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="3"/></joint>
</robot>
"""


@pytest.fixture
def user_robot(tmp_path, monkeypatch):
    """(the URDF outside its package, the folder holding the package my_arm)."""
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    src = tmp_path / "ws" / "src"
    (src / "my_arm" / "meshes").mkdir(parents=True)
    (src / "my_arm" / "meshes" / "tet.stl").write_bytes(tetrahedron_stl())
    urdf = tmp_path / "robot" / "one_link.urdf"
    urdf.parent.mkdir()
    urdf.write_text(URDF)
    return urdf, src


def test_show_finds_the_meshes_through_package_dir(capsys, user_robot, tmp_path):
    pytest.importorskip("meshcat")
    urdf, src = user_robot
    page = tmp_path / "page.html"
    code, _, err = run(capsys, "show", urdf, "--html", page)
    # found nowhere without it; the error says the flag, not rd.load's argument
    assert_one_line_error(code, err, r"no package 'my_arm'.*give the folder .* --package-dir DIR")
    assert not page.exists()
    empty = tmp_path / "empty"
    empty.mkdir()
    ok(capsys, "show", urdf, "--package-dir", empty, "--package-dir", src, "--html", page)
    # the page carries the mesh: the STL's bytes in one of its base64-encoded commands
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", page.read_text())
    assert any(tetrahedron_stl() in base64.b64decode(blob) for blob in blobs)


def test_simulate_checks_the_meshes_before_the_run_and_finds_them_given(capsys, user_robot):
    urdf, src = user_robot
    pytest.importorskip("meshcat")
    page, csv = urdf.parent / "run.html", urdf.parent / "run.csv"
    argv = ["simulate", urdf, "--duration", 0.05, "--no-progress", "--html", page, "--csv", csv]
    code, _, err = run(capsys, *argv)
    assert_one_line_error(code, err, "my_arm")
    assert not csv.exists()  # refused before the run
    ok(capsys, *argv, "--package-dir", src)
    assert page.exists() and csv.exists()


def test_a_package_dir_that_is_no_folder_is_refused(capsys, user_robot):
    urdf, src = user_robot
    code, _, err = run(capsys, "dynamics", urdf, "--q", 0, "--package-dir", src / "nowhere")
    assert_one_line_error(code, err, r"--package-dir '.*nowhere' is no folder")


# --- the velocity limits: said once -------------------------------------------------------------


def test_a_velocity_overrun_is_said_once_in_the_summary_other_warnings_kept(capsys, tmp_path):
    arm = rd.load("elbow")
    limit = rd.Limits.from_arm(arm).velocities(arm.n)
    gains = ["--controller", "pd", "--Kp", 4000, "--Kv", 20, "--control-dt", 0.01]
    csv = tmp_path / "run.csv"
    out, err = ok(
        capsys,
        "simulate",
        "elbow",
        *gains,
        "--limits",
        "--duration",
        1,
        "--no-progress",
        "--csv",
        csv,
    )
    assert "velocity limits" not in err, err  # not also as a warning
    assert "is unstable on this arm" in err  # the sampled-gain warning stays
    (line,) = [line for line in out.splitlines() if line.startswith("velocity ")]
    qd = np.abs(pandas.read_csv(csv)[["qd_theta1", "qd_theta2"]].to_numpy()).max(axis=0)
    assert (qd > limit).all()
    for name, peak, j in zip(arm.joint_names, qd, range(arm.n)):
        shown = re.search(rf"{name} peak \|qd\| / limit = ([\d.]+) / ([\d.]+)", line)
        assert shown is not None, line
        assert float(shown[1]) == pytest.approx(peak, rel=1e-3)
        assert float(shown[2]) == pytest.approx(limit[j])
    # the run itself warns, so the command left it out: the same law in Python
    law = rd.control.PD(4000.0, 20.0, np.array([1.0, -0.75]))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rd.simulate(
            arm,
            np.zeros(2),
            np.zeros(2),
            1.0,
            controller=law,
            control_dt=0.01,
            limits=rd.Limits.from_arm(arm),
        )
    assert any(str(w.message).startswith(SPEEDING) for w in caught)
