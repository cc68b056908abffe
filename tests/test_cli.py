"""The robodyn command line."""

from __future__ import annotations

import base64
import json
import re
import subprocess
import sys

import numpy as np
import pytest

import robodyn as rd
from robodyn.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_dynamics_prints_m_v_g_readably(capsys):
    code, out, _ = run(capsys, "dynamics", "elbow", "--q", "0.3", "0.5", "--qd", "1", "-1")
    assert code == 0
    assert "elbow: 2 joints (theta1 [rad], theta2 [rad])" in out
    for label in ("M(q) =", "V(q, qd)", "G(q)", "C(q, qd) =", "F(qd)"):
        assert label in out
    assert "4.755165" in out  # M11 = (m1 + m2) a1^2 + m2 a2^2 + 2 m2 a1 a2 cos(theta2)
    assert not any(line.startswith("tau ") for line in out.splitlines()[2:])


def test_dynamics_json_matches_the_api(capsys):
    code, out, _ = run(
        capsys,
        "dynamics",
        "polar",
        "--q",
        "0.4",
        "1.2",
        "--qd",
        "0.5",
        "2",
        "--qdd",
        "1",
        "-1",
        "--json",
    )
    assert code == 0
    doc = json.loads(out)
    arm = rd.load("polar")
    q, qd, qdd = np.array([0.4, 1.2]), np.array([0.5, 2.0]), np.array([1.0, -1.0])
    assert doc["robot"] == "polar" and doc["joints"] == ["theta", "r"]
    np.testing.assert_allclose(doc["M"], arm.M(q))
    np.testing.assert_allclose(doc["V"], arm.V(q, qd))
    np.testing.assert_allclose(doc["G"], arm.G(q))
    np.testing.assert_allclose(doc["C"], arm.C(q, qd))
    np.testing.assert_allclose(doc["tau"], arm.inverse_dynamics(q, qd, qdd))


def test_dynamics_without_qd_takes_zero_velocity(capsys):
    code, out, _ = run(capsys, "dynamics", "cylindrical", "--q", "0", "1", "0.5", "--json")
    doc = json.loads(out)
    assert code == 0 and doc["qd"] == [0.0, 0.0, 0.0] and "C" not in doc and "tau" not in doc
    np.testing.assert_allclose(doc["G"], [0.0, 2 * 9.81, 0.0])


def test_dynamics_accepts_a_urdf_path_and_gravity(capsys, tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text(rd.arms.elbow_urdf(m1=2.0))
    code, out, _ = run(capsys, "dynamics", str(path), "--q", "0", "0", "--gravity", "1", "--json")
    assert code == 0
    np.testing.assert_allclose(json.loads(out)["G"], [2.0 + 1.0 + 1.0, 1.0])


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["dynamics", "ur5", "--q", "1", "2"],
            r"q has shape \(2,\), expected shape \(6,\) for ur5",
        ),
        (["dynamics", "ur6", "--q", "1"], "unknown robot 'ur6': did you mean 'ur5'"),
        (["dynamics", "elbow", "--q", "nan", "0"], "q holds NaN or infinity at joint theta1"),
        (["dynamics", "no/such.urdf", "--q", "0"], r"no URDF( or MJCF)? file at"),
        (["dynamics", "elbow", "--q", "0", "0", "--gravity", "-1"], "gravity must be"),
    ],
)
def test_bad_input_exits_2_with_the_message_and_no_traceback(capsys, argv, message):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert "Traceback" not in err
    assert re.search(message, err), err


def test_bad_usage_exits_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["dynamics", "elbow", "--q", "a", "b"])
    assert info.value.code == 2
    assert "invalid float value: 'a'" in capsys.readouterr().err


def test_list_prints_the_available_names(capsys):
    code, out, _ = run(capsys, "list")
    assert code == 0 and out.split() == rd.available()


