"""The controller protocol: :class:`Controller` (controllers with memory) and the checks every
controller shares (gains, references, states).

A controller is any callable ``controller(t, q, qd) -> tau``; one with memory subclasses
:class:`Controller`: it has a state z of ``state_size`` entries that the simulation integrates
with the plant (``period=None``: ``zdot = derivative(t, q, qd, z)``, by the same integrator and
at the same stages as the plant) or updates at the sample times ``t = k period``
(``z_next = update(t, q, qd, z)``, the output held between samples). Its output is
``output(t, q, qd, z)``. At a sample time t_k the output uses the state z_k and the update gives
z_(k+1), the state-space difference equation u_k = h(y_k, z_k), z_(k+1) = g(y_k, z_k).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robodyn.checks import (
    all_finite,
    as_float_array,
    check_bool,
    check_callable,
    check_scalar,
    check_time,
    checked_vector,
    refused,
    takes_arguments,
)
from robodyn.errors import InputError
from robodyn.trajectory import Hold, Reference

Array = NDArray[np.float64]


class Controller:
    """Base of controllers with memory (see the module).

    Subclasses set ``state_size`` and ``state_names`` and define :meth:`output`, and
    :meth:`derivative` (continuous state) or :meth:`update` (sampled state); the defaults are
    no state, ``z0 = 0``, ``zdot = 0`` and, for a sampled controller, the forward-Euler step
    ``z + period * derivative(...)`` of its continuous law (so any continuous controller runs
    digitally once it has a ``period``). A controller whose ``uses_actuator_state`` is True
    also receives ``s=``, the plant's actuator states (shape (k,)), in all three.

    Every hook a run uses is declared here with its default; a subclass declares its own as
    class attributes (``period = 0.01``, ``state_size = 1`` in its body) or sets them in its
    ``__init__`` (a period is given at construction, never patched on afterwards).

    Attributes:
        state_size: entries of z (0: none).
        state_names: one name per entry of z (empty: "z0", "z1", ...).
        period: None (continuous) or the sample period [s], a whole multiple of the step.
        uses_actuator_state: whether output/derivative/update receive ``s=``.
        takes_rows: True: its methods take stacked rows q, qd (B, n), z (B, state_size) in a
            batch and answer each row as they answer it alone; False: a batch calls it per row.
    """

    state_size: int = 0
    state_names: list[str] = []
    period: float | None = None
    uses_actuator_state: bool = False
    takes_rows: bool = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """A subclass that redefines ``output`` or ``derivative`` but not ``evaluate`` gets
        the default ``evaluate`` (its own two methods), not an ancestor's shortcut."""
        super().__init_subclass__(**kwargs)
        own = vars(cls)
        if ("output" in own or "derivative" in own) and "evaluate" not in own:
            cls.evaluate = Controller.evaluate  # type: ignore[method-assign]

    def evaluate(self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any) -> tuple[Any, Any]:
        """(tau, zdot): the output and the state's derivative together, what a run asks at
        every stage of a continuous controller; by default ``output`` and ``derivative``. A law
        whose two share work (a reference, a regressor) computes it once here."""
        return self.output(t, q, qd, z, **kwargs), self.derivative(t, q, qd, z, **kwargs)

    def initial_state(self, q0: Array, qd0: Array) -> Array:
        """z0, shape (state_size,), at the start (q0, qd0, shape (n,)); zeros by default."""
        checked_protocol(self, 0.0, q0, qd0)
        return np.zeros(self.state_size)

    def output(self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any) -> Array:
        """tau (shape (n,)): torques, or the actuator inputs on a plant. A controller without
        state that defines ``__call__(t, q, qd)`` instead gets this output from it."""
        if type(self).__call__ is Controller.__call__:
            raise NotImplementedError(f"{type(self).__name__} defines no output()")
        return self(t, q, qd)

    def derivative(self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any) -> Array:
        """zdot, shape (state_size,) (or (B, state_size) for stacked rows), of a continuous
        state; zeros by default."""
        return np.zeros(checked_protocol(self, t, q, qd, z).shape)

    def update(self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any) -> Array:
        """z at the next sample, shape (state_size,); by default z + period * derivative."""
        z = checked_protocol(self, t, q, qd, z)
        period = self.period if self.period is not None else 0.0
        return np.asarray(z + period * self.derivative(t, q, qd, z, **kwargs), dtype=np.float64)

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        """The output at the initial state z0 (the whole controller when it has no state)."""
        z = self.initial_state(q, qd) if self.state_size else _EMPTY
        return self.output(t, q, qd, z)


