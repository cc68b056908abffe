"""The one set of rules for the arrays of a trajectory or batch (constructors and files), and
the .npz writer."""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robodyn.checks import as_float_array, check_path, check_writable
from robodyn.errors import InputError, RobodynError

Array = NDArray[np.float64]
#: Most samples a loaded trajectory may hold (a 10^4 s run at 1 kHz).
MAX_SAMPLES = 10_000_001
#: The records of a realistic run (rd.Limits, rd.Sensor), each (N, n), optional in files.
REALISTIC = ("tau_command", "limit_torque", "q_measured")


def checked_currents(currents: Any, N: int) -> tuple[list[str], Array] | None:
    """Motor currents to plot, (names, values (N, m)), as a list of str and a float64 array.

    Raises:
        InputError: anything else, saying what came.
    """
    if currents is None:
        return None
    expected = f"(names, values): a list of m str and finite values of shape ({N}, m)"

    def refuse(message: str, got: str) -> InputError:
        return InputError(f"currents{message}", argument="currents", expected=expected, got=got)

    if not isinstance(currents, (tuple, list)) or len(currents) != 2:
        raise refuse(f" must be {expected}, got {currents!r:.60}", repr(currents)[:60])
    names, values = currents
    if not isinstance(names, (tuple, list)) or not all(isinstance(x, str) for x in names):
        raise refuse(f"' names must be a list of str, got {names!r:.60}", repr(names)[:60])
    try:
        values = as_float_array(values, "currents")
    except InputError as err:
        got = repr(values)[:60]
        raise refuse(f"' values must hold real numbers, got {got}", got) from err
    if values.shape != (N, len(names)):
        raise refuse(
            f"' values have shape {values.shape}, expected {(N, len(names))}: one column per "
            "name, one row per sample",
            f"shape {values.shape}",
        )
    if not np.isfinite(values).all():
        raise refuse("' values hold NaN or infinity", "non-finite values")
    return list(names), values


def is_empty(value: Any) -> bool:
    """True for an optional array left at its default: an array with every axis of length
    0 (a (N, 0) or (0, n) array is a wrong shape, for the check to refuse)."""
    return isinstance(value, np.ndarray) and value.ndim > 0 and not any(value.shape)


def write_npz(path: str | Path, **arrays: Any) -> Path:
    """Write ``arrays`` to a .npz file at ``path``; returns the path.

    Raises:
        RobodynError: the path cannot be written (a missing folder, a full disk, ...).
    """
    path = check_path(path, "path")
    check_writable(path)
    try:
        with path.open("wb") as stream:
            np.savez(stream, **arrays)
    except OSError as err:
        raise RobodynError(
            f"cannot write {str(path)!r}: {err.strerror or err}", path=str(path), reason=str(err)
        ) from err
    return path