@pytest.mark.slow
def test_console_script_runs_as_a_program():
    out = subprocess.run(
        [sys.executable, "-m", "robodyn.cli", "dynamics", "elbow", "--q", "0.3", "0.5"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0 and "M(q) =" in out.stdout
    bad = subprocess.run(
        [sys.executable, "-m", "robodyn.cli", "dynamics", "elbow", "--q", "1"],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2 and "Traceback" not in bad.stderr and "expected" in bad.stderr


def test_check_passes_on_the_elbow_arm(capsys):
    code, out, _ = run(capsys, "check", "elbow", "--samples", "50")
    assert code == 0
    assert "all properties hold" in out and "Mdot - 2C skew-symmetric" in out


def test_check_json_is_the_report(capsys):
    code, out, _ = run(capsys, "check", "polar", "--samples", "20", "--seed", "4", "--json")
    doc = json.loads(out)
    assert code == 0 and doc["ok"] is True and doc["seed"] == 4 and len(doc["items"]) == 9


NON_PHYSICAL = """<robot name="bad">
  <link name="base"/>
  <link name="rotor"><inertial><mass value="1"/>
    <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="-0.5"/></inertial></link>
  <joint name="spin" type="continuous"><parent link="base"/><child link="rotor"/>
    <axis xyz="0 0 1"/></joint>
</robot>"""


def test_check_fails_with_exit_1_naming_the_property(capsys, tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text(NON_PHYSICAL)
    code, _, err = run(capsys, "check", str(path), "--samples", "10")
    assert code == 2 and "not positive semi-definite" in err and "--no-validate-inertia" in err
    code, out, _ = run(capsys, "check", str(path), "--samples", "10", "--no-validate-inertia")
    assert code == 1
    assert "FAILED: inertia" in out


def test_check_rejects_zero_samples(capsys):
    code, _, err = run(capsys, "check", "elbow", "--samples", "0")
    assert code == 2 and "samples must be an integer in [1, 10000000], got 0" in err


def test_simulate_runs_the_default_computed_torque_motion(capsys, tmp_path):
    out, plot = tmp_path / "run.npz", tmp_path / "run.png"
    code, text, _ = run(
        capsys,
        "simulate",
        "elbow",
        "--duration",
        "1",
        "--out",
        str(out),
        "--plot",
        str(plot),
        "--no-progress",
    )
    assert code == 0
    assert "elbow: 1000 steps of 0.001 s (rk4), computed torque tracking a quintic" in text
    traj = rd.Trajectory.load(out)
    assert traj.robot == "elbow" and len(traj) == 1001
    assert plot.read_bytes()[:4] == b"\x89PNG"
    final_error = float(re.search(r"final \|q - q1\|\s+= (\S+)", text).group(1))
    assert final_error < 1e-5


@pytest.mark.parametrize("controller", ["pd", "pd-gravity", "none"])
def test_simulate_takes_every_controller(capsys, controller, tmp_path):
    code, text, _ = run(
        capsys,
        "simulate",
        "polar",
        "--duration",
        "0.2",
        "--controller",
        controller,
        "--csv",
        str(tmp_path / "run.csv"),
        "--no-progress",
    )
    assert code == 0 and "wrote" in text
    assert (tmp_path / "run.csv").read_text().startswith("t,q_theta,q_r")


def test_simulate_reports_a_stop_with_exit_2(capsys):
    code, _, err = run(
        capsys,
        "simulate",
        "polar",
        "--q0",
        "1.5707963",
        "0.3",
        "--controller",
        "none",
        "--no-progress",
    )
    assert code == 2 and "r reached 0" in err


def test_simulate_rejects_an_unknown_controller(capsys):
    with pytest.raises(SystemExit) as info:
        main(["simulate", "elbow", "--controller", "lqr"])
    assert info.value.code == 2


def test_simulate_writes_the_motion_as_a_page(capsys, tmp_path):
    page = tmp_path / "elbow.html"
    code, text, _ = run(
        capsys, "simulate", "elbow", "--duration", "0.5", "--html", str(page), "--no-progress"
    )
    assert code == 0 and f"open file://{page}" in text
    assert "MeshCat.Viewer" in page.read_text()


def test_show_writes_a_pose_or_a_saved_trajectory_as_a_page(capsys, tmp_path):
    run(
        capsys,
        "simulate",
        "polar",
        "--duration",
        "0.3",
        "--out",
        str(tmp_path / "run.npz"),
        "--no-progress",
    )
    code, text, _ = run(
        capsys,
        "show",
        "polar",
        "--traj",
        str(tmp_path / "run.npz"),
        "--html",
        str(tmp_path / "run.html"),
    )
    assert code == 0 and (tmp_path / "run.html").stat().st_size > 100_000
    code, _, _ = run(
        capsys, "show", "elbow", "--q", "0.3", "0.2", "--html", str(tmp_path / "pose.html")
    )
    assert code == 0 and (tmp_path / "pose.html").is_file()


def test_show_refuses_a_trajectory_of_another_arm(capsys, tmp_path):
    run(
        capsys,
        "simulate",
        "polar",
        "--duration",
        "0.1",
        "--out",
        str(tmp_path / "run.npz"),
        "--no-progress",
    )
    code, _, err = run(
        capsys,
        "show",
        "cylindrical",
        "--traj",
        str(tmp_path / "run.npz"),
        "--html",
        str(tmp_path / "x.html"),
    )
    assert code == 2 and "trajectory has 2 joint columns (polar), expected 3" in err


def test_bench_rejects_zero_rounds(capsys):
    code, _, err = run(capsys, "bench", "--rounds", "0")
    assert code == 2 and "--rounds must be an integer in [1, 1000], got 0" in err


@pytest.mark.slow
def test_bench_prints_the_table(capsys):
    code, out, _ = run(capsys, "bench", "--robots", "elbow", "--rounds", "1", "--number", "50")
    assert code == 0 and "| elbow | M |" in out and "worst ratio" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["check", "elbow", "--seed", "-1"], r"seed must be an integer in \[0,"),
        (["simulate", "elbow", "--plot", "x.xyz"], "is not an image format"),
        (
            ["simulate", "elbow", "--csv", "/dev/full", "--duration", "0.01"],
            "cannot write '/dev/full'",
        ),
        (["simulate", "elbow", "--duration", "1e-300"], "duration must be a finite time >= 1e-09"),
        (["simulate", "elbow", "--duration", "nan"], "duration must be a finite time"),
        (["dynamics", "polar", "--q", "0.3", "1", "--qd", "0", "1e200"], "qd = .* is too large"),
        (["dynamics", "elbow", "--q", "0.3", "0.5", "--gravity", "1e300"], "gravity must be"),
    ],
)
def test_bad_arguments_exit_2_with_a_message_and_no_traceback(
    capsys, monkeypatch, tmp_path, argv, message
):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, *argv)
    assert code == 2, (out, err)
    assert re.search(message, err) and "Traceback" not in err


