"""robodyn simulate --limits / --encoder-bits / --noise / --delay and robodyn sweep over encoder
bits and delays (physics and the sensor's definition as the oracle: a falling joint resting on
its stop carries the weight above it, a rebound of restitution e climbs e^2 of the drop, an
encoder reads whole steps, a delay shows old samples), and their one-line errors."""

from __future__ import annotations

import csv
import importlib
import math
import re

import numpy as np
import pytest
from test_cli_errors import assert_one_line_error, no_work  # noqa: F401 - no_work: a fixture
from test_sweep_control import _serial_sweep

import robodyn as rd
from robodyn.cli import main

SWEEP = importlib.import_module("robodyn.sweep")  # the module (rd.sweep is its function)
#: The cylindrical arm's start (the CLI's default: h = 1 m above its lower stop at 0).
Q0 = np.array([0.0, 1.0, 0.8])
G = 9.81


def simulate(capsys, tmp_path, *flags):
    """Run ``robodyn simulate cylindrical --controller none`` with ``flags`` and --csv; its
    stdout and the CSV's columns (name -> array)."""
    path = tmp_path / "run.csv"
    argv = ["simulate", "cylindrical", "--controller", "none", *flags, "--csv", str(path)]
    code = main(argv)
    out = capsys.readouterr()
    assert code == 0, out.err
    with path.open() as stream:
        rows = list(csv.reader(stream))
    columns = {name: np.array([float(r[i]) for r in rows[1:]]) for i, name in enumerate(rows[0])}
    return out.out, columns


def test_the_cli_default_start_is_above_the_stop():
    from robodyn.trajectory import default_goal

    q0, _ = default_goal(rd.load("cylindrical"))
    assert np.array_equal(q0, Q0)


def test_a_falling_joint_rests_on_its_stop_carrying_the_weight(capsys, tmp_path):
    out, c = simulate(capsys, tmp_path, "--limits", "--duration", "1")
    resting = c["limit_torque_h"] != 0
    count = int(resting.sum())
    assert re.search(rf"stop contacts\s+= h {count} samples resting, 0 impacts$", out, re.M), out
    assert count > 0 and (c["q_h"][resting] == 0).all()
    # it lands at sqrt(2 h / g) and stays (restitution 0)
    first = int(np.argmax(resting))
    assert resting[first:].all()
    assert c["t"][first] == pytest.approx(math.sqrt(2 * Q0[1] / G), abs=2e-3)
    # the reaction is the weight the stop carries: G(q)_h, (m1 + m2) g here
    arm = rd.load("cylindrical")
    q = np.column_stack([c[f"q_{j}"] for j in arm.joint_names])
    weight = np.array([arm.G(qk)[1] for qk in q[resting]])
    np.testing.assert_allclose(c["limit_torque_h"][resting], weight, rtol=1e-9)
    assert "limit_torque_theta" in c and not c["limit_torque_theta"].any()
    assert "q_measured_h" not in c  # no sensor: no measured columns


def test_a_restitution_of_one_half_bounces_to_a_quarter_of_the_drop(capsys, tmp_path):
    out, c = simulate(capsys, tmp_path, "--limits", "--restitution", "0.5", "--duration", "1")
    h, t = c["q_h"], c["t"]
    assert "limit_torque_h" not in c  # still bouncing within 1 s: no reaction to write
    landed = math.sqrt(2 * Q0[1] / G)
    first = int(np.argmax(c["qd_h"] > 0))  # the first sample after the impact moves up
    assert t[first] == pytest.approx(landed, abs=2e-3)
    assert h[first:].max() > h[first] + 0.1  # it rises again
    # rebound speed e sqrt(2 g h0): it climbs e^2 h0 (sampled at 1 ms: within ~0.1 mm)
    assert h[first:].max() == pytest.approx(0.25 * Q0[1], abs=2e-4)
    assert re.search(r"stop contacts\s+= h 0 samples resting, [12] impacts$", out, re.M), out


def test_a_12_bit_encoder_reads_whole_steps_within_half_a_step(capsys, tmp_path):
    out, c = simulate(capsys, tmp_path, "--encoder-bits", "12", "--duration", "0.5")
    assert "sampled every step (control_dt = dt" in out
    arm = rd.load("cylindrical")
    travel = arm.joints.upper - arm.joints.lower  # h and r are prismatic, theta an angle
    steps = {"theta": 2 * np.pi / 4096, "h": travel[1] / 4096, "r": travel[2] / 4096}
    for joint, step in steps.items():
        counts = c[f"q_measured_{joint}"] / step
        np.testing.assert_allclose(counts, np.rint(counts), rtol=0, atol=1e-6)
        error = np.abs(c[f"q_measured_{joint}"] - c[f"q_{joint}"])
        assert error.max() <= step / 2 * (1 + 1e-9), joint
    assert np.abs(c["q_measured_h"] - c["q_h"]).max() > 0  # the fall moves h across steps


