"""robodyn simulate's gain flags (PID too) and robodyn sweep's --q0/--q1, with physics as the
oracle: a PD at rest holds Kp (q1 - q) = G(q) with the gains given per joint, a PID's integral
removes that error, the demo's own gains reproduce the demo run, an arm held still at q0 = q1
under PD plus gravity needs exactly G(q0)."""

from __future__ import annotations

import importlib
import re

import numpy as np
import pandas
import pytest
from test_cli_errors import assert_one_line_error
from test_sweep_control import _serial_sweep

import robodyn as rd
from robodyn.cli import main
from robodyn.trajectory import default_goal

SWEEP = importlib.import_module("robodyn.sweep")  # the module (rd.sweep is its function)
Q1 = np.array([1.0, -0.75])  # elbow's default goal (default_goal)


def simulate(capsys, tmp_path, *flags):
    """(stdout, the trajectory's CSV as a DataFrame) of ``robodyn simulate elbow ...``."""
    path = tmp_path / "run.csv"
    code = main(["simulate", "elbow", *flags, "--no-progress", "--csv", str(path)])
    out = capsys.readouterr()
    assert code == 0, out.err
    return out.out, pandas.read_csv(path)


def final_q(run):
    return run[["q_theta1", "q_theta2"]].to_numpy()[-1]


def test_per_joint_pd_gains_are_used_as_given(capsys, tmp_path):
    Kp = np.array([300.0, 200.0])
    flags = ["--controller", "pd", "--Kp", "300", "200", "--Kv", "60", "30"]
    out, run = simulate(capsys, tmp_path, *flags, "--duration", "5", "--dt", "0.002")
    assert "Kp = [300.0, 200.0], Kv = [60.0, 30.0]" in out
    q = final_q(run)
    assert np.abs(run[["qd_theta1", "qd_theta2"]].to_numpy()[-1]).max() < 1e-8  # at rest
    # at rest the PD's spring carries gravity: Kp (q1 - q) = G(q), not scaled by M
    np.testing.assert_allclose(Kp * (Q1 - q), rd.load("elbow").G(q), rtol=1e-6)


def test_pid_removes_the_error_pd_leaves(capsys, tmp_path):
    gains = ["--Kp", "300", "200", "--Kv", "60", "30"]
    common = ["--duration", "5", "--dt", "0.002"]
    _, pd = simulate(capsys, tmp_path, "--controller", "pd", *gains, *common)
    out, pid = simulate(capsys, tmp_path, "--controller", "pid", *gains, "--Ki", "300", *common)
    assert "pid regulating to q1 (Ki = 300.0" in out
    pd_error = np.abs(final_q(pd) - Q1).max()
    assert pd_error > 0.01 and np.abs(final_q(pid) - Q1).max() < pd_error / 100


def test_pid_without_gains_takes_the_demo_gains(capsys, tmp_path):
    out, run = simulate(capsys, tmp_path, "--controller", "pid", "--duration", "0.2")
    assert "pid regulating to q1 (the demo gains, scaled by diag M(q0))" in out
    assert len(run) == 201


@pytest.mark.parametrize(
    ("controller", "flags"),
    [
        ("computed-torque", ["--Kp", "100", "--Kv", "20"]),
        ("task-space", ["--Kp", "100", "--Kv", "20"]),
        ("passivity", ["--Lambda", "10"]),
        ("slotine-li", ["--gamma", "10"]),
        ("robust", ["--boundary-layer", "0.1"]),
    ],
)
def test_the_demos_own_gains_given_reproduce_the_demo(capsys, tmp_path, controller, flags):
    common = ["--controller", controller, "--duration", "0.3"]
    _, demo = simulate(capsys, tmp_path, *common)
    out, given = simulate(capsys, tmp_path, *common, *flags)
    assert re.search(r"\((Kp|Lambda|gamma|boundary_layer) = ", out), out
    np.testing.assert_array_equal(final_q(given), final_q(demo))


@pytest.mark.parametrize(
    ("controller", "gains"),
    [("pd", {"Kp": 100, "Kv": 20}), ("pid", {"Ki": 100}), ("passivity", {"Kd": 20})],
)
def test_gains_equal_to_the_demos_scaling_at_q0_reproduce_the_demo(
    capsys, tmp_path, controller, gains
):
    arm = rd.load("elbow")
    q0, q1 = default_goal(arm)
    assert not np.allclose(np.diag(arm.M(q0)), np.diag(arm.M(q1)))  # where it starts matters
    scale = np.diag(arm.M(q0))  # the demo: its gains times each joint's inertia at the start
    common = ["--controller", controller, "--duration", "0.3"]
    _, demo = simulate(capsys, tmp_path, *common)
    flags = [x for k, c in gains.items() for x in (f"--{k}", *map(repr, (c * scale).tolist()))]
    _, given = simulate(capsys, tmp_path, *common, *flags)
    np.testing.assert_allclose(final_q(given), final_q(demo), rtol=0, atol=1e-12)