def test_a_corrupt_saved_trajectory_exits_2(capsys, tmp_path):
    bad = tmp_path / "run.npz"
    bad.write_bytes(b"PK\x03\x04 not really a zip")
    code, _, err = run(
        capsys, "show", "elbow", "--traj", str(bad), "--html", str(tmp_path / "x.html")
    )
    assert code == 2 and "cannot read" in err and "Traceback" not in err


NEGATIVE_ZERO = re.compile(r"-0\.0*(?![0-9])")


def test_arrays_never_print_negative_zero():
    from robodyn.cli.common import format_array

    text = format_array("x", np.array([-1e-17, -0.0, 2.0, -3e-7]))
    assert not NEGATIVE_ZERO.search(text), text
    assert NEGATIVE_ZERO.search(np.array2string(np.array([-1e-17]), suppress_small=True))


def test_dynamics_never_prints_negative_zero(capsys):
    q = ["--q", "1.5707963267948966", "-3.141592653589793", "--qd", "0", "-0"]
    code, out, _ = run(capsys, "dynamics", "elbow", *q, "--qdd", "0", "0")
    assert code == 0 and not NEGATIVE_ZERO.search(out), out


def test_dynamics_without_qd_says_c_and_f_are_not_printed(capsys):
    code, out, _ = run(capsys, "dynamics", "elbow", "--q", "0.3", "0.5")
    assert code == 0 and "C(q, qd) and F(qd) need --qd" in out and "C(q, qd) =" not in out


