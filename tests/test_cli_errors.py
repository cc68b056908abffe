"""The robodyn command on bad input, missing extras and closed pipes: exit 2 with one line on
stderr and no traceback, before any work; a reader that closes the pipe ends it quietly."""

from __future__ import annotations

import importlib
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import robodyn as rd
from robodyn.cli import main

SWEEP = importlib.import_module("robodyn.sweep")  # the module (rd.sweep is its function)

MOTORS = """[default]
Km = 0.05
Kb = 0.05
R = 1.0
gear = 50
"""


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def assert_one_line_error(code, err, message):
    assert code == 2, err
    assert re.search(message, err), err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err


@pytest.fixture
def no_work(monkeypatch):
    """Every command's work refused: a check that runs after it fails the test."""

    def refuse(*args, **kwargs):
        raise AssertionError("the work started before the arguments were checked")

    import robodyn.cli.simulate
    import robodyn.viz.viewer

    monkeypatch.setattr(robodyn.cli.simulate, "simulate", refuse)
    monkeypatch.setattr(SWEEP, "sweep", refuse)
    monkeypatch.setattr(robodyn.viz.viewer, "Viewer", refuse)


# --- --motors -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('[default]\ntype = ["dc"]\nKm = 0.05\n', r"\[theta1\] type \['dc'\] is unknown; valid"),
        ("[default]\nKm = [0.05, 1]\nKb = 0.05\nR = 1\n", "Km must be a finite number"),
    ],
)
def test_motors_with_a_list_typed_field_exit_2(capsys, tmp_path, no_work, text, message):
    spec = tmp_path / "motors.toml"
    spec.write_text(text)
    code, _, err = run(capsys, "simulate", "elbow", "--motors", str(spec))
    assert_one_line_error(code, err, message)


def test_motors_in_a_file_that_is_not_utf8_exit_2(capsys, tmp_path, no_work):
    spec = tmp_path / "motors.toml"
    spec.write_bytes(MOTORS.encode() + b"# \xff\xfe\n")
    code, _, err = run(capsys, "simulate", "elbow", "--motors", str(spec))
    assert_one_line_error(code, err, "motors.toml' is not a TOML file: not UTF-8 text")


def test_motors_without_a_toml_reader_exit_2_before_the_run(capsys, tmp_path, monkeypatch, no_work):
    spec = tmp_path / "motors.toml"
    spec.write_text(MOTORS)
    monkeypatch.setitem(sys.modules, "tomllib", None)  # Python 3.10 has none
    monkeypatch.setitem(sys.modules, "tomli", None)
    code, _, err = run(capsys, "simulate", "elbow", "--motors", str(spec))
    assert_one_line_error(code, err, r"needs tomli.*robodyn\[toml\]")


def test_a_missing_input_file_is_named_in_words(capsys, tmp_path):
    missing = tmp_path / "motors.toml"
    code, _, err = run(capsys, "simulate", "elbow", "--motors", str(missing))
    assert_one_line_error(code, err, f"no file at '{missing}'")
    assert "Errno" not in err


@pytest.mark.parametrize(
    ("command", "flag"),
    [
        ("simulate", "--motors"),
        ("simulate", "--out"),
        ("simulate", "--csv"),
        ("simulate", "--plot"),
        ("simulate", "--html"),
        ("show", "--html"),  # it served the live viewer until Ctrl-C
        ("show", "--traj"),
        ("sweep", "--out"),
        ("sweep", "--plot"),
    ],
)
def test_an_empty_path_exits_2_instead_of_being_ignored(capsys, no_work, command, flag):
    code, _, err = run(capsys, command, "elbow", flag, "")
    assert_one_line_error(code, err, f"{flag} '' is not a usable path")


# --- taskspace --------------------------------------------------------------------------------


def test_taskspace_at_the_polar_arms_singular_point_is_one_clean_line():
    argv = [sys.executable, "-m", "robodyn.cli", "taskspace", "polar", "--q", "0.3", "0"]
    done = subprocess.run(argv, capture_output=True, text=True)  # warnings as a user sees them
    message = r"M\(q\) of polar is singular at q = \[0.3 0. \]"
    assert_one_line_error(done.returncode, done.stderr, message)
    assert "Warning" not in done.stderr and ".py:" not in done.stderr


