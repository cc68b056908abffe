"""The n joint coordinates of a model: argument checks and the q <-> configuration map.

``q`` has one entry per joint degree of freedom, in Pinocchio's joint order: an angle in [rad]
for revolute and continuous joints, a displacement in [m] for prismatic joints. Pinocchio stores
a continuous joint as (cos, sin), so its configuration vector has ``nq >= n`` entries; a
:class:`JointSpace` converts. It is robodyn's internal interface for every module that takes
joint vectors (statespace, simulation, identification, the CLI, the viewer).

It also makes the one decision between one state and stacked rows (N, n): its ``single``
checks answer None for a block, which the Manipulator's methods hand to robodyn.stacked.

A JointSpace never changes after construction: it is safe to share between threads.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from robodyn.checks import MAX_INPUT, as_float_array, check_block, refused, vector_check
from robodyn.errors import InputError

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

_F64 = np.dtype(np.float64)
_hypot = math.hypot


class JointSpace:
    """Checks of joint vectors and the map between q, shape (n,), and Pinocchio's
    configuration, shape (nq,), for one model.

    Attributes:
        robot: the robot's name (for messages).
        n: number of joint degrees of freedom.
        names: joint names, in q order.
        types: URDF joint types (``"revolute"``, ``"continuous"``, ``"prismatic"``).
        lower, upper: joint limits, shape (n,), [rad] or [m]; +-inf for continuous joints.
        nq: size of Pinocchio's configuration vector.
        identity_map: True when q is Pinocchio's configuration itself (no continuous joint).
    """

    def __init__(self, model: pin.Model, types: Sequence[str], robot: str) -> None:
        self.robot = robot
        self.n: int = model.nv
        self.names: list[str] = list(model.names)[1:]
        self.types: list[str] = list(types)
        self.nq: int = model.nq
        self.identity_map: bool = model.nq == model.nv
        self._shape = (self.n,)
        self._continuous = [kind == "continuous" for kind in self.types]
        lower, upper = [], []
        self._cont_v: list[int] = []
        self._cos_q: list[int] = []
        self._lin_v: list[int] = []
        self._lin_q: list[int] = []
        # Pinocchio orders joints' q and v entries alike, so a walk in joint order maps them.
        for joint, continuous in zip(list(model.joints)[1:], self._continuous):
            iq, iv = joint.idx_q, joint.idx_v
            if continuous:
                self._cont_v.append(iv)
                self._cos_q.append(iq)
                lower.append(-math.inf)
                upper.append(math.inf)
            else:
                self._lin_v.append(iv)
                self._lin_q.append(iq)
                lower.append(float(model.lowerPositionLimit[iq]))
                upper.append(float(model.upperPositionLimit[iq]))
        self._sin_q = [i + 1 for i in self._cos_q]
        self.lower = np.array(lower, dtype=float)
        self.upper = np.array(upper, dtype=float)
        self.lower.setflags(write=False)
        self.upper.setflags(write=False)
        #: zeros of shape (n,), read-only (a zero velocity or acceleration to pass Pinocchio)
        self.zeros = np.zeros(self.n)
        self.zeros.setflags(write=False)
        #: ``vector(x, name)``: x as a float64 array of shape (n,), finite, |x| <= MAX_INPUT;
        #: a block of states (N, n) is an InputError saying stacks are not taken there.
        self.vector: Callable[[Any, str], Vector] = vector_check(
            self.n, functools.partial(self._checked, width=1)
        )
        #: ``state(x, name)``: a state x = [q; qd] as a float64 array of shape (2n,), checked.
        self.state: Callable[[Any, str], Vector] = vector_check(
            2 * self.n, functools.partial(self._checked, width=2)
        )
        #: ``config(q, name)``: checked q as Pinocchio's configuration (q itself when nq == n).
        self.config: Callable[[Any, str], Vector] = (
            self.vector if self.identity_map else self._config_via_map
        )
        # The one decision between one state and stacked rows: the same checks, answering None
        # for a block (N, n) with N >= 1 (not yet checked: robodyn.stacked checks the rows).
        #: ``single(x, name)``: :attr:`vector`, or None for stacked rows (N, n).
        self.single: Callable[[Any, str], Vector | None] = vector_check(
            self.n, functools.partial(self._checked, width=1, rows=True)
        )
        #: ``single_state(x, name)``: :attr:`state`, or None for stacked rows (N, 2n).
        self.single_state: Callable[[Any, str], Vector | None] = vector_check(
            2 * self.n, functools.partial(self._checked, width=2, rows=True)
        )
        #: ``single_config(q, name)``: :attr:`config`, or None for stacked rows (N, n).
        self.single_config: Callable[[Any, str], Vector | None] = (
            self.single if self.identity_map else self._single_config_via_map
        )

    # --- checks ------------------------------------------------------------------------------

    def singles(
        self, a: Any, b: Any, c: Any, names: tuple[str, str, str]
    ) -> tuple[Vector, Vector, Vector] | None:
        """Three checked vectors of shape (n,) at once (inverse and forward dynamics), or None
        when one of them is stacked rows (N, n) (see :attr:`single`).

        The fast path takes float64 arrays of shape (n,) uncopied; anything else goes through
        :attr:`single`, which converts it or raises :class:`InputError`.
        """
        try:
            if a.dtype is _F64 and b.dtype is _F64 and c.dtype is _F64:
                n = self.n
                if (
                    len(a) == n
                    and len(b) == n
                    and len(c) == n
                    and _hypot(*a.tolist()) <= MAX_INPUT
                    and _hypot(*b.tolist()) <= MAX_INPUT
                    and _hypot(*c.tolist()) <= MAX_INPUT
                ):
                    return a, b, c
        except (AttributeError, TypeError):
            pass
        return self._each((a, b, c), names, self.single)  # type: ignore[no-any-return]

    def vectors(
        self, a: Any, b: Any, c: Any, names: tuple[str, str, str]
    ) -> tuple[Vector, Vector, Vector]:
        """:meth:`singles` for one state only: stacked rows are an InputError."""
        checked = self.singles(a, b, c, names)
        if checked is None:
            return self._each((a, b, c), names, self.vector)  # type: ignore[no-any-return]
        return checked

    def all_single(self, values: Sequence[Any], names: Sequence[str]) -> tuple[Vector, ...] | None:
        """Each value checked by :attr:`single`, in turn: the checked vectors, or None at the
        first that is stacked rows (N, n)."""
        return self._each(values, names, self.single)  # type: ignore[no-any-return]

    @staticmethod
    def _each(values: Any, names: Any, check: Any) -> Any:
        """``check`` of each value in turn; None at the first that is stacked rows."""
        checked = []
        for value, name in zip(values, names):
            vector = check(value, name)
            if vector is None:
                return None
            checked.append(vector)
        return tuple(checked)

    def _checked(self, x: Any, name: str, width: int, rows: bool = False) -> Vector | None:
        """The slow path of the checks: x as a checked float64 vector of shape (width * n,);
        for a block of them, None (``rows``) or an InputError saying stacks are not taken.

        Raises:
            InputError: anything else, saying what came and what is valid.
        """
        x = as_float_array(x, name)
        size = width * self.n
        if x.ndim == 2 and x.shape[1] == size and len(x):
            if rows:
                return None
            block = self.rows(x, name, width=width)  # a bad row is named first
            message = (
                f"{name} has shape {block.shape}: stacked states (N, n) are not taken here; "
                f"pass one state of shape ({size},)"
            )
            raise refused(name, f"shape ({size},)", f"shape {block.shape}", message)
        if x.ndim == 2 and x.shape[1] == size:
            raise self.input_error(
                name, f"shape ({size},), or stacked rows (N, {size}) with N >= 1", "no rows"
            )
        if x.shape != (size,):
            expected = f"shape ({size},)" if width == 1 else f"({size},) = [q; qd]"
            raise self.input_error(name, expected, f"shape {x.shape}")
        if not np.isfinite(x).all():
            bad = [self.names[i % self.n] for i in np.flatnonzero(~np.isfinite(x))]
            message = (
                f"{name} holds NaN or infinity at joint{'s' if len(bad) > 1 else ''} "
                f"{', '.join(bad)}; expected finite numbers"
            )
            raise refused(name, "finite numbers", np.array2string(x, precision=4), message)
        if _hypot(*x.tolist()) > MAX_INPUT:
            bad = [self.names[i % self.n] for i in np.flatnonzero(np.abs(x) > MAX_INPUT / 10.0)]
            got = np.array2string(x, precision=4)
            message = (
                f"{name} = {got} is too large (at {', '.join(bad) or 'several joints'}): "
                f"expected a vector of norm <= {MAX_INPUT:g}; beyond it the dynamics overflow"
            )
            raise refused(name, f"norm <= {MAX_INPUT:g}", got, message)
        return np.asarray(x, dtype=np.float64)

    def rows(self, x: Any, name: str, count: int | None = None, width: int = 1) -> Matrix:
        """``x`` as a block of joint vectors, shape (N, width * n) (N = count if given; width 2
        for states [q; qd]), each finite and of norm <= MAX_INPUT: one isfinite over the block;
        a bad row is named by its index.

        Raises:
            InputError: another shape, or a row with NaN, infinity or a huge value.
        """
        block = (
            x if isinstance(x, np.ndarray) and x.dtype == np.float64 else as_float_array(x, name)
        )
        size = width * self.n
        expected = f"({count if count is not None else 'N'}, {size})"
        if block.ndim != 2 or block.shape[1] != size or (count is not None and len(block) != count):
            raise self.input_error(name, f"shape {expected}", f"shape {block.shape}")
        # each entry within MAX_INPUT / sqrt(n) keeps each row's norm within MAX_INPUT
        check_block(block, name, size, bound=MAX_INPUT / np.sqrt(self.n))  # names a bad row
        return np.ascontiguousarray(block)

    def input_error(self, name: str, expected: str, got: str) -> InputError:
        """An InputError for argument ``name``, naming the robot and its joints."""
        joints = ", ".join(self.names[:8]) + (", ..." if self.n > 8 else "")
        message = f"{name} has {got}, expected {expected} for {self.robot} (joints: {joints})"
        return refused(name, expected, got, message)

    # --- the map -----------------------------------------------------------------------------

    def _config_via_map(self, q: Any, name: str) -> Vector:
        """Checked q as Pinocchio's configuration, shape (nq,); ``config`` where some joint is
        continuous."""
        return self.to_config(self.vector(q, name))

    def _single_config_via_map(self, q: Any, name: str) -> Vector | None:
        """``single_config`` where some joint is continuous."""
        single = self.single(q, name)
        return None if single is None else self.to_config(single)

    def to_config(self, q: Vector) -> Vector:
        """Pinocchio's configuration, shape (nq,), for an already checked q, shape (n,): a
        continuous joint's angle becomes (cos, sin). Returns q itself when nq == n."""
        if self.identity_map:
            return q
        config: list[float] = []
        for angle, continuous in zip(q.tolist(), self._continuous):
            if continuous:
                config += (math.cos(angle), math.sin(angle))
            else:
                config.append(angle)
        return np.array(config)

    def from_config(self, config: Any) -> Vector:
        """Joint positions q, shape (n,), from Pinocchio's configuration, shape (nq,); (N, n)
        from stacked configurations (N, nq).

        Raises:
            InputError: config is not a finite vector of shape (nq,) or a block (N, nq).
        """
        config = as_float_array(config, "config")
        if config.shape[-1:] != (self.nq,) or config.ndim > 2 or not np.isfinite(config).all():
            raise self.input_error(
                "config",
                f"finite numbers of shape ({self.nq},) or (N, {self.nq})",
                f"shape {config.shape}",
            )
        q = np.empty((*config.shape[:-1], self.n))
        q[..., self._lin_v] = config[..., self._lin_q]
        q[..., self._cont_v] = np.arctan2(config[..., self._sin_q], config[..., self._cos_q])
        return q