def test_a_non_physical_urdf_hints_at_the_cli_flag(capsys, tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text(NON_PHYSICAL)
    _, _, err = run(capsys, "dynamics", str(path), "--q", "0")
    assert "--no-validate-inertia" in err and "validate_inertia=False" not in err


@pytest.mark.slow
def test_bench_says_what_it_is_timing_on_stderr(capsys):
    code, out, err = run(capsys, "bench", "--robots", "elbow", "--rounds", "1", "--number", "10")
    assert code == 0 and "timing elbow" in err and "| elbow | M |" in out


def test_the_default_motion_moves_no_two_joints_alike():
    from robodyn.trajectory import default_goal

    q0, q1 = default_goal(rd.load("ur5"))
    steps = np.round(q1 - q0, 9)
    assert len(set(steps.tolist())) == 6
    q0, q1 = default_goal(rd.load("elbow"))
    np.testing.assert_allclose(q1 - q0, [1.0, -0.75])  # the README's elbow demonstration


def test_taskspace_prints_the_pose_jacobian_and_task_dynamics(capsys):
    code, out, _ = run(capsys, "taskspace", "elbow", "--q", "0.3", "0.5", "--qd", "1", "-1")
    assert code == 0
    ts = rd.arms.elbow().task_space([0.3, 0.5], [1.0, -1.0])
    assert "frame 'tool', axes x, z" in out and "manipulability  = 0.479426" in out
    assert np.array2string(np.round(ts.G, 6), precision=6, suppress_small=True) in out


def test_taskspace_json_matches_the_api(capsys):
    code, out, _ = run(
        capsys, "taskspace", "ur5", "--q", "0.1", "-1", "1", "0", "0.5", "0", "--json"
    )
    document = json.loads(out)
    arm = rd.load("ur5")
    q = np.array([0.1, -1, 1, 0, 0.5, 0])
    assert code == 0 and document["axes"] == ["x", "y", "z", "rx", "ry", "rz"]
    np.testing.assert_allclose(document["J"], arm.jacobian(q))
    np.testing.assert_allclose(document["M_y"], arm.task_space(q, np.zeros(6)).M)


def test_taskspace_at_a_singularity_exits_2(capsys):
    code, _, err = run(capsys, "taskspace", "elbow", "--q", "0.3", "0")
    assert code == 2 and "rank-deficient" in err and "Traceback" not in err


def test_simulate_tracks_a_cartesian_quintic_and_draws_the_target_path(capsys, tmp_path):
    page = tmp_path / "task.html"
    code, out, _ = run(
        capsys, "simulate", "elbow", "--controller", "task-space", "--html", str(page)
    )
    assert code == 0 and "task-space computed torque" in out
    final = re.search(r"final \|q - q1\|\s+= (\S+)", out)
    assert final and float(final.group(1)) < 1e-6
    blobs = re.findall(r"base64,([A-Za-z0-9+/=]+)", page.read_text())
    decoded = b"".join(base64.b64decode(blob) for blob in blobs)
    assert b"/meshcat/elbow/target" in decoded and b"/meshcat/elbow/trail" in decoded


def _figure(text, label):
    return float(re.search(rf"{label}\s+= (\S+)", text).group(1))


def test_simulate_slotine_li_tracks_an_elbow_with_an_unknown_payload_and_estimates_its_mass(
    capsys,
):
    code, text, _ = run(
        capsys, "simulate", "elbow", "--controller", "slotine-li", "--payload", "1", "--no-progress"
    )
    assert code == 0
    assert "carrying an unknown 1 kg payload" in text
    _, computed, _ = run(capsys, "simulate", "elbow", "--payload", "1", "--no-progress")
    adaptive = _figure(text, "tracking error")
    assert adaptive < 1e-4 and adaptive < _figure(computed, "tracking error") / 100
    estimate = re.search(r"estimated mass\s+= (\S+) kg of payload \(true 1 kg\)", text)
    assert 0 < float(estimate.group(1)) <= 1.5  # bounded; it need not reach the true mass


def test_simulate_passivity_tracks_the_nominal_elbow_and_robust_runs_under_a_payload(capsys):
    code, text, _ = run(
        capsys, "simulate", "elbow", "--controller", "passivity", "--duration", "1", "--no-progress"
    )
    assert code == 0 and _figure(text, "tracking error") < 1e-8
    code, text, _ = run(
        capsys, "simulate", "elbow", "--controller", "robust", "--payload", "1", "--no-progress"
    )
    assert code == 0 and "robust control tracking a quintic" in text
    assert "estimated mass" not in text


@pytest.mark.parametrize("payload", ["-1", "nan"])
def test_simulate_refuses_a_payload_that_is_no_mass_with_one_line(capsys, payload):
    code, out, err = run(capsys, "simulate", "elbow", "--payload", payload)
    assert code == 2 and out == ""
    assert re.fullmatch(r"robodyn simulate: error: --payload must be a finite number >= 0.*\n", err)


def test_simulate_payload_reaches_the_arm_that_runs_but_not_the_model_of_computed_torque(capsys):
    _, exact, _ = run(capsys, "simulate", "elbow", "--duration", "1", "--no-progress")
    code, loaded, _ = run(
        capsys, "simulate", "elbow", "--duration", "1", "--payload", "0.5", "--no-progress"
    )
    assert code == 0 and "carrying an unknown 0.5 kg payload" in loaded
    assert _figure(exact, "tracking error") < 1e-5 < 1e-2 < _figure(loaded, "tracking error")


def test_simulate_slotine_li_adapts_on_a_plant_of_dc_motors_with_a_payload(capsys, tmp_path):
    spec = tmp_path / "motors.toml"
    spec.write_text("[default]\nKm = 0.05\nKb = 0.05\nR = 1.0\nJm = 1e-4\nBm = 1e-5\ngear = 50\n")
    code, text, _ = run(
        capsys,
        "simulate",
        "elbow",
        "--motors",
        str(spec),
        "--controller",
        "slotine-li",
        "--payload",
        "1",
        "--no-progress",
    )
    assert code == 0 and "in volts" in text and "carrying an unknown 1 kg payload" in text
    assert _figure(text, "tracking error") < 1e-4
    assert re.search(r"estimated mass\s+= \S+ kg of payload \(true 1 kg\)", text)
