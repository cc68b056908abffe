"""Generated C code for CasADi functions, compiled once and cached.

The functions' C code (``casadi.CodeGenerator``) is compiled with the system's C compiler (the
``CC`` environment variable, else ``cc``, ``gcc`` or ``clang`` on the PATH) at ``-O2`` into a
shared object named by the SHA-256 of the code, the flags and CasADi's version, in
:func:`cache_folder`; another process, or a later run, loads it without compiling (a
compiler is needed only for code not yet cached). The code
holds the model's numbers, so a changed payload or joint is a new file, never a stale one.
Without a compiler the functions run on CasADi's virtual machine (one warning says so).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path
from typing import Any

from robodyn.errors import RobodynError, RobodynWarning, user_stacklevel

#: The flags the generated code is compiled with.
FLAGS = ("-O2", "-shared", "-fPIC")
#: Seconds a compile may take before it is given up.
COMPILE_TIMEOUT = 600.0

_warned = False


def cache_folder() -> Path:
    """Where compiled functions are kept: ``ROBODYN_CACHE`` if set, else
    ``$XDG_CACHE_HOME/robodyn`` (``~/.cache/robodyn``), its ``compiled`` folder."""
    given = os.environ.get("ROBODYN_CACHE")
    if given:
        return Path(given).expanduser() / "compiled"
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base).expanduser() / "robodyn" / "compiled"


def find_compiler() -> str | None:
    """The C compiler's path: ``CC`` if it names one on the PATH, else cc, gcc or clang;
    None when there is none."""
    for name in (os.environ.get("CC", ""), "cc", "gcc", "clang"):
        if name:
            found = shutil.which(name)
            if found:
                return found
    return None


def compiled(ca: Any, functions: dict[str, Any], label: str) -> tuple[dict[str, Any], Path | None]:
    """``functions`` (name -> casadi.Function) as compiled code, and the shared object
    (None: no compiler, the functions themselves are returned with a warning, once).

    Raises:
        RobodynError: the compiler fails (its message) or the cache folder is not writable.
    """
    stem = "robodyn_" + "".join(c if c.isalnum() else "_" for c in label)[:40]
    generator = ca.CodeGenerator(f"{stem}.c", {"with_header": False})
    for function in functions.values():
        generator.add(function)
    source = generator.dump()
    key = "\n".join([source, *FLAGS, ca.__version__])
    digest = hashlib.sha256(key.encode("utf-8")).hexdigest()[:24]
    shared = cache_folder() / f"{stem}_{digest}.so"
    if not shared.is_file():
        compiler = find_compiler()
        if compiler is None:  # nothing cached, nothing to compile with
            _warn_no_compiler()
            return functions, None
        _build(source, compiler, shared)
    return {name: ca.external(name, str(shared)) for name in functions}, shared


def _build(source: str, compiler: str, shared: Path) -> None:
    """Compile ``source`` into ``shared`` (written atomically: a parallel build of the same
    code is harmless)."""
    try:
        shared.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise RobodynError(f"cannot create the compiled-code cache {shared.parent}: {err}") from err
    with tempfile.TemporaryDirectory(prefix="robodyn-build-") as folder:
        c_file = Path(folder) / "functions.c"
        c_file.write_text(source, encoding="utf-8")
        built = Path(folder) / "functions.so"
        command = [compiler, *FLAGS, "-o", str(built), str(c_file), "-lm"]
        try:
            done = subprocess.run(
                command, capture_output=True, text=True, timeout=COMPILE_TIMEOUT, check=False
            )
        except (OSError, subprocess.TimeoutExpired) as err:
            raise RobodynError(f"the C compiler {compiler} could not compile: {err}") from err
        if done.returncode != 0:
            tail = (done.stderr or done.stdout).strip().splitlines()[-3:]
            raise RobodynError(f"the C compiler {compiler} failed: {' '.join(tail)}")
        staged = shared.with_suffix(f".{os.getpid()}.tmp")
        shutil.copyfile(built, staged)
        os.replace(staged, shared)


def _warn_no_compiler() -> None:
    global _warned
    if _warned:
        return
    _warned = True
    warnings.warn(
        "no C compiler found (CC, cc, gcc or clang on the PATH): rd.compile's functions run on "
        "CasADi's virtual machine, several times slower than compiled code; install a C "
        "compiler (gcc) to compile them",
        RobodynWarning,
        stacklevel=user_stacklevel(),
    )