def checked_arrays(
    arrays: dict[str, Any],
    robot: Any,
    names: Any,
    state_names: Any,
    controller_names: Any,
    where: str,
    what: str = "trajectory",
) -> dict[str, Any]:
    """The arrays of a trajectory (or batch: with ``what="batch"`` every array but t has a
    leading run axis (B, ...)) as float64, and its names as str and lists of str, or a
    RobodynError naming what is wrong: the one set of rules for files and constructors.

    Args:
        arrays: t and q, qd, qdd, tau, energy, and any of u, actuator_state, controller_state
            (arrays as a file holds them, or anything array-like).
        robot, names, state_names, controller_names: a str (or 0-d str array) and lists (or
            1-D str arrays) of str.
        where: what the arrays come from, for the message (a path, a constructor).
    """

    kind = what

    def bad(what: str) -> RobodynError:
        return RobodynError(
            f"{where} is not a valid robodyn {kind}: {what}", source=where, reason=what
        )

    if isinstance(robot, np.ndarray) and robot.shape == () and robot.dtype.kind == "U":
        robot = str(robot)
    if not isinstance(robot, str):
        raise bad("robot must be a name")
    out: dict[str, Any] = {"robot": robot}
    for key, value in (
        ("joint_names", names),
        ("actuator_state_names", state_names),
        ("controller_state_names", controller_names),
    ):
        if isinstance(value, np.ndarray) and value.ndim == 1:
            value = value.tolist() if value.size and value.dtype.kind == "U" else value
            value = [] if isinstance(value, np.ndarray) and not value.size else value
        if not isinstance(value, (list, tuple)) or not all(isinstance(x, str) for x in value):
            raise bad(f"{key} must be a list of names")
        if len(set(value)) != len(value):  # the CSV's columns would collide
            repeated = sorted({x for x in value if list(value).count(x) > 1})
            raise bad(f"{key} must be distinct, got {', '.join(map(repr, repeated))} twice")
        out[key] = list(value)
    for key, value in arrays.items():
        if not isinstance(value, (np.ndarray, list, tuple)):
            raise bad(
                f"{key} must hold real numbers (an array or a list), got {type(value).__name__}"
            )
        if not isinstance(value, np.ndarray):
            try:
                value = as_float_array(value, key)  # lists: real numbers only (no bools)
            except InputError as err:
                raise bad(str(err)) from err
        if value.dtype.kind not in "iuf":
            raise bad(f"{key} holds {value.dtype} values, expected numbers")
        value = np.asarray(value, dtype=np.float64)  # float64 stays uncopied
        if not np.isfinite(value).all():
            raise bad(f"{key} holds NaN or infinity")
        out[key] = value
    t, q, axes = out["t"], out["q"], 3 if kind == "batch" else 2
    # joints without names (a trajectory built by hand): as many as q's columns
    n = len(out["joint_names"]) or (q.shape[-1] if q.ndim == axes else 0)
    if t.ndim != 1 or not 1 <= len(t) <= MAX_SAMPLES:
        raise bad(f"t has shape {t.shape}, expected (N,) with 1 <= N <= {MAX_SAMPLES}")
    if (np.diff(t) <= 0).any():
        raise bad("t must increase from sample to sample")
    count = len(t)
    runs: tuple[int, ...] = ()
    if kind == "batch":
        first = q.shape[:1] if q.ndim == 3 else None
        if not first or first[0] < 1:
            raise bad(f"q has shape {q.shape}, expected (B, {count}, {n or 'n'}) with B >= 1")
        runs = first
    k = len(out["actuator_state_names"])
    c = len(out["controller_state_names"])
    expected = {
        **{key: (*runs, count, n) for key in ("q", "qd", "qdd", "tau", "u", *REALISTIC)},
        "energy": (*runs, count),
        "actuator_state": (*runs, count, k),
        "controller_state": (*runs, count, c),
    }
    for key, names in (("actuator_state", k), ("controller_state", c)):
        if names and key not in out:  # zeros in its place would be a silent wrong record
            raise bad(f"{key} is missing for its {names} names ({key}_names)")
    for key, shape in expected.items():
        if key in out and out[key].shape != shape:
            raise bad(f"{key} has shape {out[key].shape}, expected {shape}")
    return out


def checked_failures(failed: Any, reasons: Any, out: dict[str, Any], where: str) -> Any:
    """The failed runs of a loaded batch, {run: (time, reason)}, or a RobodynError."""
    B, t = len(out["q"]), out["t"]
    ok = (
        failed is not None
        and reasons is not None
        and failed.dtype.kind in "iuf"
        and failed.ndim == 2
        and failed.shape[1] == 2
        and reasons.shape == (len(failed),)
        and (reasons.size == 0 or reasons.dtype.kind == "U")
        and bool(np.isfinite(failed).all())
    )
    runs = failed[:, 0] if ok else np.zeros(0)
    if ok:
        ok = bool(
            (runs == np.round(runs)).all()
            and ((runs >= 0) & (runs < B)).all()
            and len(set(runs.tolist())) == len(runs)
            and ((failed[:, 1] >= t[0]) & (failed[:, 1] <= t[-1])).all()
        )
    if not ok:
        raise RobodynError(
            f"{where} is not a valid robodyn batch: failed must list distinct runs in [0, {B}) "
            f"with times within [{t[0]:g}, {t[-1]:g}] s and one reason each",
            source=where,
            reason="failed runs",
        )
    return {int(b): (float(time), str(r)) for (b, time), r in zip(failed, reasons)}


