"""Screenshots of pages in headless Chromium (Debian's ``chromium``), for tests and docs.

Chromium draws Meshcat's WebGL with SwiftShader; ``virtual_time_ms`` lets the page run for that
long in virtual time (animations advance) before the screenshot.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

from robodyn.errors import RobodynError

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--hide-scrollbars",
)


def find_chromium() -> str | None:
    """Path of a Chromium executable, or None."""
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(
    target: str | Path,
    out: str | Path,
    *,
    width: int = 800,
    height: int = 600,
    virtual_time_ms: int = 1000,
    timeout: float = 120.0,
) -> Path:
    """Write a PNG screenshot of ``target`` (a URL or an HTML file) to ``out``.

    Raises:
        RobodynError: no Chromium, or it produced no screenshot in ``timeout`` seconds.
    """
    chromium = find_chromium()
    if chromium is None:
        raise RobodynError("screenshots need Chromium; install it with `apt-get install chromium`")
    out = Path(out).resolve()
    url = str(target) if "://" in str(target) else Path(target).resolve().as_uri()
    with tempfile.TemporaryDirectory(prefix="robodyn-chromium-") as profile:
        command = [
            chromium,
            *FLAGS,
            f"--user-data-dir={profile}",
            f"--window-size={width},{height}",
            f"--virtual-time-budget={virtual_time_ms}",
            f"--screenshot={out}",
            url,
        ]
        try:
            subprocess.run(command, capture_output=True, timeout=timeout, check=False)
        except subprocess.TimeoutExpired as err:
            raise RobodynError(f"Chromium took more than {timeout:g} s to draw {url}") from err
    if not out.is_file():
        raise RobodynError(f"Chromium wrote no screenshot of {url}")
    return out