def test_a_delay_shows_the_state_k_samples_old(capsys, tmp_path):
    _, c = simulate(capsys, tmp_path, "--delay", "3", "--duration", "0.2")
    for joint in ("theta", "h", "r"):
        np.testing.assert_array_equal(c[f"q_measured_{joint}"][3:], c[f"q_{joint}"][:-3])
        assert (c[f"q_measured_{joint}"][:3] == c[f"q_{joint}"][0]).all()


def test_noise_and_delay_are_reproducible_with_the_seed(capsys, tmp_path):
    flags = ["--noise", "1e-3", "--delay", "2", "--duration", "0.3"]
    _, one = simulate(capsys, tmp_path, *flags, "--seed", "7")
    _, two = simulate(capsys, tmp_path, *flags, "--seed", "7")
    _, other = simulate(capsys, tmp_path, *flags, "--seed", "8")
    for name in one:
        np.testing.assert_array_equal(one[name], two[name])
    noise = one["q_measured_theta"][2:] - one["q_theta"][:-2]  # theta stays at 0
    assert noise.std() == pytest.approx(1e-3, rel=0.15)
    assert not np.array_equal(one["q_measured_theta"], other["q_measured_theta"])


def test_a_sensor_under_control_prints_what_it_saw(capsys, tmp_path):
    argv = ["simulate", "elbow", "--duration", "0.3", "--limits", "--encoder-bits", "10"]
    code = main(argv)
    out = capsys.readouterr().out
    assert code == 0
    step = 2 * np.pi / 1024
    assert f"sensor          = Sensor(resolution={step!r}" in out
    error = float(re.search(r"sensor error\s+= (\S+)", out).group(1))
    assert 0 < error <= step / 2 * 1.001
    assert re.search(r"saturated\s+= \d+\.\d% of samples", out), out


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--restitution", "0.5"], r"--restitution is the stops' restitution: give --limits"),
        (["--limits", "--restitution", "1.5"], r"--restitution must be a finite restitution >= 0"),
        (["--limits", "--restitution", "-0.1"], r"--restitution must be a finite restitution"),
        (["--limits", "--restitution", "nan"], r"--restitution must be a finite restitution"),
        (["--limits", "--restitution", "x"], r"--restitution must be a finite restitution"),
        (["--encoder-bits", "12.5"], r"--encoder-bits must be an integer in \[1, 32\], got 12.5"),
        (["--encoder-bits", "0"], r"--encoder-bits must be an integer in \[1, 32\]"),
        (["--encoder-bits", "33"], r"--encoder-bits must be an integer in \[1, 32\]"),
        (["--encoder-bits", "ten"], r"--encoder-bits must be an integer in \[1, 32\], got 'ten'"),
        (["--noise", "-1"], r"--noise must be a finite standard deviation"),
        (["--noise", "inf"], r"--noise must be a finite standard deviation"),
        (["--delay", "-1"], r"--delay must be an integer in \[0, 1000000\]"),
        (["--delay", "1.5"], r"--delay must be an integer in \[0, 1000000\], got 1.5"),
        (["--seed", "3"], r"--seed seeds the measurement noise: give --noise"),
        (["--noise", "0.1", "--seed", "-1"], r"--seed must be an integer in \[0, "),
    ],
)
@pytest.mark.usefixtures("no_work")
def test_bad_realistic_flags_are_one_line_errors(capsys, flags, message):
    code = main(["simulate", "elbow", *flags])
    assert_one_line_error(code, capsys.readouterr().err, message)


# --- robodyn sweep --encoder-bits / --delay / --limits ------------------------------------------


def sweep(capsys, monkeypatch, tmp_path, *flags):
    import pandas

    monkeypatch.setattr(SWEEP, "sweep", _serial_sweep)
    path = tmp_path / "s.csv"
    argv = ["sweep", "elbow", "--Kp", "100", "--Kv", "20", "--payload", "0", "--duration", "0.5"]
    code = main([*argv, *flags, "--out", str(path)])
    out = capsys.readouterr()
    assert code == 0, out.err
    return out.out.splitlines(), pandas.read_csv(path)