_EMPTY = np.zeros(0)
_EMPTY.flags.writeable = False


@dataclass(frozen=True)
class Layout:
    """What a run needs to know of a controller, checked (see :func:`controller_layout`).

    Attributes:
        size: entries of its state z; names: one name per entry; period: None (continuous)
            or its sample period [s]; uses_actuator_state: whether it receives ``s=``;
        takes_rows: whether a batch gives it stacked rows (B, n) (False: one row per call).
    """

    size: int
    names: list[str]
    period: float | None
    uses_actuator_state: bool
    takes_rows: bool = False


def controller_layout(controller: Any) -> Layout:
    """The checked layout of a controller: a plain callable ``(t, q, qd) -> tau`` has no state;
    a :class:`Controller` has ``state_size`` (an integer >= 0), ``state_names`` (a list or
    tuple of as many distinct non-empty str; empty: "z0", "z1", ...), ``period`` (None or a
    time > 0), ``uses_actuator_state`` and ``takes_rows`` (bools), and its methods take the
    protocol's arguments. A plain callable may carry ``takes_rows`` (``f.takes_rows = True``);
    this is the one place such an optional attribute is read.

    Raises:
        InputError: anything else, naming the controller's class and the attribute.
    """
    if not isinstance(controller, Controller):
        check_callable(controller, "controller", "(t, q, qd) -> u or an rd.control.Controller", 3)
        rows = check_bool(getattr(controller, "takes_rows", False), "controller.takes_rows")
        return Layout(0, [], None, False, rows)
    kind = type(controller).__name__
    rows = check_bool(controller.takes_rows, f"{kind}.takes_rows")
    size = controller.state_size
    integer = isinstance(size, (int, np.integer)) and not isinstance(size, (bool, np.bool_))
    if not (integer and 0 <= size <= 10**6):  # a float (even 2.0) is no size: np.zeros needs int
        raise refused(
            "state_size",
            "int in [0, 1000000]",
            repr(size)[:40],
            f"{kind}.state_size must be an integer in [0, 1000000], got {size!r:.40}",
        )
    uses_s = check_bool(controller.uses_actuator_state, f"{kind}.uses_actuator_state")
    period = controller.period
    period = None if period is None else check_time(period, f"{kind}.period")
    names = controller.state_names
    if not isinstance(names, (list, tuple)) or not all(isinstance(x, str) and x for x in names):
        raise refused(
            "state_names",
            f"list of {size} str",
            repr(names)[:60],
            f"{kind}.state_names must be a list of {size} non-empty str, got {names!r:.60}",
        )
    names = list(names) or [f"z{i}" for i in range(size)]
    if len(names) != size or len(set(names)) != size:
        raise refused(
            "state_names",
            f"{size} distinct names",
            repr(names)[:80],
            f"{kind}.state_names has {len(names)} names for state_size = {size}; expected "
            f"{size} distinct names, one per entry of its state, got {names!r:.80}",
        )
    cls = type(controller)
    if cls.output is Controller.output and cls.__call__ is Controller.__call__:
        raise refused(
            "controller",
            "output() defined",
            f"{kind} without output()",
            f"{kind} defines no output(self, t, q, qd, z, **kwargs): a Controller needs one "
            "(or, without state, __call__(self, t, q, qd))",
        )
    keywords = {"s": None} if uses_s else {}
    methods = [("initial_state", 2, {}), ("output", 4, keywords)]
    methods += [("derivative", 4, keywords)] if period is None else [("update", 4, keywords)]
    for method, count, extra in methods:
        arguments = ("q0, qd0" if count == 2 else "t, q, qd, z") + (", s=" if extra else "")
        if (size or method == "output") and not takes_arguments(
            getattr(controller, method), count, **extra
        ):
            raise refused(
                "controller",
                f"{method}({arguments})",
                f"{kind}.{method} of another signature",
                f"{kind}.{method} must take ({arguments}); its signature does not",
            )
    return Layout(size, names, period, uses_s, rows)


