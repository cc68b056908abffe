"""The Python snippets of the README and the docs that show what they print print exactly
that (the docs cannot drift from the code)."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
PATTERN = r"```python\n((?:(?!```).)*?)```\s*\nprints\s*\n\s*```\n((?:(?!```).)*?)```"
SHOWN = [
    (page.name, code, printed)
    for page in PAGES
    for code, printed in re.findall(PATTERN, page.read_text(encoding="utf-8"), re.S)
]


def test_the_pages_show_printed_snippets():
    assert len(SHOWN) >= 6 and any(page == "README.md" for page, _, _ in SHOWN)


@pytest.mark.parametrize(
    "page, code, printed", SHOWN, ids=[f"{page}-{i}" for i, (page, _, _) in enumerate(SHOWN)]
)
@pytest.mark.slow
def test_a_snippet_prints_what_its_page_shows(page, code, printed, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, page, "exec"), {})
    assert out.getvalue().strip() == printed.strip()


BLOCK = r"```python\n((?:(?!```).)*?)```"
RUNNABLE = [
    (page.name, re.findall(BLOCK, page.read_text(encoding="utf-8"), re.S)) for page in PAGES
]


@pytest.mark.parametrize(
    "page, blocks", [(p, b) for p, b in RUNNABLE if b], ids=[p for p, b in RUNNABLE if b]
)
@pytest.mark.slow
def test_every_python_block_of_a_page_runs(page, blocks, monkeypatch, tmp_path):
    """A page's blocks run in order in one namespace, as a reader would paste them."""
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {}
    with contextlib.redirect_stdout(io.StringIO()):
        for k, code in enumerate(blocks):
            exec(compile(code, f"{page} block {k}", "exec"), namespace)


def test_every_page_with_python_has_its_blocks_run():
    assert sum(len(b) for _, b in RUNNABLE) >= 10
