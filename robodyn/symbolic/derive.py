"""Closed-form M, V, C, G of any loaded arm: :func:`derive` and the :class:`Derivation`.

The forms are built by a recursive Newton-Euler pass written in sympy (the book's general
derivation gives the same M, V, G; the recursion keeps the expressions linear in the number of
joints, where a Lagrangian with Christoffel symbols differentiates M n^3 times):

- G(q) is the recursion with qd = qdd = 0 under gravity;
- V(q, qd) the recursion with qdd = 0 and no gravity (Coriolis and centripetal only);
- column j of M(q) the recursion with qd = 0, qdd = e_j and no gravity;
- C(q, qd) = (1/2) dV/dqd, which is the Christoffel-symbol C (V is quadratic in qd and its
  Christoffel symbols are symmetric), so C qd = V and Mdot - 2C is skew-symmetric;
- T = qd^T M qd / 2, P the bodies' m g z of their centers of mass.

Each body enters through its ten dynamic parameters in its joint's frame (mass m, first
moments m c, inertia about the joint origin), Pinocchio's and ``arm.parameters()``'s: numbers
read from the model (short decimals become exact rationals; a payload is part of its link's
inertia) or, with ``symbols="inertial"``, symbols of those names. The joints' armature
(reflected rotor inertia, ``arm.armature``) adds to M's diagonal, so T holds its
armature qd^2 / 2.

Symbol names are the joints' and links' names made identifiers (ASCII letters, digits, ``_``;
no Python keyword, builtin or sympy name: ``q_`` in front) and unique (``_2``, ``_3`` appended):
``j-1`` and ``j_1`` become ``j_1`` and ``j_1_2``. Generated code never sees them: lambdify,
to_python and to_c rename the joints ``q0, q1, ...`` and ``qd0, qd1, ...`` first.
"""

from __future__ import annotations

import builtins
import keyword
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from robodyn.checks import (
    MAX_INPUT,
    as_float_array,
    check_arm,
    check_bool,
    check_int,
    require_joints,
)
from robodyn.errors import InputError, RobodynError
from robodyn.symbolic import lazy

if TYPE_CHECKING:
    import sympy as sp

    from robodyn.manipulator import Manipulator
else:
    sp = lazy.sympy

Vec3 = list[Any]
_AXES = {"X": (1, 0, 0), "Y": (0, 1, 0), "Z": (0, 0, 1)}


