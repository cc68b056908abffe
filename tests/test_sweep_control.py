"""robodyn sweep over control laws: the passivity family next to computed torque on a payload
the controllers do not know (physics as the oracle: exact tracking on the exact model, the
adaptation's gain over a fixed model), and the command's flags."""

from __future__ import annotations

import importlib
import re

import pytest

import robodyn as rd
from robodyn.cli import main
from robodyn.sweep import CONTROLLERS, robustness

SWEEP = importlib.import_module("robodyn.sweep")  # the module (rd.sweep too: it is callable)
#: Short runs: the quintic's peak acceleration (and so the unknown payload's torque) is high.
DURATION = 0.5


@pytest.fixture(scope="module")
def runs():
    """robustness on the elbow (Kp = 100, Kv = 20) for each law and payload 0 and 1 kg."""
    laws = ("computed-torque", "passivity", "slotine-li", "robust")
    return {
        (law, kg): robustness("elbow", law, 100.0, 20.0, kg, DURATION)
        for law in laws
        for kg in (0.0, 1.0)
    }


@pytest.mark.slow
def test_every_law_tracks_the_nominal_arm_nearly_exactly(runs):
    # from q(0) = q_d(0), qd(0) = qd_d(0) on the model the laws were built on, e = 0 solves
    # every closed loop (M s_dot + C s + Kd s = 0 with s(0) = 0; e'' + Kv e' + Kp e = 0): the
    # error is RK4's at 1 ms alone, ~1e-9 rad here, against ~1e-1 rad with the payload
    for law in ("computed-torque", "passivity", "slotine-li", "robust"):
        assert runs[law, 0.0]["rms_error"] < 1e-8, law
    # s stays 0, so theta_hat' = -Gamma Y^T s = 0: Slotine-Li learns no payload that is not there
    assert abs(runs["slotine-li", 0.0]["estimated_payload"]) < 1e-6


def test_a_payload_grows_computed_torques_error_and_adaptation_removes_most_of_it(runs):
    ct, sl = runs["computed-torque", 1.0], runs["slotine-li", 1.0]
    assert ct["rms_error"] > 1e-2 > 1e6 * runs["computed-torque", 0.0]["rms_error"]
    # the criterion, 10x below computed torque (measured 67x at 0.5 s, 29x at 1 s):
    # the estimate takes up the payload's inertia and gravity while computed torque's fixed
    # model leaves them to its PD
    assert sl["rms_error"] < ct["rms_error"] / 10
    assert sl["peak_error"] < ct["peak_error"] / 10


def test_the_passivity_laws_get_the_same_pd_as_computed_torque(runs):
    # Kd = Kv diag M(q0), Lambda = Kp / Kv: -Kd s = Kv diag M (e_dot + (Kp / Kv) e) is computed
    # torque's M (Kv e_dot + Kp e) up to M's off-diagonal and the M Lambda e_dot feedforward,
    # so the fixed-model law errs like computed torque on the same payload (measured 0.1 %);
    # unscaled gains (Kd = Kv) measured 26 % off, Lambda = Kp 10x off
    passivity, ct = runs["passivity", 1.0], runs["computed-torque", 1.0]
    assert passivity["rms_error"] == pytest.approx(ct["rms_error"], rel=0.1)
    # the robust term only adds to the damping of s: no worse than without it
    assert runs["robust", 1.0]["rms_error"] < passivity["rms_error"]


def test_slotine_li_estimates_part_of_the_payload(runs):
    # theta_hat need not converge (no persistent excitation in 0.5 s), but it moves toward the
    # true parameters: a positive mass below the 1 kg carried (measured 0.65 kg)
    estimate = runs["slotine-li", 1.0]["estimated_payload"]
    assert 0.1 < estimate < 1.0
    assert "estimated_payload" not in runs["computed-torque", 1.0]


def test_the_adaptation_gain_matters():
    slow = robustness("elbow", "slotine-li", 100.0, 20.0, 1.0, DURATION, gamma=1e-6)
    fixed = robustness("elbow", "passivity", 100.0, 20.0, 1.0, DURATION)
    # Gamma -> 0 freezes the estimate at the nominal model: Slotine-Li becomes the fixed law
    assert slow["rms_error"] == pytest.approx(fixed["rms_error"], rel=1e-3)
    assert abs(slow["estimated_payload"]) < 1e-5


@pytest.mark.parametrize(
    ("controller", "Kp", "Kv", "gamma", "message"),
    [
        ("bogus", 100.0, 20.0, 10.0, r"controller 'bogus' is unknown; valid: computed-torque"),
        ("slotine-li", 100.0, 0.0, 10.0, r"Kv must be > 0 for slotine-li: .*Lambda = Kp / Kv"),
        ("passivity", 100.0, 0.0, 10.0, r"Kv must be > 0 for passivity"),
        ("robust", 0.0, 20.0, 10.0, r"Kp must be > 0 for robust"),
        ("slotine-li", 100.0, 20.0, 0.0, r"gamma must be a finite adaptation gain > 0"),
        ("slotine-li", 100.0, 20.0, float("nan"), r"gamma must be a finite adaptation gain"),
    ],
)
def test_robustness_refuses_what_a_law_cannot_use(controller, Kp, Kv, gamma, message):
    with pytest.raises(rd.InputError, match=message):
        robustness("elbow", controller, Kp, Kv, 1.0, DURATION, gamma=gamma)