@pytest.mark.parametrize("period", [0.101, 0.12])
def test_the_demo_gains_meet_the_sampled_check_at_the_inertia_they_are_scaled_by(capsys, period):
    # Kv = 20 diag M(q0) makes Kv T / M_jj(q0), the check's ratio, 20 T on every joint: each
    # joint is named with that ratio (scaled at q1, theta1's ratio would be 20 T M_11(q1) /
    # M_11(q0), below 2 for elbow's default goal)
    argv = ["simulate", "elbow", "--controller", "pd", "--control-dt", str(period)]
    code = main([*argv, "--duration", "0.4"])  # before it diverges, as the warning says it will
    err = capsys.readouterr().err
    ratios = re.findall(r"(theta\d): Kv T / M_jj\(q0\) = [^;]*= ([\d.]+);", err)
    assert code == 0 and [name for name, _ in ratios] == ["theta1", "theta2"], err
    for _, ratio in ratios:
        assert float(ratio) == pytest.approx(20 * period, rel=1e-3)


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (
            ["--controller", "pd", "--Lambda", "3"],
            "--controller pd does not use --Lambda; it takes --Kp --Kv",
        ),
        (
            ["--controller", "none", "--Kp", "3"],
            "--controller none does not use --Kp; it takes no gains",
        ),
        (["--controller", "robust", "--gamma", "3"], "does not use --gamma"),
        (["--controller", "pd", "--Kv", "1", "2", "3"], r"Kv must be .* got shape \(3,\)"),
    ],
)
def test_gain_flags_refused_in_one_line(capsys, flags, message):
    code = main(["simulate", "elbow", *flags, "--duration", "0.1"])
    assert_one_line_error(code, capsys.readouterr().err, message)


def test_help_says_how_the_demo_scales_its_gains(capsys):
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "Given gains are used as they are (no scaling)" in text
    assert "Kp = 100 diag M(q0)" in text and "pid" in text
    assert "M(q1)" not in text  # the check and the run start at q0; so do the demo's gains


# --- sweep --q0 --q1 --------------------------------------------------------------------------


def test_sweep_runs_the_motion_from_q0_to_q1(capsys, monkeypatch, tmp_path):
    monkeypatch.setattr(SWEEP, "sweep", _serial_sweep)
    q = [0.3, -0.2]
    argv = ["sweep", "elbow", "--controller", "pd-gravity", "--Kp", "100", "--Kv", "20"]
    argv += ["--payload", "0", "--duration", "0.2", "--q0", *map(str, q), "--q1", *map(str, q)]
    code = main([*argv, "--out", str(tmp_path / "s.csv")])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert "q0" not in out.out.splitlines()[0]  # one motion for every point: not a column
    table = pandas.read_csv(tmp_path / "s.csv")
    # held still at q0 = q1, PD plus gravity applies exactly G(q0) and never moves
    assert table["rms_error"][0] == pytest.approx(0.0, abs=1e-12)
    G = rd.load("elbow").G(q)
    assert table["peak_torque"][0] == pytest.approx(np.abs(G).max(), rel=1e-9)


def test_sweep_refuses_a_q0_of_another_width_before_the_work(capsys, monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("the sweep started before --q0 was checked")

    monkeypatch.setattr(SWEEP, "sweep", refuse)
    code = main(["sweep", "elbow", "--q0", "1", "2", "3"])
    assert_one_line_error(code, capsys.readouterr().err, r"--q0 has shape \(3,\)")


def test_rd_sweep_names_both_packages_and_the_extra(monkeypatch):
    from robodyn.errors import MissingDependencyError

    monkeypatch.setitem(__import__("sys").modules, "dask.distributed", None)  # dask alone
    with pytest.raises(MissingDependencyError) as info:
        rd.sweep(SWEEP.robustness, {"robot": ["elbow"]})
    message = str(info.value)
    assert "dask.distributed and pandas" in message and "distributed pandas" in message
    assert 'pip install "robodyn[distributed]"' in message and info.value.extra == "distributed"
