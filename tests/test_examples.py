"""Every script in examples/ runs as is."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.py"))
# elbow_screenshot.py needs Chromium and rewrites docs/; the browser tests cover its path
RUNNABLE = [p for p in EXAMPLES if p.name != "elbow_screenshot.py"]


@pytest.mark.parametrize("script", RUNNABLE, ids=[p.stem for p in RUNNABLE])
def test_example_runs(script, tmp_path):
    out = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip()


def test_every_example_says_what_it_does():
    for script in EXAMPLES:
        assert script.read_text().startswith('"""'), script.name