@dataclass
class Derivation:
    """Closed forms of an arm's dynamics tau = M qdd + V + G (friction aside: F is diagonal).

    Attributes:
        name: the arm's name.
        q, qd: the joint symbols and their rates (lists of sympy symbols, joint order).
        M: inertia matrix, sympy Matrix (n, n); V: Coriolis/centripetal vector (n, 1); C:
            Coriolis matrix (n, n) with C qd = V; G: gravity vector (n, 1).
        T, P: kinetic and potential energy [J] (sympy expressions).
        parameters: the symbols kept for ``symbols="inertial"`` (else empty), in
            ``arm.parameters()`` order (the first 10 n entries).
        values: their values for this arm (substitute them to get its numbers).
    """

    name: str
    q: list[sp.Symbol]
    qd: list[sp.Symbol]
    M: sp.Matrix
    V: sp.Matrix
    C: sp.Matrix
    G: sp.Matrix
    T: sp.Expr
    P: sp.Expr
    parameters: list[sp.Symbol] = field(default_factory=list)
    values: dict[sp.Symbol, float] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.q)

    def latex(self) -> str:
        """M, V and G as LaTeX (``\\dot{q}`` for the rates), one equation each."""
        names = {d: rf"\dot{{{sp.latex(s)}}}" for s, d in zip(self.q, self.qd)}
        parts = [
            rf"M(q) = {sp.latex(self.M, symbol_names=names)}",
            rf"V(q, \dot{{q}}) = {sp.latex(self.V, symbol_names=names)}",
            rf"G(q) = {sp.latex(self.G, symbol_names=names)}",
        ]
        return "\n\n".join(parts)

    def lambdify(self) -> LambdifiedDynamics:
        """NumPy functions ``M(q)``, ``V(q, qd)``, ``C(q, qd)``, ``G(q)`` of these forms (common
        subexpressions shared); q of shape (n,) or stacked (N, n). With ``symbols="inertial"``
        the parameters are substituted by :attr:`values` first.

        Raises:
            RobodynError: the forms hold parameters without values (e.g. the book's ``m1``):
                substitute numbers first with :func:`robodyn.symbolic.substitute`.
        """
        forms, q, qd = self.numeric_forms()
        return LambdifiedDynamics(q, qd, forms)

    def numeric_forms(self) -> tuple[dict[str, sp.Matrix], list[sp.Symbol], list[sp.Symbol]]:
        """(M, V, C, G by name, q, qd) with :attr:`values` substituted and the joints renamed
        ``q0, q1, ...`` and ``qd0, qd1, ...``: what generated code is made of.

        Raises:
            RobodynError: the forms hold parameters without values.
        """
        forms = {k: getattr(self, k) for k in ("M", "V", "C", "G")}
        if self.values:
            forms = {k: v.subs(self.values) for k, v in forms.items()}
        free = set().union(*(v.free_symbols for v in forms.values())) - set(self.q) - set(self.qd)
        if free:
            names = sorted(map(str, free))
            raise RobodynError(
                f"the forms of {self.name} still hold symbols {', '.join(names)}: substitute "
                f"numbers first, e.g. rd.symbolic.substitute(d, {names[0]}=1.0, ...)"
            )
        q = [sp.Symbol(f"q{i}", real=True) for i in range(self.n)]
        qd = [sp.Symbol(f"qd{i}", real=True) for i in range(self.n)]
        renamed = dict(zip(self.q, q)) | dict(zip(self.qd, qd))
        return {k: v.xreplace(renamed) for k, v in forms.items()}, q, qd

    def check(self, arm: Manipulator, samples: int = 20, seed: int = 0) -> float:
        """The worst relative difference of M, V and G from ``arm``'s Pinocchio dynamics over
        ``samples`` seeded random states (q within the limits and [-pi, pi], |qd| <= 2).

        Raises:
            InputError: not an arm, an arm of another number of joints, bad samples or seed.
            RobodynError: the forms hold parameters without values.
        """
        check_arm(arm, "Derivation.check")
        if arm.n != self.n:
            raise InputError(
                f"Derivation.check: the derivation of {self.name} has {self.n} joints and the "
                f"arm {arm.name} has {arm.n}: expected an arm of {self.n} joints",
                argument="arm",
                expected=f"{self.n} joints",
                got=f"{arm.n} joints",
            )
        samples = check_int(samples, "samples", minimum=1, maximum=10**5)
        rng = np.random.default_rng(check_int(seed, "seed"))
        f = self.lambdify()
        lower, upper = arm.position_limits
        lower, upper = np.maximum(lower, -np.pi), np.minimum(upper, np.pi)
        worst = 0.0
        for _ in range(samples):
            q, qd = rng.uniform(lower, upper), rng.uniform(-2, 2, arm.n)
            for ours, theirs in (
                (f.M(q), arm.M(q)),
                (f.V(q, qd), arm.V(q, qd)),
                (f.G(q), arm.G(q)),
            ):
                worst = max(worst, float(np.abs(ours - theirs).max() / (1 + np.abs(theirs).max())))
        return worst

    def to_python(self, path: str | Any) -> Any:
        """Write a standalone Python module (NumPy only) with functions M(q), V(q, qd),
        C(q, qd), G(q) of these forms; returns the path."""
        from robodyn.symbolic.codegen import write_python

        return write_python(self, path)

    def to_c(self, path: str | Any) -> Any:
        """Write a standalone C file with functions ``<name>_M(const double *q, double *out)``
        and likewise V, C, G (row-major outputs); returns the path."""
        from robodyn.symbolic.codegen import write_c

        return write_c(self, path)