def test_warnings_print_as_one_line_without_source(capsys, monkeypatch):
    import warnings

    import robodyn.cli.dynamics

    original = robodyn.cli.dynamics.run

    def warn_then_run(args):
        warnings.warn("a simplification", rd.RobodynWarning, stacklevel=1)
        return original(args)

    monkeypatch.setattr(robodyn.cli.dynamics, "run", warn_then_run)
    code = main(["dynamics", "elbow", "--q", "0.3", "0.5"])
    err = capsys.readouterr().err
    assert code == 0
    assert err.strip() == "robodyn dynamics: warning: a simplification"


# --- sweep ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--scheduler", "garbage"], "client must be None, a dask.distributed.Client or"),
        (["--scheduler", "tcp://127.0.0.1:99999"], r"\(port 1..65535\), got 'tcp"),
        (["--duration", "0"], "--duration must be a finite time >= 1e-09"),
        (["--duration", "nan"], "--duration must be a finite time"),
        (["--duration", "1e8"], r"duration / dt = 1e\+11 steps"),
        (["--Kp", "nan"], "--Kp must be a finite number >= 0"),
        (["--Kp", "-5"], "--Kp must be a finite number >= 0"),
        (["--Kv", "1e300"], "--Kv must be a finite number >= 0 and <= 1e"),
        (["--payload", "-1"], "--payload must be a finite number >= 0"),
        (["--payload", "1e300"], "--payload must be a finite number >= 0 and <= 1e"),
        (["--plot", "heat.txt"], "is not an image format"),
    ],
)
def test_sweep_refuses_bad_flags_before_sweeping(capsys, monkeypatch, tmp_path, flags, message):
    def refuse(*args, **kwargs):
        raise AssertionError("the sweep started before the arguments were checked")

    if "--scheduler" not in flags:  # the scheduler address is rd.sweep's own check
        monkeypatch.setattr(SWEEP, "sweep", refuse)
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, "sweep", "elbow", *flags)
    assert_one_line_error(code, err, message)


@pytest.mark.slow
def test_sweep_where_every_point_fails_exits_2_without_plotting(capsys, tmp_path):
    plot = tmp_path / "heat.png"
    argv = ["sweep", "elbow", "--Kp", "1e40", "--Kv", "1", "--payload", "0", "--duration", "0.05"]
    code, out, err = run(capsys, *argv, "--plot", str(plot))
    assert_one_line_error(code, err, r"every point of the sweep failed; first: \w+Error: ")
    assert not plot.exists() and out == ""


def test_sweep_heat_maps_leave_failed_points_blank():
    import matplotlib
    import pandas

    from robodyn.cli.sweep import heat_map_figure

    table = pandas.DataFrame(
        {
            "Kp": [1.0, 2.0, 1.0, 2.0],
            "Kv": [1.0, 1.0, 2.0, 2.0],
            "payload": [0.0] * 4,
            "rms_error": [0.0, 1e-3, None, 1e-2],
            "error": [None, None, "SimulationError: diverged", None],
        }
    )
    matplotlib.use("Agg")
    figure = heat_map_figure(table)
    image = figure.axes[0].images[0].get_array()
    assert image.shape == (2, 2) and image.mask[1, 0] and not image.mask[0, 0]
    assert image[0, 0] == pytest.approx(-16.0)  # an exact track, drawn at 1e-16


# --- missing extras: said before the work -------------------------------------------------------


@pytest.mark.parametrize(
    ("hidden", "argv", "message"),
    [
        ("meshcat", ["simulate", "elbow", "--html", "run.html"], r"--html needs meshcat"),
        ("matplotlib", ["simulate", "elbow", "--plot", "run.png"], r"--plot needs matplotlib"),
        ("meshcat", ["show", "elbow", "--html", "pose.html"], r"show needs meshcat"),
        ("meshcat", ["show", "elbow"], r"show needs meshcat"),
        ("dask.distributed", ["sweep", "elbow"], r"sweep needs dask.distributed and pandas"),
        ("pandas", ["sweep", "elbow"], r"sweep needs .* pandas is not installed"),
        ("matplotlib", ["sweep", "elbow", "--plot", "s.png"], r"--plot needs matplotlib"),
    ],
)
def test_a_missing_extra_is_said_before_the_work(
    capsys, monkeypatch, tmp_path, no_work, hidden, argv, message
):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(sys.modules, hidden, None)
    code, _, err = run(capsys, *argv)
    assert_one_line_error(code, err, message + r".*pip install \"robodyn\[")


# --- show -------------------------------------------------------------------------------------


