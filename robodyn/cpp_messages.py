"""What Pinocchio's C++ code says, made readable: urdfdom prints its errors to file descriptor
2 (captured here), and C++ exceptions carry source files, functions and lines (dropped)."""

from __future__ import annotations

import os
import re
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager

_CPP_LOCATION = re.compile(r"\s*at line \d+ in \S+")


class _Captured:
    def __init__(self) -> None:
        self.text = ""

    def getvalue(self) -> str:
        return self.text


_STDERR_LOCK = threading.Lock()


@contextmanager
def captured_stderr() -> Iterator[_Captured]:
    """Collect what C++ code writes to file descriptor 2 (urdfdom prints its errors there).

    File descriptor 2 belongs to the whole process: one capture at a time (a lock), so that
    threads loading robots at once each restore it.
    """
    captured = _Captured()
    with _STDERR_LOCK, tempfile.TemporaryFile(mode="w+b") as sink:
        saved = os.dup(2)
        os.dup2(sink.fileno(), 2)
        try:
            yield captured
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            captured.text = sink.read().decode("utf-8", errors="replace")


_SOURCE_PATH = re.compile(r"\s*(?:at line \d+ in |in )?\S*\.(?:cpp|hpp|hxx|cxx|cc|h)\b(?::\d+)?")


_CPP_CONTEXT = ("From file:", "in function:", "at line:")


def without_source_paths(text: str) -> str:
    """``text`` (a C++ exception's message) on one line, without the C++ source file, function
    and line that Pinocchio and coal put before the message itself."""
    lines = [line.strip() for line in text.splitlines()]
    kept = [line.removeprefix("message:") for line in lines if not line.startswith(_CPP_CONTEXT)]
    return " ".join(_SOURCE_PATH.sub("", " ".join(kept)).split()).strip(" :")


def parser_reason(text: str) -> str:
    """urdfdom's error lines without its C++ source locations."""
    lines = (_CPP_LOCATION.sub("", line).strip() for line in text.splitlines())
    return "; ".join(line.removeprefix("Error:").strip() for line in lines if line)