class LambdifiedDynamics:
    """NumPy functions of a :class:`Derivation` (see :meth:`Derivation.lambdify`), one
    compiled function per form, common subexpressions shared within it."""

    def __init__(self, q: list[sp.Symbol], qd: list[sp.Symbol], forms: dict[str, sp.Matrix]):
        self.n = len(q)
        self._shapes = {k: v.shape for k, v in forms.items()}
        self._functions = {
            k: sp.lambdify((q, qd), list(v), modules="numpy", cse=True) for k, v in forms.items()
        }

    def _checked(self, x: Any, name: str, shape: tuple[int, ...] | None) -> np.ndarray:
        """x as float64 of shape (n,) or (N, n) (``shape``: that of q), each value finite and of
        magnitude <= MAX_INPUT, as the arm's own methods take them."""
        value = as_float_array(x, name)
        if value.shape[-1:] != (self.n,) or value.ndim > 2 or shape not in (None, value.shape):
            expected = f"({self.n},) or (N, {self.n})" if shape is None else f"{shape} (q's)"
            raise InputError(
                f"{name} has shape {value.shape}, expected {expected}",
                argument=name,
                expected=f"shape {expected}",
                got=f"shape {value.shape}",
            )
        if not np.abs(value).max(initial=0.0) <= MAX_INPUT:
            raise InputError(
                f"{name} holds NaN, infinity or values beyond {MAX_INPUT:g}",
                argument=name,
                expected=f"finite, magnitude <= {MAX_INPUT:g}",
                got=np.array2string(value, precision=4, threshold=20),
            )
        return value

    def _part(self, key: str, q: Any, qd: Any) -> np.ndarray:
        q = self._checked(q, "q", None)
        qd = np.zeros_like(q) if qd is None else self._checked(qd, "qd", q.shape)
        lead = q.shape[:-1]
        values = self._functions[key](list(np.moveaxis(q, -1, 0)), list(np.moveaxis(qd, -1, 0)))
        if lead:
            values = [np.broadcast_to(np.asarray(v, dtype=float), lead) for v in values]
            block = np.stack(values, axis=-1)
        else:
            block = np.array(values, dtype=float)
        rows, cols = self._shapes[key]
        shape = (*lead, rows, cols) if key in ("M", "C") else (*lead, rows)
        return np.ascontiguousarray(block.reshape(shape))

    def M(self, q: Any) -> np.ndarray:
        """M(q): (n, n), or (N, n, n) for stacked q."""
        return self._part("M", q, None)

    def V(self, q: Any, qd: Any) -> np.ndarray:
        """V(q, qd): (n,), or (N, n)."""
        return self._part("V", q, qd)

    def C(self, q: Any, qd: Any) -> np.ndarray:
        """C(q, qd): (n, n), or (N, n, n)."""
        return self._part("C", q, qd)

    def G(self, q: Any) -> np.ndarray:
        """G(q): (n,), or (N, n)."""
        return self._part("G", q, None)


# --- derive ----------------------------------------------------------------------------------


#: ``simplify=True`` expands an entry of at most EXPAND_OPS operations (sympy.count_ops; larger
#: ones stay as the recursion wrote them: expanding them takes seconds each) and trigsimps it
#: when then at most SIMPLIFY_OPS: trigsimp's cost grows steeply with size (a second at 50
#: operations, a minute at 300). The bounds keep the default to seconds up to three joints.
EXPAND_OPS, SIMPLIFY_OPS = 600, 50