def checked_protocol(controller: Any, t: Any, q: Any, qd: Any, z: Any = None) -> Array:
    """z, shape (state_size,) (or (B, state_size) with stacked q (B, n)), given with (t, q, qd)
    to a controller's protocol method: t a finite time [s], q and qd finite numbers, z finite
    of the controller's size (None: no z).

    Raises:
        InputError: anything else.
    """
    check_scalar(t, "t", what="time", maximum=1e9)
    q, qd = as_float_array(q, "q"), as_float_array(qd, "qd")
    if not (np.isfinite(q).all() and np.isfinite(qd).all()):
        raise finite_states_error(controller, q, qd)
    arm = getattr(controller, "arm", None)
    n = getattr(arm, "n", None)
    if n is not None and (q.shape[-1:] != (n,) or qd.shape != q.shape or q.ndim > 2):
        raise refused(
            "q",
            f"shape ({n},) or (B, {n})",
            f"shapes {q.shape}, {qd.shape}",
            f"{type(controller).__name__} got q of shape {q.shape} and qd of shape {qd.shape}; "
            f"its arm {getattr(arm, 'name', '')} has {n} joints: one state ({n},) each, or "
            f"stacked (B, {n})",
        )
    if z is None:
        return _EMPTY
    if q.ndim == 2:  # stacked rows: z (B, state_size)
        return checked_memory(controller, z, q)
    name = f"z (the state of {type(controller).__name__})"
    return checked_vector(z, name, controller.state_size)


def check_period(period: Any) -> float | None:
    """A controller's sample period: None or a time > 0 [s].

    Raises:
        InputError: not None and not a finite time > 0.
    """
    return None if period is None else check_time(period, "period")


def gain(value: ArrayLike, name: str, n: int | None) -> Array:
    """A gain >= 0: a scalar (spread to (n,)), shape (n,), or (B, n) per run of a batch.

    Raises:
        InputError: another shape, NaN or infinity (said as such), or a negative entry.
    """
    gain = as_float_array(value, name, ndmin=1)
    if gain.shape == (1,) and n is not None:
        gain = np.full(n, gain[0])
    per_run = gain.ndim == 2 and n is not None and gain.shape[1] == n  # (B, n): one row per run
    if not per_run and (gain.ndim != 1 or (n is not None and gain.shape != (n,))):
        raise refused(
            name,
            f"scalar, ({n},) or (B, {n})",
            f"shape {gain.shape}",
            f"{name} must be a finite scalar, shape ({n},), or (B, {n}) for per-run gains of "
            f"simulate_batch; got shape {gain.shape}",
        )
    if not np.isfinite(gain).all():
        raise refused(
            name,
            "finite values",
            str(gain.tolist())[:80],
            f"{name} must be finite; got {gain.tolist()!s:.80} (NaN or infinity)",
        )
    if (gain < 0).any():
        raise refused(
            name,
            ">= 0",
            str(gain.tolist()),
            f"{name} must be >= 0"
            + (" (a negative gain destabilizes)" if name != "integral_limit" else "")
            + f", got {gain.tolist()}",
        )
    return gain


