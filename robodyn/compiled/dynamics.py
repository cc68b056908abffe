"""``rd.compile(arm)``: the arm's dynamics as CasADi functions (``rd.Compiled``).

M, V, G, the inverse dynamics (Newton-Euler, with the armature and the friction F(qd) =
damping qd + Coulomb sign(qd)), the forward dynamics (the articulated-body algorithm) and the
linearization of x = [q; qd] by automatic differentiation, each for one state (n,) or stacked
states (N, n), equal to the arm's own to round-off. ``fast.functions`` hands the CasADi
functions to users' own optimization (their inputs and outputs are column vectors).

Needs the ``compiled`` extra (``pip install robodyn[compiled]``: casadi), imported only here.
The methods evaluate the functions as generated C, compiled once and cached
(:mod:`robodyn.compiled.cache`); without a C compiler, on CasADi's virtual machine.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robodyn.checks import check_arm
from robodyn.compiled.cache import compiled
from robodyn.compiled.expressions import aba, rnea, tree
from robodyn.errors import RobodynError, SingularInertiaError
from robodyn.optional import require

Array = NDArray[np.float64]


class Compiled:
    """An arm's dynamics as CasADi functions (build one with :func:`compile`).

    Attributes:
        arm: the arm it was generated from.
        n: its number of joints.
        functions: {"M", "V", "G", "inverse_dynamics", "forward_dynamics", "linearize"}:
            casadi.Function of column vectors (q), (q, qd), (q, qd, qdd) or (q, qd, tau),
            symbolic (they take CasADi symbols and differentiate).
        shared_object: the compiled C the methods evaluate (robodyn.compiled.cache: cached
            by a hash of the code), or None without a C compiler (then CasADi's virtual
            machine evaluates them).
    """

    def __init__(self, arm: Any) -> None:
        ca = require("casadi", "rd.compile")
        check_arm(arm, "rd.compile")
        try:
            joints = tree(arm.model)
        except ValueError as err:
            raise RobodynError(f"rd.compile cannot generate {arm.name}'s dynamics: {err}") from err
        self.arm, self.n = arm, arm.n
        n = self.n
        q, qd, qdd, tau = (ca.SX.sym(name, n) for name in ("q", "qd", "qdd", "tau"))
        gravity = np.asarray(arm.gravity, dtype=float)
        none = np.zeros(3)
        armature = np.asarray(arm.armature, dtype=float)
        damping = np.asarray(arm.description.damping, dtype=float)
        coulomb = np.asarray(arm.description.friction, dtype=float)
        friction = ca.DM(damping) * qd + ca.DM(coulomb) * ca.sign(qd)
        zero = ca.SX.zeros(n)
        mass = ca.jacobian(rnea(ca, joints, q, zero, qdd, none), qdd) + ca.diag(ca.DM(armature))
        coriolis = rnea(ca, joints, q, qd, zero, none)
        gravity_torque = rnea(ca, joints, q, zero, zero, gravity)
        inverse = rnea(ca, joints, q, qd, qdd, gravity) + ca.DM(armature) * qdd + friction
        forward = aba(ca, joints, q, qd, tau - friction, gravity, armature)
        x = ca.vertcat(q, qd)
        xdot = ca.vertcat(qd, forward)
        self.functions: dict[str, Any] = {
            "M": ca.Function("M", [q], [mass], ["q"], ["M"]),
            "V": ca.Function("V", [q, qd], [coriolis], ["q", "qd"], ["V"]),
            "G": ca.Function("G", [q], [gravity_torque], ["q"], ["G"]),
            "inverse_dynamics": ca.Function(
                "inverse_dynamics", [q, qd, qdd], [inverse], ["q", "qd", "qdd"], ["tau"]
            ),
            "forward_dynamics": ca.Function(
                "forward_dynamics", [q, qd, tau], [forward], ["q", "qd", "tau"], ["qdd"]
            ),
            "linearize": ca.Function(
                "linearize",
                [q, qd, tau],
                [ca.jacobian(xdot, x), ca.jacobian(xdot, tau)],
                ["q", "qd", "tau"],
                ["A", "B"],
            ),
        }
        #: The functions as compiled C (robodyn.compiled.cache), what the methods evaluate;
        #: the symbolic ``functions`` when there is no compiler.
        core = {k: f for k, f in self.functions.items() if k != "linearize"}
        self._numeric, self.shared_object = compiled(ca, core, arm.name)
        self._ca = ca
        self._maps: dict[tuple[str, int], Any] = {}

    def __repr__(self) -> str:
        return f"rd.Compiled({self.arm.name}, n={self.n})"

    # --- the dynamics -------------------------------------------------------------------

    def M(self, q: ArrayLike) -> Array:
        """M(q), (n, n) or stacked (N, n, n) [kg m^2 / kg]."""
        return self._call("M", (q,), ("q",), square=True)

    def V(self, q: ArrayLike, qd: ArrayLike) -> Array:
        """V(q, qd) = C(q, qd) qd, (n,) or (N, n) [N m / N]."""
        return self._call("V", (q, qd), ("q", "qd"))

    def G(self, q: ArrayLike) -> Array:
        """G(q), (n,) or (N, n) [N m / N]."""
        return self._call("G", (q,), ("q",))

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Array:
        """tau = M qdd + V + F(qd) + G, (n,) or (N, n)."""
        return self._call("inverse_dynamics", (q, qd, qdd), ("q", "qd", "qdd"))

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> Array:
        """qdd of M qdd = tau - V - F(qd) - G (articulated-body algorithm), (n,) or (N, n).

        Raises:
            SingularInertiaError: M is singular at a state (the first such is named).
        """
        qdd = self._call("forward_dynamics", (q, qd, tau), ("q", "qd", "tau"))
        finite = np.isfinite(qdd).all(axis=-1)
        if not finite.all():
            at = np.asarray(q, dtype=float)
            raise SingularInertiaError.at(self.arm.name, at if at.ndim == 1 else at[~finite][0])
        return qdd

    def linearize(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> tuple[Array, Array]:
        """(A, B) of d/dt [q; qd] = f(q, qd, tau) at one state: A (2n, 2n), B (2n, n), by
        automatic differentiation (Coulomb friction's sign has slope 0 away from qd = 0)."""
        checked = [
            self.arm.joints.vector(x, name) for x, name in zip((q, qd, tau), ("q", "qd", "tau"))
        ]
        if "linearize" not in self._numeric:  # its code is the largest: compiled when asked
            lazy = {"linearize": self.functions["linearize"]}
            self._numeric.update(compiled(self._ca, lazy, f"{self.arm.name}_linearize")[0])
        A, B = self._numeric["linearize"](*checked)
        return np.array(A, dtype=np.float64), np.array(B, dtype=np.float64)

    def _call(
        self, name: str, values: tuple[Any, ...], names: tuple[str, ...], square: bool = False
    ) -> Array:
        joints = self.arm.joints
        single = joints.all_single(values, names)
        if single is not None:
            out = np.array(self._numeric[name](*single), dtype=np.float64)
            return out if square else out.ravel()
        first = joints.rows(values[0], names[0])
        count = len(first)
        rows = [first] + [joints.rows(x, label, count) for x, label in zip(values[1:], names[1:])]
        mapped = self._maps.get((name, count))
        if mapped is None:
            mapped = self._maps[(name, count)] = self._numeric[name].map(count)
        out = np.array(mapped(*(r.T for r in rows)), dtype=np.float64)
        if square:
            n = self.n
            return np.ascontiguousarray(out.reshape(n, count, n).transpose(1, 0, 2))
        return np.ascontiguousarray(out.T)


def compile(arm: Any) -> Compiled:  # noqa: A001 (rd.compile, as API.md names it)
    """The arm's dynamics as CasADi functions (:class:`Compiled`).

    Raises:
        MissingDependencyError: casadi is missing (the ``compiled`` extra).
        InputError: arm is no rd.Manipulator.
        RobodynError: a joint the generator does not take.
    """
    return Compiled(arm)