def derive(
    arm: Manipulator,
    simplify: bool = True,
    symbols: str | None = None,
    *,
    progress: bool = False,
) -> Derivation:
    """The closed forms of ``arm``'s M, V, C, G, T, P (see the module).

    Args:
        arm: any loaded arm (continuous joints become angles), with its payloads and armature.
        simplify: expand and trigsimp the entries small enough for that to be cheap
            (:data:`EXPAND_OPS`, :data:`SIMPLIFY_OPS`): seconds up to three joints.
        symbols: None (numbers from the model) or ``"inertial"``: each body's mass, first
            moments and inertia about its joint origin as symbols (``m_<link>``,
            ``mcx_<link>``, ..., ``Izz_<link>``), whose values are in :attr:`Derivation.values`.
        progress: show a progress bar (tqdm) on stderr.

    Raises:
        InputError: not an arm, a non-bool simplify or progress, or an unknown ``symbols``.
        RobodynError: the arm has no moving joints, or a joint type without a closed form.
        MissingDependencyError: sympy is not installed (the ``symbolic`` extra).
    """
    check_arm(arm, "derive")
    require_joints(arm, "derive")
    simplify = check_bool(simplify, "simplify")
    progress = check_bool(progress, "progress")
    if not (symbols is None or (isinstance(symbols, str) and symbols == "inertial")):
        raise InputError(
            f"symbols must be None or 'inertial', got {symbols!r:.40}",
            argument="symbols",
            expected="None | 'inertial'",
            got=repr(symbols)[:40],
        )
    lazy.load()
    from tqdm import tqdm

    model = arm.model
    taken: set[str] = set()
    q_names = [_identifier(name, taken) for name in arm.joint_names]
    q = [sp.Symbol(name, real=True) for name in q_names]
    qd = [sp.Symbol(_identifier(f"{name}_dot", taken), real=True) for name in q_names]
    bodies, parameters, values = _bodies(arm, symbols == "inertial", taken)
    axes = [_axis(model, i) for i in range(1, model.njoints)]
    parents = [int(p) - 1 for p in list(model.parents)[1:]]  # -1: the base
    placements = [_placement(model.jointPlacements[i]) for i in range(1, model.njoints)]
    poses = _poses(q, axes, parents, placements)
    g = float(-model.gravity.linear[2])
    zero = [sp.Integer(0)] * arm.n
    n = arm.n
    entries = n * (n + 1) // 2 + 2 * n + n * n if simplify else 0  # M's triangle, V, G, C
    with tqdm(
        total=n + 2 + entries, desc=f"derive {arm.name}", disable=not progress, file=sys.stderr
    ) as bar:
        recursion = _Recursion(axes, parents, poses, bodies)
        G = sp.Matrix(recursion.torques(zero, zero, g))
        bar.update()
        V = sp.Matrix(recursion.torques(qd, zero, 0))
        bar.update()
        columns = []
        for j in range(n):
            unit = [sp.Integer(1 if k == j else 0) for k in range(n)]
            columns.append(recursion.torques(zero, unit, 0))
            bar.update()
        M = sp.Matrix(n, n, lambda r, c: columns[c][r])
        M = (M + M.T) / 2  # exactly symmetric; the recursion gives both triangles alike
        M += sp.diag(*(_number(float(a)) for a in arm.armature))  # reflected rotor inertia
        if simplify:
            M, V, G = _tidy_symmetric(M, bar), V.applyfunc(_ticked(bar)), G.applyfunc(_ticked(bar))
        C = V.jacobian(qd) / 2
        if simplify:
            C = C.applyfunc(_ticked(bar))
    qdv = sp.Matrix(qd)
    T = (qdv.T * M * qdv)[0] / 2
    P = recursion.potential(g)
    return Derivation(arm.name, q, qd, M, V, C, G, T, P, parameters, values)


def _tidy(expr: sp.Expr) -> sp.Expr:
    """expr expanded and trigsimp'd where that is cheap (see EXPAND_OPS, SIMPLIFY_OPS)."""
    if not _at_most(expr, EXPAND_OPS):
        return expr
    expanded = sp.expand(expr)
    if not _at_most(expanded, SIMPLIFY_OPS):
        return expanded
    return sp.trigsimp(expanded)


def _at_most(expr: sp.Expr, size: int) -> bool:
    """True when expr's tree has at most 3 * size nodes (about ``size`` operations), counted
    with an early stop: sympy.count_ops walks a large tree whole, for minutes."""
    for k, _ in enumerate(sp.preorder_traversal(expr)):
        if k > 3 * size:
            return False
    return True


def _ticked(bar: Any) -> Any:
    def tidy(expr: sp.Expr) -> sp.Expr:
        result = _tidy(expr)
        bar.update()
        return result

    return tidy


def _tidy_symmetric(M: sp.Matrix, bar: Any) -> sp.Matrix:
    """The symmetric M with each entry of its upper triangle tidied once, and mirrored."""
    tidy = _ticked(bar)
    n = M.rows
    out = sp.zeros(n, n)
    for r in range(n):
        for c in range(r, n):
            out[r, c] = out[c, r] = tidy(M[r, c])
    return out