def probe_reference(reference: Any, size: int | None, pose: bool = False) -> tuple[Any, ...]:
    """reference(0.0), checked: three arrays, the first (n,) (or (4, 4) for a pose reference)."""
    try:
        values = tuple(reference(0.0))
    except (TypeError, ValueError) as err:
        values = ()
        if isinstance(err, ValueError) and not isinstance(err, InputError):
            raise refused(
                "reference",
                "(q_d, qd_d, qdd_d)",
                type(err).__name__,
                f"reference(0) failed: {err}",
            ) from err
    shapes = [np.shape(v) for v in values] if len(values) == 3 else []
    first_ok = bool(shapes) and (
        shapes[0] == (4, 4)
        if pose
        else len(shapes[0]) == 1 and shapes[0][0] == (size or shapes[0][0])
    )
    if not first_ok:
        raise refused(
            "reference",
            "r(t) -> three arrays",
            repr(values)[:80],
            "a reference must be a callable r(t) -> (q_d, qd_d, qdd_d) of arrays of shape "
            f"({size if size is not None else 'n'},) (or a set point); r(0) gave {values!r:.80}",
        )
    return values


def as_reference(target: Any, n: int | None) -> Reference:
    if callable(target):
        probe_reference(target, n)
        return target  # type: ignore[no-any-return]
    reference = Hold(target)
    if n is not None and reference.q.shape != (n,):
        raise refused(
            "q_ref",
            f"shape ({n},)",
            f"shape {reference.q.shape}",
            f"q_ref has shape {reference.q.shape}, expected ({n},)",
        )
    return reference


def checked_state(x: Any, size: int, name: str, which: str = "q") -> Array:
    """A joint vector (``which``: "q" or "qd") given to a controller called directly, or an
    InputError."""
    value = as_float_array(x, which)
    if value.shape[-1:] != (size,) or value.ndim > 2:  # one state, or stacked (B, n)
        raise refused(
            which,
            f"shape ({size},)",
            f"shape {value.shape}",
            f"{name} got {which} of shape {value.shape}; it was built for {size} joints",
        )
    return value


_NDARRAY = np.ndarray


def joint_states(controller: Any, q: Any, qd: Any, size: int) -> tuple[Array, Array]:
    """(q, qd) given to a controller called directly: arrays whose last axis has ``size``
    entries pass as they are (one state (n,) or stacked (B, n)); anything else is converted
    and checked.

    Raises:
        InputError: q or qd of another shape.
    """
    if q.__class__ is _NDARRAY and qd.__class__ is _NDARRAY:  # the integrators' states
        shape = q.shape
        if shape == qd.shape and shape[-1:] == (size,) and len(shape) <= 2:
            if q.dtype.kind == qd.dtype.kind == "f":
                return q, qd
    name = type(controller).__name__
    q, qd = checked_state(q, size, name), checked_state(qd, size, name, "qd")
    if q.shape != qd.shape:
        raise refused(
            "qd",
            f"shape {q.shape}",
            f"shape {qd.shape}",
            f"{name} got q of shape {q.shape} and qd of shape {qd.shape}; they must match",
        )
    return q, qd


def checked_memory(controller: Any, z: Any, q: Array) -> Array:
    """The state z given to a controller's output, derivative or update with q (or anything
    of q's shape), (n,) or stacked (B, n): finite, shape (state_size,) or (B, state_size).

    Raises:
        InputError: anything else.
    """
    shape = (*q.shape[:-1], controller.state_size)
    if not (isinstance(z, np.ndarray) and z.dtype == np.float64 and z.shape == shape):
        z = as_float_array(z, "z")
        if z.shape != shape:
            raise refused(
                "z",
                f"shape {shape}",
                f"shape {z.shape}",
                f"{type(controller).__name__} got z of shape {z.shape} with q of shape "
                f"{q.shape}; expected {shape} (its state_size = {controller.state_size} per "
                "state)",
            )
    if not (all_finite(z) if z.ndim == 1 else np.isfinite(z).all()):
        raise refused(
            "z",
            "finite values",
            "NaN or infinity",
            f"{type(controller).__name__} got z with NaN or infinity; expected finite values",
        )
    return z  # type: ignore[no-any-return]


def finite_states_error(controller: Any, q: Any, qd: Any) -> InputError:
    """The error for a controller given NaN or infinity in q or qd."""
    which = "q" if not np.isfinite(q).all() else "qd"
    return refused(
        which,
        "finite values",
        "NaN or infinity",
        f"{type(controller).__name__} got {which} with NaN or infinity; expected finite "
        "joint states",
    )
