"""Faults a new user's attack found in inverse kinematics, the threads of stacked calls and the
realistic-run command line: each test failed before its fix."""

from __future__ import annotations

import importlib
import subprocess
import sys

import numpy as np
import pytest
from test_cli_errors import assert_one_line_error, no_work  # noqa: F401 - no_work: a fixture

import robodyn as rd
from robodyn import stacked
from robodyn.cli import main
from robodyn.parallel import ThreadChoice

SWEEP = importlib.import_module("robodyn.sweep")  # the module (rd.sweep is its function)


@pytest.fixture
def every_call_threaded(monkeypatch):
    """Stacked calls run with the thread count asked, never one thread by measurement."""
    monkeypatch.setattr(ThreadChoice, "run", lambda self, key, threads, call: call(threads))
    previous = rd.set_threads(1)
    yield
    rd.set_threads(previous)


# --- inverse kinematics ---------------------------------------------------------------------


def test_a_three_by_three_target_out_of_reach_says_it_was_read_as_positions():
    """A rotation matrix passed alone is three positions (as documented); its failure says so
    instead of only 'out of reach'."""
    arm = rd.load("elbow")
    with pytest.raises(rd.InverseKinematicsError, match=r"row 1 of 3: .*three stacked positions"):
        arm.inverse_kinematics(np.eye(3))
    # three reachable positions are still three answers, each reaching its row
    Q = np.array([[0.1, 0.2], [0.3, -0.4], [-1.0, 1.0]])
    points = np.array([arm.frame_pose(q)[:3, 3] for q in Q])
    answers = arm.inverse_kinematics(points)
    reached = np.array([arm.frame_pose(q)[:3, 3] for q in answers])
    np.testing.assert_allclose(reached, points, atol=1e-9)


def test_a_seed_a_turn_beyond_the_limits_is_wrapped_not_clipped():
    """The elbow's joints span [-pi, pi]; a seed a whole turn outside is the same configuration
    and, being the answer, is returned (clipped to +-pi it led to the other elbow branch)."""
    arm = rd.load("elbow")
    rng = np.random.default_rng(0)
    lower, upper = arm.position_limits
    for _ in range(40):
        q = rng.uniform(0.2, 3.0, 2) * rng.choice([-1.0, 1.0], 2)
        seed = q - 2 * np.pi * np.sign(q)  # each joint a turn away, outside [-pi, pi]
        assert ((seed < lower) | (seed > upper)).all()
        point = arm.frame_pose(q)[:3, 3]
        np.testing.assert_allclose(arm.inverse_kinematics(point, q0=seed), q, atol=1e-9)
        stacked_answer = arm.inverse_kinematics(point[None], q0=seed[None])
        np.testing.assert_allclose(stacked_answer[0], q, atol=1e-9)


def test_a_tolerance_finer_than_rounding_is_not_called_out_of_reach():
    """tolerance=1e-18 on a reachable pose said 'out of reach' 4e-17 from it."""
    arm = rd.load("ur5")
    q = np.array([0.3, -1.0, 1.2, 0.4, 0.5, 0.6])
    with pytest.raises(rd.InverseKinematicsError, match="floating-point rounding") as caught:
        arm.inverse_kinematics(arm.frame_pose(q), q0=q + 0.1, tolerance=1e-18, restarts=0)
    assert "out of reach" not in str(caught.value) and caught.value.residual < 1e-13
    with pytest.raises(rd.InverseKinematicsError, match="out of reach"):
        arm.inverse_kinematics([5.0, 5.0, 5.0], restarts=0)


# --- threads ----------------------------------------------------------------------------------


def test_set_threads_from_another_thread_mid_call_never_leaves_the_pool_too_small(
    every_call_threaded, monkeypatch
):
    """Another Python thread raising the count between a call's pool and its run made
    Pinocchio raise ValueError('The pool is too small'); the call uses the count it sized."""
    arm = rd.load("elbow")
    rng = np.random.default_rng(0)
    Q, QD = rng.uniform(-1, 1, (128, 2)), rng.normal(size=(128, 2))
    expected = arm.G(Q), arm.V(Q, QD)
    original = stacked.configurations
    counts = iter(range(2, 40))

    def raised_meanwhile(arm, Q):  # runs after the pool was fetched, before the parallel call
        rd.set_threads(next(counts))
        return original(arm, Q)

    monkeypatch.setattr(stacked, "configurations", raised_meanwhile)
    for _ in range(6):
        np.testing.assert_array_equal(arm.G(Q), expected[0])
        np.testing.assert_array_equal(arm.V(Q, QD), expected[1])
        arm.forward_dynamics(Q, QD, QD)


@pytest.mark.parametrize("rows", [63, 64, 65, 255, 256, 257, 1000])
def test_two_and_three_threads_answer_bit_for_bit_as_one(every_call_threaded, rows):
    arm = rd.load("panda")
    rng = np.random.default_rng(rows)
    lower, upper = arm.position_limits
    Q = rng.uniform(lower, upper, (rows, arm.n))
    QD, QDD = rng.normal(size=(2, rows, arm.n))
    answers = {}
    for count in (1, 2, 3):
        rd.set_threads(count)
        answers[count] = (
            arm.inverse_dynamics(Q, QD, QDD),
            arm.forward_dynamics(Q, QD, QDD),
            arm.V(Q, QD),
            arm.G(Q),
        )
    for count in (2, 3):
        for many, one in zip(answers[count], answers[1]):
            np.testing.assert_array_equal(many, one)