def _identifier(name: str, taken: set[str], prefix: str = "q") -> str:
    """``name`` made a readable, unique symbol name (see the module), added to ``taken``."""
    clean = re.sub(r"[^0-9A-Za-z_]", "_", name) or prefix
    if clean[0].isdigit() or keyword.iskeyword(clean) or _reserved(clean):
        clean = f"{prefix}_{clean}"
    unique, k = clean, 2
    while unique in taken:
        unique, k = f"{clean}_{k}", k + 1
    taken.add(unique)
    return unique


def _reserved(name: str) -> bool:
    """A builtin's or a sympy name (``cos``, ``pi``, ``E``, ``lambda``...), which would read as
    that in sympy's string forms and in generated code."""
    return hasattr(builtins, name) or hasattr(lazy.load(), name)


def _number(x: float) -> sp.Expr:
    """x as sympy: 0 and +-1 exactly for rounding noise, short decimals as rationals."""
    if abs(x) < 1e-12:
        return sp.Integer(0)
    for digits in range(0, 7):
        rounded = round(x, digits)
        if abs(x - rounded) <= 1e-12 * max(1.0, abs(x)):
            return sp.Rational(repr(rounded)) if digits else sp.Integer(int(rounded))
    return sp.Float(x, 17)


def _vec(values: Sequence[float]) -> Vec3:
    return [_number(float(v)) for v in values]


def _axis(model: Any, i: int) -> tuple[str, Vec3]:
    """(kind, axis in the joint frame) of joint i: kind "R" (revolute, also continuous) or "P"."""
    joint = model.joints[i]
    name = joint.shortname()
    match = re.fullmatch(r"JointModel(R|P|RUB)([XYZ])", name)
    if match:
        kind = "P" if match.group(1) == "P" else "R"
        return kind, [sp.Integer(v) for v in _AXES[match.group(2)]]
    if name in ("JointModelRevoluteUnaligned", "JointModelRevoluteUnboundedUnaligned"):
        return "R", _vec(joint.extract().axis)
    if name == "JointModelPrismaticUnaligned":
        return "P", _vec(joint.extract().axis)
    raise RobodynError(f"joint {model.names[i]!r} ({name}) has no closed form in robodyn.symbolic")


def _placement(placement: Any) -> tuple[sp.Matrix, sp.Matrix]:
    R = sp.Matrix(3, 3, [_number(float(v)) for v in np.asarray(placement.rotation).ravel()])
    return R, sp.Matrix(_vec(placement.translation))


