"""A batch's rows under one controller: which runs still go on (:class:`Runs`), and the law
and update of B rows, one stacked call where the controller declares ``takes_rows``, else one
call per live row; a run whose controller refuses its state or returns NaN stops alone."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from robodyn.checks import MAX_INPUT, refused
from robodyn.errors import InputError, RobodynError, SimulationError
from robodyn.simulation.integrators import frozen

if TYPE_CHECKING:
    from robodyn.simulation.closed_loop import Wiring
    from robodyn.simulation.integrators import Law, Update

Array = NDArray[np.float64]


class Runs:
    """Which runs of a batch of B still go on, and why the others stopped."""

    def __init__(self, B: int) -> None:
        self.B = B
        self.alive = np.ones(B, dtype=bool)
        self.failed: dict[int, tuple[float, str]] = {}

    def fail(self, b: int, t: float, reason: str) -> None:
        if self.alive[b]:
            self.alive[b] = False
            self.failed[b] = (t, reason)

    def guard(self, system: Any) -> Callable[[float, Array, Array], Array]:
        """The integrator's check of each step: runs that diverge or leave the model stop and
        keep their state before the step."""

        def guard(t: float, X: Array, after: Array) -> Array:
            finite: Any = (np.abs(after) <= MAX_INPUT).all(axis=1)
            bad = (~finite | system.outside(after)) & self.alive
            for b in np.flatnonzero(bad):
                reason = system.stop_reason(t, after[b]) if finite[b] else None
                self.fail(int(b), t, reason or system.failure(t, X[b]))
            return np.where(self.alive[:, None], after, X)

        return guard


def rows_law(
    wiring: Wiring, one: Law, width: int, runs: Runs, stacked: Callable[[float, Array], Array]
) -> Law:
    """The law of a batch's rows (B, ...) -> (B, width): one stacked call where the controller
    takes rows, else one call per live row. A run whose controller refuses its state (a
    RobodynError) or returns NaN stops; its row gets zeros."""
    B = runs.B

    def per_row(t: float, X: Array, rows: Any) -> Array:
        out = np.zeros((B, width))
        errors: list[RobodynError] = []
        for b in map(int, rows):
            try:
                out[b] = one(t, X[b])
            except SimulationError as err:  # a bad output: this run stops
                errors.append(err)
                runs.fail(b, t, str(err))
            except RobodynError as err:
                errors.append(err)
                runs.fail(b, t, f"the controller refused the state: {err}")
        if t == 0.0 and errors and len(errors) == len(rows):
            raise errors[0]  # every run failed at the start: the controller is wrong
        return out

    if not wiring.takes_rows:

        def each(t: float, X: Array) -> Array:
            return per_row(t, X, np.flatnonzero(runs.alive))

        return each

    def together(t: float, X: Array) -> Array:
        try:
            out = stacked(t, X)
        except ShapeError:
            raise
        except RobodynError:  # a row it refuses: each live row alone, in its place
            out = alone(t, X)
        except (ValueError, TypeError, IndexError) as err:  # numpy's, inside the controller
            if t != 0.0:
                raise
            raise refused(
                "controller",
                f"(t, Q, QD) -> ({B}, {width}) on the stacked rows of {B} runs",
                type(err).__name__,
                f"the controller failed on the stacked rows of {B} runs at t = 0 "
                f"(it declares takes_rows; per-run gains need one row per run): {err}",
            ) from err
        bad = ~np.isfinite(out).all(axis=1) & runs.alive
        for row in np.flatnonzero(bad):
            runs.fail(int(row), t, "the controller returned NaN or infinity")
        return np.where(runs.alive[:, None], out, 0.0)

    def alone(t: float, X: Array) -> Array:
        """Each live row b answered on a block of B copies of it (per-run gains keep their
        row: b's answer is row b); the rows refused stop (all refused at t = 0: an error)."""
        out = np.zeros((B, width))
        live = np.flatnonzero(runs.alive)
        errors: list[RobodynError] = []
        for b in map(int, live):
            try:
                out[b] = stacked(t, np.repeat(X[b : b + 1], B, axis=0))[b]
            except RobodynError as err:
                errors.append(err)
                runs.fail(b, t, f"the controller refused the state: {err}")
        if t == 0.0 and errors and len(errors) == len(live):
            raise errors[0]
        return out

    return together


def rows_update(wiring: Wiring, one: Update, size: int, runs: Runs) -> Update:
    """A sampled controller's update of a batch's rows: stacked where it takes rows, else per
    live row; stopped runs (and runs whose update fails) keep their state."""
    k = wiring.k

    def update(t: float, X: Array) -> Array:
        out = np.array(X)
        alive = np.flatnonzero(runs.alive)
        if wiring.takes_rows:
            try:
                Z = wiring.stacked_update(t, X)
            except RobodynError:
                if t == 0.0:
                    raise
                Z = None
            if Z is not None:
                good = np.isfinite(Z).all(axis=1)
                for row in np.flatnonzero(~good & runs.alive):
                    runs.fail(int(row), t, "the controller's update returned NaN or infinity")
                live = runs.alive
                out[live, -k:] = Z[live]
                return frozen(out)
        for b in map(int, alive):
            try:
                out[b] = one(t, X[b])
            except RobodynError as err:
                if t == 0.0 and not isinstance(err, SimulationError):
                    raise
                runs.fail(b, t, f"the controller's update failed: {err}")
        return frozen(out)

    return update


class ShapeError(InputError):
    """A stacked law's answer of the wrong shape (a fault of the law, not of one run)."""


def as_rows(value: Any, B: int, width: int, what: str, t: float) -> Array:
    out = np.asarray(value, dtype=np.float64)
    if out.shape != (B, width):
        raise ShapeError(
            f"the controller's {what} has shape {out.shape} at t = {t:g} s on stacked rows; "
            f"expected ({B}, {width}) (it declares takes_rows)",
            "controller",
            f"shape ({B}, {width})",
            f"shape {out.shape}",
        )
    return out
