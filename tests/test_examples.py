"""Every script in examples/ runs as is."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from test_your_robot_docs import shows_the_journey

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.py"))
# elbow_screenshot.py needs Chromium and rewrites docs/; the browser tests cover its path
RUNNABLE = [p for p in EXAMPLES if p.name != "elbow_screenshot.py"]


def _number(pattern: str, text: str) -> float:
    match = re.search(pattern, text)
    assert match, f"{pattern!r} not in the output:\n{text}"
    return float(match.group(1))


def _tracks(out: str, folder: Path) -> None:
    # computed torque on the exact model: e'' + Kv e' + Kp e = 0 from e(0) = 0 keeps e at 0
    assert _number(r"largest tracking error: (\S+) rad", out) < 1e-8
    assert (folder / "elbow_computed_torque.png").stat().st_size > 10_000
    assert "MeshCat.Viewer" in (folder / "elbow_computed_torque.html").read_text()


def _holds(out: str, folder: Path) -> None:
    assert "all properties hold" in out and "FAILED" not in out
    assert 0 < _number(r"'m1': ([0-9.e-]+)", out) < _number(r"'m2': ([0-9.e-]+)", out)


def _identifies(out: str, folder: Path) -> None:
    # torques with noise of 0.02 N m: the residual is that noise, and the fit (400 samples
    # averaging it) predicts fresh noise-free torques better than one noisy sample does
    assert 0.015 < _number(r"residual (\S+) N m", out) < 0.025
    assert _number(r"RMS torque error on fresh samples: (\S+) N m", out) < 0.01
    assert _number(r"condition number (\S+),", out) < 1e3


def _drives(out: str, folder: Path) -> None:
    # the L = 0 plant in volts is the bare arm with reflected inertia: the same tracking
    bare = _number(r"bare arm:\s+(\S+) rad", out)
    driven = _number(r"motors in volts:\s+(\S+) rad", out)
    assert driven < 1e-8 and abs(driven - bare) < 1e-10
    assert (folder / "elbow_motors.png").stat().st_size > 10_000


def _integrates(out: str, folder: Path) -> None:
    # PD rests where Kp e = G(q) (the root the example computes); the integral removes e and
    # carries gravity: Ki z = G(q_ref), up to the little error left after 4 s
    assert _number(r"PD against the static balance: (\S+) rad", out) < 1e-6
    assert _number(r"PD final error\s+\[\s*([0-9.]+)", out) > 0.1
    assert _number(r"\nPID largest final error: (\S+) rad", out) < 1e-4
    assert _number(r"sampled PID largest final error: (\S+) rad", out) < 1e-4
    assert _number(r"Ki z - G\(goal\): (\S+) N m", out) < 0.05
    assert (folder / "elbow_pid.png").stat().st_size > 10_000


def _realistic(out: str, folder: Path) -> None:
    # the applied torque never exceeds the effort though the command does; the realistic run
    # tracks worse than the ideal one, and the error grows as the encoder coarsens
    assert _number(r"largest applied \|tau\| / effort: (\S+)", out) <= 1.0
    assert _number(r"largest commanded \|tau\| / effort: (\S+)", out) > 1.0
    ideal = _number(r"ideal run, largest tracking error: (\S+) rad", out)
    assert _number(r"14-bit encoder, largest tracking error: (\S+) rad", out) > ideal
    errors = [float(m) for m in re.findall(r"^\| \d+ \| \S+ \| (\S+) \|", out, re.M)]
    assert len(errors) == 5 and errors[-1] > errors[-2] > errors[0]
    assert (folder / "ur5_realistic.png").stat().st_size > 10_000


#: what each example's output must show (the physics it demonstrates), by script name
EXPECTATIONS = {
    "elbow_motors": _drives,
    "elbow_computed_torque": _tracks,
    "ur5_properties": _holds,
    "panda_identification": _identifies,
    "elbow_pid": _integrates,
    "ur5_realistic": _realistic,
    "your_robot": shows_the_journey,
}


def test_every_runnable_example_has_an_expectation():
    assert sorted(EXPECTATIONS) == sorted(p.stem for p in RUNNABLE)


@pytest.mark.parametrize("script", RUNNABLE, ids=[p.stem for p in RUNNABLE])
@pytest.mark.slow
def test_example_runs_and_shows_its_result(script, tmp_path):
    out = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    EXPECTATIONS[script.stem](out.stdout, tmp_path)


def test_every_example_says_what_it_does():
    for script in EXAMPLES:
        assert script.read_text().startswith('"""'), script.name
