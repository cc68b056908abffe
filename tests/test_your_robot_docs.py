"""docs/your_robot.md and examples/your_robot.py: the warnings the page shows are the ones its
blocks raise (tests/test_readme.py checks what they print), and the example shows the physics
it claims (the locked arm is the full arm's block, a batch row is its single run, a flat gain
set chatters at the wrist's effort, the error grows with the payload)."""

from __future__ import annotations

import contextlib
import io
import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import robodyn as rd

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "your_robot.md"
EXAMPLE = ROOT / "examples" / "your_robot.py"
#: a python block, then "warns ..." and the warning in a plain block
WARNS = r"```python\n((?:(?!```).)*?)```\s*\nwarns[^\n]*\n\s*```\n((?:(?!```).)*?)```"


def _number(pattern: str, text: str) -> float:
    match = re.search(pattern, text)
    assert match, f"{pattern!r} not in the output:\n{text}"
    return float(match.group(1))


def test_the_page_shows_warnings_and_is_in_the_navigation():
    text = PAGE.read_text(encoding="utf-8")
    assert len(re.findall(WARNS, text, re.S)) >= 1
    assert "your_robot.md" in (ROOT / "mkdocs.yml").read_text(encoding="utf-8")


@pytest.mark.slow
@pytest.mark.parametrize("k", range(len(re.findall(WARNS, PAGE.read_text(encoding="utf-8"), re.S))))
def test_a_block_warns_what_the_page_shows(k, monkeypatch, tmp_path):
    code, shown = re.findall(WARNS, PAGE.read_text(encoding="utf-8"), re.S)[k]
    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings(record=True) as caught, contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("always")
        exec(compile(code, f"your_robot.md warns {k}", "exec"), {})
    raised = {
        f"{w.category.__name__}: {w.message}"
        for w in caught
        if issubclass(w.category, rd.RobodynWarning) and "<mimic>" not in str(w.message)
    }
    for line in shown.strip().splitlines():
        assert line in raised, f"{line!r} not among {sorted(raised)}"


def shows_the_journey(out: str, folder: Path) -> None:
    """What examples/your_robot.py must show (for tests/test_examples.py's EXPECTATIONS)."""
    assert "package 'my_panda' in none of" in out
    # the MJCF file's armature 0.01 on M's diagonal; F = damping qd + frictionloss sign(qd)
    armature = re.search(r"armature on M's diagonal \[(\S+) (\S+)\]", out)
    assert armature, out
    assert all(abs(float(a) - 0.01) < 1e-12 for a in armature.groups())
    friction = re.search(r"F\(qd = \[1, -1\]\) = \[\s*(\S+)\s+(\S+)\]", out)
    assert friction, out
    assert [float(f) for f in friction.groups()] == [0.5 + 0.2, -(0.5 + 0.2)]
    assert re.search(r"locked: 9 -> 7 joints", out)
    assert _number(r"\|M - full block\| = (\S+)", out) < 1e-12
    # one Kv for every joint: the wrist's sampled loop is unstable and, under the URDF's
    # limits, its torque swings between +- its effort
    assert "naming panda_joint7: True" in out
    swing = re.search(r"torque from (\S+) to (\S+) N m \(effort (\S+)\)", out)
    assert swing, out
    low, high, effort = (float(x) for x in swing.groups())
    assert low == -effort and high == effort
    # the gains scaled by diag M: a stable loop that settles within the URDF's limits
    assert _number(r"final error (\S+) rad", out) < 1e-3
    assert _number(r"peak \|qd\| / velocity limit (\S+)", out) < 1.0
    assert _number(r"batch row 0 against the single run: (\S+) rad", out) < 1e-10
    errors = [float(e) for e in re.findall(r"kg: largest tracking error (\S+) rad", out)]
    assert len(errors) == 7 and all(b > a for a, b in zip(errors, errors[1:]))
    assert _number(r"figure of (\d+) panels", out) >= 2
    for name in ("your_robot_pid.png", "your_robot_payloads.png"):
        assert (folder / name).stat().st_size > 10_000
    page = (folder / "your_robot.html").read_text()
    assert "MeshCat" in page and len(page) > 1_000_000  # the meshes are embedded


@pytest.mark.slow
def test_the_example_runs_the_journey(tmp_path):
    result = subprocess.run(
        [sys.executable, str(EXAMPLE), str(tmp_path / "out")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    shows_the_journey(result.stdout, tmp_path / "out")