def _rotation(axis: Vec3, angle: sp.Expr) -> sp.Matrix:
    """Rodrigues' rotation about the unit axis by angle."""
    k = sp.Matrix(axis)
    K = sp.Matrix([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return sp.eye(3) + sp.sin(angle) * K + (1 - sp.cos(angle)) * (K * K)


def _poses(
    q: list[sp.Symbol],
    axes: list[tuple[str, Vec3]],
    parents: list[int],
    placements: list[tuple[sp.Matrix, sp.Matrix]],
) -> list[tuple[sp.Matrix, sp.Matrix]]:
    """World (R, o) of every joint frame after its motion."""
    poses: list[tuple[sp.Matrix, sp.Matrix]] = []
    for i, ((kind, axis), parent, (R_pl, p_pl)) in enumerate(zip(axes, parents, placements)):
        R_p, o_p = poses[parent] if parent >= 0 else (sp.eye(3), sp.zeros(3, 1))
        R_j = R_p * R_pl
        o_j = o_p + R_p * p_pl
        if kind == "R":
            R_i, o_i = R_j * _rotation(axis, q[i]), o_j
        else:
            R_i, o_i = R_j, o_j + R_j * sp.Matrix(axis) * q[i]
        poses.append((R_i, o_i))
    return poses


def _bodies(
    arm: Manipulator, symbolic: bool, taken: set[str]
) -> tuple[list[Any], list[sp.Symbol], dict[sp.Symbol, float]]:
    """Per joint (m, h (3,), I_o (3, 3)) in the joint frame, and the symbols kept (their names
    unique among ``taken``)."""
    model = arm.model
    bodies, parameters, values = [], [], {}
    names = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
    for i, link in zip(range(1, model.njoints), arm.body_names):
        numbers = np.asarray(model.inertias[i].toDynamicParameters(), dtype=float)
        if symbolic:
            link_name = re.sub(r"[^0-9A-Za-z_]", "_", link)
            params = [sp.Symbol(_identifier(f"{n}_{link_name}", taken), real=True) for n in names]
            parameters += params
            values.update(dict(zip(params, numbers.tolist())))
        else:
            params = [_number(float(v)) for v in numbers]
        m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = params
        I_o = sp.Matrix([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        bodies.append((m, sp.Matrix([hx, hy, hz]), I_o))
    return bodies, parameters, values


def _cross(a: sp.Matrix, b: sp.Matrix) -> sp.Matrix:
    return sp.Matrix(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


class _Recursion:
    """The recursive Newton-Euler pass in world coordinates, each body's wrench about its joint
    origin (f = m a_o + alpha x h + w x (w x h), n = I_o alpha + w x (I_o w) + h x a_o)."""

    def __init__(
        self,
        axes: list[tuple[str, Vec3]],
        parents: list[int],
        poses: list[tuple[sp.Matrix, sp.Matrix]],
        bodies: list[Any],
    ) -> None:
        self.parents = parents
        self.kinds = [kind for kind, _ in axes]
        self.origins = [o for _, o in poses]
        self.axes = [R * sp.Matrix(axis) for (_, axis), (R, _) in zip(axes, poses)]
        self.world = [(m, R * h, R * J * R.T) for (m, h, J), (R, _) in zip(bodies, poses)]
        self.children: list[list[int]] = [[] for _ in parents]
        for i, p in enumerate(parents):
            if p >= 0:
                self.children[p].append(i)

    def torques(self, qd: Sequence[sp.Expr], qdd: Sequence[sp.Expr], g: float) -> list[sp.Expr]:
        n = len(self.parents)
        zero = sp.zeros(3, 1)
        w, alpha, a = [zero] * n, [zero] * n, [zero] * n
        base_a = sp.Matrix([0, 0, _number(g)])  # the base accelerates up: gravity
        for i, p in enumerate(self.parents):
            w_p, alpha_p, a_p = (w[p], alpha[p], a[p]) if p >= 0 else (zero, zero, base_a)
            o_p = self.origins[p] if p >= 0 else zero
            s, r = self.axes[i], self.origins[i] - o_p
            a_i = a_p + _cross(alpha_p, r) + _cross(w_p, _cross(w_p, r))
            if self.kinds[i] == "R":
                w[i] = w_p + s * qd[i]
                alpha[i] = alpha_p + s * qdd[i] + _cross(w_p, s * qd[i])
            else:
                w[i], alpha[i] = w_p, alpha_p
                a_i = a_i + s * qdd[i] + 2 * _cross(w_p, s * qd[i])
            a[i] = a_i
        forces: list[sp.Matrix] = [zero] * n
        moments: list[sp.Matrix] = [zero] * n
        tau: list[sp.Expr] = [sp.Integer(0)] * n
        for i in reversed(range(n)):
            m, h, inertia = self.world[i]
            f = m * a[i] + _cross(alpha[i], h) + _cross(w[i], _cross(w[i], h))
            moment = inertia * alpha[i] + _cross(w[i], inertia * w[i]) + _cross(h, a[i])
            for c in self.children[i]:
                f = f + forces[c]
                moment = moment + moments[c] + _cross(self.origins[c] - self.origins[i], forces[c])
            forces[i], moments[i] = f, moment
            tau[i] = (self.axes[i].T * (moment if self.kinds[i] == "R" else f))[0]
        return tau

    def potential(self, g: float) -> sp.Expr:
        """P = sum g (m z_o + h_z), the bodies' centers of mass at height (m z_o + h_z) / m."""
        return sum(
            (_number(g) * (m * o[2] + h[2]) for (m, h, _), o in zip(self.world, self.origins)),
            sp.Integer(0),
        )