def test_a_batch_with_two_threads_is_the_batch_with_one(every_call_threaded):
    arm = rd.load("ur5")
    rng = np.random.default_rng(1)
    Q0, QD0 = rng.uniform(-1, 1, (96, 6)), np.zeros((96, 6))
    runs = {}
    for count in (1, 2):
        rd.set_threads(count)
        runs[count] = rd.simulate_batch(arm, Q0, QD0, 0.02)
    np.testing.assert_array_equal(runs[2].q, runs[1].q)
    np.testing.assert_array_equal(runs[2].qd, runs[1].qd)


# --- the realistic-run command line -------------------------------------------------------------


def test_a_sweeps_zero_delay_is_sampled_like_the_delays_it_is_compared_with():
    """``--delay 0 5`` compared a continuous law (delay 0: no sensor) with a law sampled at
    1 kHz; the zero-order hold alone costs more than the exact model's error."""
    args = ("elbow", "computed-torque", 100.0, 20.0, 0.0, 0.5)
    continuous = SWEEP.robustness(*args)["rms_error"]
    held = SWEEP.robustness(*args, delay=0)["rms_error"]
    one = SWEEP.robustness(*args, delay=1)["rms_error"]
    assert continuous < 1e-8 < 1e-5 < held < one
    assert SWEEP.robustness(*args, encoder_bits=32, delay=0)["rms_error"] == pytest.approx(
        held, rel=1e-3
    )


def test_a_delay_as_long_as_the_run_is_refused():
    args = ("elbow", "computed-torque", 100.0, 20.0, 0.0, 0.05)
    with pytest.raises(rd.InputError, match=r"delay 50 samples .* give at most 49 samples"):
        SWEEP.robustness(*args, delay=50)
    assert SWEEP.robustness(*args, delay=49)["rms_error"] > 0


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--delay", "1000"], r"--delay 1000 samples of 0.001 s is 1 s, not shorter than the run"),
        (["--delay", "50"], r"give at most 49 samples"),
        (["--delay", "5", "--control-dt", "0.01"], r"--delay 5 samples of 0.01 s .* at most 4"),
    ],
)
@pytest.mark.usefixtures("no_work")
def test_simulate_refuses_a_delay_as_long_as_the_run(capsys, flags, message):
    code = main(["simulate", "elbow", "--duration", "0.05", "--no-progress", *flags])
    assert_one_line_error(code, capsys.readouterr().err, message)


@pytest.mark.usefixtures("no_work")
def test_sweep_refuses_a_delay_as_long_as_the_run_before_the_work(capsys):
    argv = ["sweep", "elbow", "--Kp", "100", "--Kv", "20", "--payload", "0"]
    code = main([*argv, "--duration", "0.05", "--delay", "0", "50"])
    assert_one_line_error(code, capsys.readouterr().err, r"--delay 50 samples .* at most 49")


def test_a_reader_that_leaves_at_once_does_not_stop_the_files(tmp_path):
    """``robodyn simulate ... --csv run.csv | head -1``: the summary's first lines met the
    closed pipe and the run stopped before writing its files."""
    csv, npz = tmp_path / "run.csv", tmp_path / "run.npz"
    argv = [sys.executable, "-m", "robodyn.cli", "simulate", "elbow", "--duration", "0.05"]
    argv += ["--limits", "--encoder-bits", "10", "--csv", str(csv), "--out", str(npz)]
    process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert process.stdout is not None and process.stderr is not None
    process.stdout.close()  # the reader is gone before the first line
    err = process.stderr.read().decode()
    process.wait(timeout=120)
    assert "Traceback" not in err, err
    assert csv.exists() and npz.exists(), err
    header = csv.read_text().splitlines()[0].split(",")
    assert "q_measured_theta1" in header and "tau_command_theta1" in header


def test_the_heat_maps_keep_encoders_and_delays_apart():
    """A sweep over encoder bits or delays drew each (Kp, Kv) cell as the mean of its
    encoders' and delays' errors; each now has its own row of maps, its cells the table's."""
    import pandas

    from robodyn.cli.sweep import heat_map_figure

    rows = [
        {"Kp": Kp, "Kv": 20.0, "payload": 0.0, "encoder_bits": bits, "delay": delay}
        for Kp in (100.0, 400.0)
        for bits in (8, 16)
        for delay in (0, 2)
    ]
    table = pandas.DataFrame(rows)
    table["rms_error"] = 10.0 ** -np.arange(len(table), dtype=float)  # every point its own
    figure = heat_map_figure(table)
    drawn = {}
    for ax in figure.axes:
        if ax.get_images():
            drawn[ax.get_title()] = np.ma.filled(ax.get_images()[0].get_array(), np.nan)
    assert len(drawn) == 4
    for (bits, delay), part in table.groupby(["encoder_bits", "delay"]):
        cells = drawn[f"{bits} bits, delay {delay}, payload 0 kg"]
        np.testing.assert_allclose(cells.ravel(), np.log10(part["rms_error"]), rtol=1e-12)


@pytest.mark.parametrize(("probes", "every"), [(0, 256), (-1, 5), (3, 0), (2.5, 1), (True, 8)])
def test_a_thread_choice_with_bad_budgets_is_refused(probes, every):
    """ThreadChoice(probes=0) failed on its first threaded call with statistics' 'no median
    for empty data'."""
    with pytest.raises(rd.InputError, match=r"(probes|every) must be an integer in \[1, "):
        ThreadChoice(probes, every)


def test_a_csv_to_a_closed_pipe_ends_quietly():
    """``robodyn simulate ... --csv /dev/stdout | head -1``: the reader left, no error."""
    import subprocess
    import sys

    run = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "robodyn.cli",
            "simulate",
            "elbow",
            "--duration",
            "0.5",
            "--csv",
            "/dev/stdout",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    run.stdout.readline()
    run.stdout.close()
    stderr = run.stderr.read().decode()
    assert run.wait() == 141 and "error" not in stderr, stderr