def _serial_sweep(function, grid, client=None, progress=True):
    """rd.sweep without a cluster (the same table: points, run_chunk, a DataFrame)."""
    import pandas

    todo = SWEEP.points(grid)
    rows = SWEEP.run_chunk(function, todo)
    return pandas.DataFrame([{**point, **row} for point, row in zip(todo, rows)])


def test_the_cli_puts_the_controllers_side_by_side(capsys, monkeypatch, tmp_path):
    import pandas

    monkeypatch.setattr(SWEEP, "sweep", _serial_sweep)
    argv = ["sweep", "elbow", "--controller", "computed-torque", "slotine-li", "--Kp", "100"]
    argv += ["--Kv", "20", "--payload", "0", "1", "--duration", str(DURATION)]
    argv += ["--out", str(tmp_path / "s.csv")]
    code = main(argv)
    out = capsys.readouterr().out
    assert code == 0
    lines = out.splitlines()
    assert lines[0].split() == [
        "controller",
        "Kp",
        "Kv",
        "payload",
        "rms_error",
        "peak_error",
        "peak_torque",
        "estimated_payload",
    ]
    assert [line.split()[0] for line in lines[1:5]] == ["computed-torque", "slotine-li"] * 2
    table = pandas.read_csv(tmp_path / "s.csv")
    assert table["payload"].tolist() == [0.0, 0.0, 1.0, 1.0]  # one (Kp, Kv, payload) together
    direct = robustness("elbow", "slotine-li", 100.0, 20.0, 1.0, DURATION)
    assert table.loc[3, "rms_error"] == pytest.approx(direct["rms_error"], rel=1e-12)
    assert table["estimated_payload"].isna().tolist() == [True, False, True, False]


def test_the_cli_sweeps_gamma_for_slotine_li_only_and_plots_a_row_per_law(
    capsys, monkeypatch, tmp_path
):
    import matplotlib
    import pandas

    from robodyn.cli.sweep import heat_map_figure

    monkeypatch.setattr(SWEEP, "sweep", _serial_sweep)
    argv = ["sweep", "elbow", "--controller", "pd", "slotine-li", "--gamma", "1", "10"]
    argv += ["--Kp", "100", "--Kv", "20", "--payload", "1", "--duration", str(DURATION)]
    argv += ["--out", str(tmp_path / "s.csv")]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0].split()[:5] == ["controller", "Kp", "Kv", "payload", "gamma"]
    table = pandas.read_csv(tmp_path / "s.csv")
    assert table["controller"].tolist() == ["pd", "slotine-li", "slotine-li"]
    assert table["gamma"].isna().tolist() == [True, False, False]
    assert "error" not in table
    matplotlib.use("Agg")
    figure = heat_map_figure(table)
    titles = [ax.get_title() for ax in figure.axes if ax.images]
    assert titles == [
        "pd, payload 1 kg",
        "slotine-li gamma 1, payload 1 kg",
        "slotine-li gamma 10, payload 1 kg",
    ]


def assert_one_line_error(code, err, message):
    assert code == 2, err
    assert re.search(message, err), err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--controller", "bogus"], r"--controller 'bogus' is unknown; valid: computed-torque"),
        (["--controller", "pd", "bogus"], r"--controller 'bogus' is unknown"),
        (["--gamma", "0"], r"--gamma must be a finite adaptation gain > 0"),
        (["--gamma", "nan"], r"--gamma must be a finite adaptation gain > 0"),
        (["--gamma", "10", "-1"], r"--gamma must be a finite adaptation gain > 0"),
        (["--controller", "slotine-li", "--Kv", "20", "0"], r"--Kv must be > 0 for slotine-li"),
        (["--controller", "pd", "robust", "--Kp", "0"], r"--Kp must be > 0 for robust"),
    ],
)
def test_the_cli_refuses_bad_controllers_and_gains_before_sweeping(
    capsys, monkeypatch, flags, message
):
    def refuse(*args, **kwargs):
        raise AssertionError("the sweep started before the arguments were checked")

    monkeypatch.setattr(SWEEP, "sweep", refuse)
    code = main(["sweep", "elbow", *flags])
    assert_one_line_error(code, capsys.readouterr().err, message)


def test_every_controller_of_the_command_runs():
    for law in CONTROLLERS:
        metrics = robustness("elbow", law, 100.0, 20.0, 0.5, DURATION)
        assert metrics["rms_error"] >= 0.0 and metrics["peak_torque"] > 0.0, law