def failure_arrays(failed: Any) -> tuple[Any, Any]:
    """failed {run: (time, reason)} as a file holds it: (K, 2) [run, time] and (K,)
    reasons; (None, None) for anything else (which the check refuses)."""
    entries = list(failed.items()) if isinstance(failed, dict) else None
    real = (int, float, np.integer, np.floating)
    if entries is None or not all(
        isinstance(b, (int, np.integer))
        and not isinstance(b, bool)
        and isinstance(entry, tuple)
        and len(entry) == 2
        and isinstance(entry[0], real)
        and not isinstance(entry[0], bool)
        and isinstance(entry[1], str)
        for b, entry in entries
    ):
        return None, None
    try:
        rows = np.array([(b, time) for b, (time, _) in entries], dtype=float).reshape(-1, 2)
    except OverflowError:  # a run index beyond a float
        return None, None
    return rows, np.array([reason for _, (_, reason) in entries], dtype=str)


def write_record(path: str | Path, arrays: dict[str, Any], names: dict[str, Any]) -> Path:
    """Write a trajectory's or batch's arrays and its names (robot: a str; the others lists of
    str) to a .npz file at ``path``; returns the path.

    Raises:
        RobodynError: the path cannot be written.
    """
    texts = {key: np.array(value, dtype=str) for key, value in names.items() if key != "robot"}
    return write_npz(path, **arrays, robot=np.array(names["robot"]), **texts)


#: the names a file holds beside its arrays (robot, joint_names: required)
NAMES = ("robot", "joint_names", "actuator_state_names", "controller_state_names")


def read_record(
    path: str | Path, kind: str, writer: str, keys: tuple[str, ...], required: tuple[str, ...]
) -> tuple[dict[str, Any], dict[str, Any], str]:
    """(the arrays of ``keys`` present, the names (and any other ``required`` entries that are
    no array of ``keys``), the path for messages) of a file written by ``writer``.

    Raises:
        FileNotFoundError: no file at path.
        RobodynError: not an .npz of a robodyn ``kind`` ("trajectory", "batch"), or one that
            lacks a ``required`` entry.
    """
    path = check_path(path, "path")
    if not path.exists():
        raise FileNotFoundError(f"no {kind} file at {str(path)!r}")
    where = repr(str(path))
    if not path.is_file():
        raise RobodynError(
            f"cannot read {where} as a robodyn {kind}: not a regular file",
            source=where,
            reason="not a regular file",
        )
    try:
        with np.load(path, allow_pickle=False) as data:
            if not isinstance(data, np.lib.npyio.NpzFile):
                raise TypeError("not an .npz archive")
            missing = [k for k in (*required, "robot", "joint_names") if k not in data]
            arrays = {k: np.asarray(data[k]) for k in keys if k in data}
            empty = np.zeros(0, dtype=str)
            others = {k: np.asarray(data[k]) for k in required if k in data and k not in keys}
            others.update({k: data.get(k, empty) for k in NAMES})
    except (OSError, ValueError, EOFError, TypeError, KeyError, zipfile.BadZipFile) as err:
        raise RobodynError(
            f"cannot read {where} as a robodyn {kind} (.npz written by {writer}): "
            f"{type(err).__name__}: {err}",
            source=where,
            reason=f"{type(err).__name__}: {err}",
        ) from err
    if missing:
        raise RobodynError(
            f"{where} is not a robodyn {kind}: it lacks {', '.join(missing)}",
            source=where,
            missing=missing,
        )
    return arrays, others, where


def with_defaults(out: dict[str, Any]) -> dict[str, Any]:
    """A checked record's arrays (one run: (N, ...); a batch: (B, N, ...)) with the optional
    ones filled where absent: u = tau, zero actuator and controller states, tau_command = tau,
    zero limit_torque, q_measured = q."""
    samples = out["tau"].shape[:-1]  # (N,) or (B, N)
    out.setdefault("u", np.array(out["tau"]))
    out.setdefault("actuator_state", np.zeros((*samples, len(out["actuator_state_names"]))))
    out.setdefault("controller_state", np.zeros((*samples, len(out["controller_state_names"]))))
    out.setdefault("tau_command", out["tau"])
    out.setdefault("limit_torque", np.zeros_like(out["tau"]))
    out.setdefault("q_measured", out["q"])
    return out
