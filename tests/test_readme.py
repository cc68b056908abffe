"""The README's Python snippets that show what they print print exactly that."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

README = (Path(__file__).resolve().parent.parent / "README.md").read_text(encoding="utf-8")
SHOWN = re.findall(
    r"```python\n((?:(?!```).)*?)```\s*\nprints\s*\n\s*```\n((?:(?!```).)*?)```", README, re.S
)


def test_the_readme_shows_printed_snippets():
    assert len(SHOWN) >= 2


@pytest.mark.parametrize("code, printed", SHOWN, ids=[f"snippet{i}" for i in range(len(SHOWN))])
def test_a_readme_snippet_prints_what_the_readme_shows(code, printed, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})
    assert out.getvalue().strip() == printed.strip()