def test_computed_torques_error_grows_as_the_encoder_coarsens(capsys, monkeypatch, tmp_path):
    lines, table = sweep(capsys, monkeypatch, tmp_path, "--encoder-bits", "16", "12", "8")
    assert lines[0].split() == [
        "Kp",
        "Kv",
        "payload",
        "encoder_bits",
        "rms_error",
        "peak_error",
        "peak_torque",
    ]
    assert table["encoder_bits"].tolist() == [16, 12, 8]
    errors = table["rms_error"].to_numpy()
    assert errors[0] < errors[1] < errors[2]
    ideal = SWEEP.robustness("elbow", "computed-torque", 100.0, 20.0, 0.0, 0.5)
    assert ideal["rms_error"] < 1e-8 < errors[0]  # the exact model tracks; the encoder does not


def test_a_sweep_over_delays_with_limits_shows_both(capsys, monkeypatch, tmp_path):
    flags = ("--delay", "0", "5", "--limits")
    lines, table = sweep(capsys, monkeypatch, tmp_path, *flags)
    assert "delay" in lines[0].split() and "saturated" in lines[0].split()
    assert "limits" not in lines[0].split()  # every point's; its effect is the saturated share
    assert table["delay"].tolist() == [0, 5]
    assert table["rms_error"][0] < table["rms_error"][1]
    assert ((table["saturated"] >= 0) & (table["saturated"] <= 1)).all()


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--encoder-bits", "12", "12.5"], r"--encoder-bits must be an integer in \[1, 32\]"),
        (["--encoder-bits", "0"], r"--encoder-bits must be an integer in \[1, 32\]"),
        (["--delay", "-2"], r"--delay must be an integer in \[0, 1000000\]"),
        (["--delay", "x"], r"--delay must be an integer in \[0, 1000000\], got 'x'"),
    ],
)
@pytest.mark.usefixtures("no_work")
def test_bad_sweep_sensor_flags_are_one_line_errors(capsys, flags, message):
    code = main(["sweep", "elbow", *flags])
    assert_one_line_error(code, capsys.readouterr().err, message)


# --- a step the run shortens to divide the duration: the implied sampling is that step ------------


def test_a_sensor_samples_every_step_the_run_takes_when_dt_does_not_divide_it(capsys, tmp_path):
    # 0.1 s / 0.0007 s is no whole number: the run takes ceil(0.1 / 0.0007) shorter steps, and
    # the control a sensor implies is sampled at each of them (not at the --dt given)
    path = tmp_path / "run.csv"
    argv = ["simulate", "elbow", "--duration", "0.1", "--dt", "0.0007", "--encoder-bits", "10"]
    argv += ["--delay", "2", "--csv", str(path)]
    code = main(argv)
    out = capsys.readouterr()
    assert code == 0, out.err
    with path.open() as stream:
        rows = list(csv.reader(stream))
    c = {name: np.array([float(r[i]) for r in rows[1:]]) for i, name in enumerate(rows[0])}
    steps = math.ceil(0.1 / 0.0007)
    np.testing.assert_allclose(np.diff(c["t"]), 0.1 / steps, rtol=1e-9)
    assert f"{steps} steps of {0.1 / steps:g} s" in out.out
    step = 2 * np.pi / 1024  # each sample: the encoder's count of q two samples before
    for joint in rd.load("elbow").joint_names:
        measured, q = c[f"q_measured_{joint}"], c[f"q_{joint}"]
        np.testing.assert_allclose(measured[2:], np.rint(q[:-2] / step) * step, atol=1e-12)


def test_a_sweep_samples_every_step_when_1_ms_does_not_divide_the_duration(
    capsys, monkeypatch, tmp_path
):
    # 0.2505 s: rd.simulate's 1 ms step shortens to 0.2505 / 251 s; the sensor samples there
    short = ["--duration", "0.2505", "--encoder-bits", "16", "8", "--delay", "0", "3"]
    _, table = sweep(capsys, monkeypatch, tmp_path, *short)
    assert "error" not in table, table["error"].tolist()
    assert np.isfinite(table["rms_error"]).all() and len(table) == 4
    errors = table.set_index(["encoder_bits", "delay"])["rms_error"]
    assert errors[16, 0] < errors[8, 0] and errors[16, 0] < errors[16, 3]
    ideal = SWEEP.robustness("elbow", "computed-torque", 100.0, 20.0, 0.0, 0.2505)
    assert ideal["rms_error"] < errors[16, 0]  # the exact model tracks closer than the sensor