def test_show_refuses_a_trajectory_of_another_arm_of_the_same_width(capsys, tmp_path):
    traj = rd.simulate(rd.arms.polar(), [0.3, 1.0], [0.0, 0.0], 0.05)
    traj.save(tmp_path / "run.npz")
    code, _, err = run(
        capsys, "show", "elbow", "--traj", str(tmp_path / "run.npz"), "--html", "x.html"
    )
    assert_one_line_error(code, err, "the trajectory is of polar .joints theta, r., not of elbow")


# --- bench ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--rounds", "100000000000"], r"--rounds must be an integer in \[1, 1000\]"),
        (["--number", "-3"], r"--number must be an integer in \[1, 10000000\]"),
        (["--robots", "nope"], "unknown robot 'nope'"),
    ],
)
def test_bench_refuses_bad_flags_before_timing(capsys, flags, message):
    code, _, err = run(capsys, "bench", *flags)
    assert_one_line_error(code, err, message)


# --- pipes ------------------------------------------------------------------------------------

DYNAMICS = [sys.executable, "-m", "robodyn.cli", "dynamics", "elbow", "--q", "0.3", "0.5"]


def test_a_closed_pipe_ends_the_command_quietly():
    read, write = os.pipe()
    os.close(read)  # the reader is gone before the command writes a byte
    try:
        done = subprocess.run(DYNAMICS, stdout=write, stderr=subprocess.PIPE, text=True)
    finally:
        os.close(write)
    assert done.returncode == 141 and done.stderr == "", done.stderr


def test_a_command_piped_into_head_exits_quietly():
    command = " ".join(DYNAMICS) + " | head -5"
    done = subprocess.run(["bash", "-c", command], capture_output=True, text=True)
    assert done.returncode == 0 and done.stderr == "", done.stderr
    assert len(done.stdout.splitlines()) == 5


def test_help_piped_into_a_closed_pipe_ends_quietly():
    read, write = os.pipe()
    os.close(read)
    try:
        done = subprocess.run(
            [sys.executable, "-m", "robodyn.cli", "simulate", "--help"],
            stdout=write,
            stderr=subprocess.PIPE,
            text=True,
        )
    finally:
        os.close(write)
    assert done.returncode in (0, 141) and done.stderr == "", done.stderr  # argparse: 0


@pytest.mark.parametrize("command", [["simulate"], ["simulate", "--controller", "none"], ["ik"]])
def test_a_model_without_a_moving_joint_exits_2(capsys, tmp_path, command):
    path = tmp_path / "statue.xml"
    path.write_text(
        '<mujoco><worldbody><body name="a"><geom type="sphere" size="0.05"/></body>'
        "</worldbody></mujoco>"
    )
    extra = ["--xyz", "0", "0", "0"] if command == ["ik"] else []
    code, _, err = run(capsys, command[0], str(path), *command[1:], *extra)
    assert_one_line_error(code, err, r"statue.xml: \w+ has no moving joint: robodyn models")


def failing_table():
    """Two controllers over two payloads at one Kp, Kv: slotine-li fails at every point."""
    import pandas

    return pandas.DataFrame(
        {
            "controller": ["computed-torque", "slotine-li"] * 2,
            "Kp": [100.0] * 4,
            "Kv": [20.0] * 4,
            "payload": [0.0, 0.0, 1.0, 1.0],
            "rms_error": [1e-3, None, 2e-3, None],
            "error": [None, "SimulationError: diverged", None, "SimulationError: diverged"],
        }
    )


def test_sweep_lines_say_which_controller_failed_at_every_point():
    """Its line draws nothing: the legend says why instead of showing an empty entry."""
    import matplotlib

    from robodyn.cli.sweep import line_figure

    matplotlib.use("Agg")
    (ax,) = line_figure(failing_table(), "payload").axes
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == ["computed-torque", "slotine-li: failed at every point"]
    drawn = [np.isfinite(line.get_ydata()).sum() for line in ax.get_lines()]
    assert drawn == [2, 0]


def test_sweep_heat_maps_say_which_controller_failed_at_every_point():
    import matplotlib

    from robodyn.cli.sweep import heat_map_figure

    matplotlib.use("Agg")
    table = failing_table().assign(payload=0.0, Kv=[20.0, 20.0, 40.0, 40.0])
    figure = heat_map_figure(table)
    titles = [ax.get_title() for ax in figure.axes if ax.images]
    assert titles == [
        "computed-torque, payload 0 kg",
        "slotine-li, payload 0 kg (failed at every point)",
    ]
