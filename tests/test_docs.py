"""The documentation site: it builds with --strict, and its API reference covers __all__."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import robodyn as rd

ROOT = Path(__file__).resolve().parent.parent


def test_the_api_reference_covers_every_public_name():
    page = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    documented = set(re.findall(r"^::: robodyn\.(\w+)$", page, re.M))
    assert documented == set(rd.__all__)  # __version__ too


def test_every_page_is_in_the_navigation():
    config = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    pages = {p.name for p in (ROOT / "docs").glob("*.md")}
    assert pages == set(re.findall(r":\s*(\w+\.md)$", config, re.M))


@pytest.mark.slow
def test_the_site_builds_strictly(tmp_path):
    # the docs extra is part of the test extra: the site is always built
    result = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path / "site")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert (tmp_path / "site" / "api" / "index.html").stat().st_size > 50_000
