"""Closed-form M, V, C, G of any loaded arm: :func:`derive` and the :class:`Derivation`.

The forms are built by a recursive Newton-Euler pass over polynomials in sin q_i, cos q_i
(:mod:`robodyn.symbolic.newton_euler`; the book's general derivation gives the same M, V, G),
each entry expanded and reduced by sin^2 + cos^2 = 1, then made a sympy expression:

- G(q) is the recursion with qd = qdd = 0 under gravity;
- M(q) the recursion with qd = 0 and no gravity, M_kj the coefficient of qdd_j in tau_k;
- C(q, qd) by M's Christoffel symbols, C_kj = sum_i (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k)
  qd_i / 2, so Mdot - 2C is skew-symmetric; V(q, qd) = C qd (Coriolis and centripetal, no
  gravity);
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
    refused,
    require_joints,
)
from robodyn.errors import RobodynError
from robodyn.symbolic import lazy
from robodyn.symbolic.newton_euler import Recursion, TrigPolynomials, forms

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
            raise refused(
                "arm",
                f"{self.n} joints",
                f"{arm.n} joints",
                f"Derivation.check: the derivation of {self.name} has {self.n} joints and the "
                f"arm {arm.name} has {arm.n}: expected an arm of {self.n} joints",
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
            raise refused(
                name,
                f"shape {expected}",
                f"shape {value.shape}",
                f"{name} has shape {value.shape}, expected {expected}",
            )
        if not np.abs(value).max(initial=0.0) <= MAX_INPUT:
            raise refused(
                name,
                f"finite, magnitude <= {MAX_INPUT:g}",
                np.array2string(value, precision=4, threshold=20),
                f"{name} holds NaN, infinity or values beyond {MAX_INPUT:g}",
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


#: ``simplify=True`` trigsimps an entry of at most SIMPLIFY_OPS operations (sympy.count_ops):
#: trigsimp's cost grows steeply with size (a second at 100 operations, a minute at 300), and
#: the entries leave the recursion expanded and reduced already (see the module). Entries with
#: float coefficients (a rotated placement, an axis like (1, 1, 0) / sqrt 2) are left alone:
#: trigsimp spends seconds on each factoring floats and finds no equal coefficients to combine.
SIMPLIFY_OPS = 50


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
        simplify: trigsimp the entries small enough for that to be cheap (:data:`SIMPLIFY_OPS`,
            e.g. sin q1 cos q2 + cos q1 sin q2 into sin(q1 + q2)) when the arm's numbers are
            exact (short decimals); every entry is expanded and reduced by
            sin^2 + cos^2 = 1 either way. Seconds up to three joints.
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
        raise refused(
            "symbols",
            "None | 'inertial'",
            repr(symbols)[:40],
            f"symbols must be None or 'inertial', got {symbols!r:.40}",
        )
    lazy.load()
    from tqdm import tqdm

    model = arm.model
    n = arm.n
    taken: set[str] = set()
    q_names = [_identifier(name, taken) for name in arm.joint_names]
    q = [sp.Symbol(name, real=True) for name in q_names]
    qd = [sp.Symbol(_identifier(f"{name}_dot", taken), real=True) for name in q_names]
    bodies, parameters, values = _bodies(arm, symbols == "inertial", taken)
    axes = [_axis(model, i) for i in range(1, model.njoints)]
    ring = TrigPolynomials([kind for kind, _ in axes], parameters)
    recursion = Recursion(
        ring,
        [(kind, [ring.number(v) for v in axis]) for kind, axis in axes],
        [int(p) - 1 for p in list(model.parents)[1:]],  # -1: the base
        [_placement(ring, model.jointPlacements[i]) for i in range(1, model.njoints)],
        [_ring_body(ring, body, parameters) for body in bodies],
    )
    g = ring.number(_number(float(-model.gravity.linear[2])))
    # the expressions the generators stand for: sin q, cos q (revolute) or q; qd; qdd; parameters
    gens: list[sp.Expr] = []
    for qi, (kind, _) in zip(q, axes):
        gens += [sp.sin(qi), sp.cos(qi)] if kind == "R" else [qi]
    gens += qd + [sp.Dummy(f"qdd{i}") for i in range(n)] + parameters  # no qdd in the forms
    entries = n * (n + 1) // 2 + n * n + 2 * n + 2  # M's triangle, C, V, G, T, P
    with tqdm(
        total=3 + entries, desc=f"derive {arm.name}", disable=not progress, file=sys.stderr
    ) as bar:

        def form(p: Any) -> sp.Expr:
            expr = ring.to_expr(p, gens)
            if simplify and ring.exact:
                expr = _tidy(expr)
            bar.update()
            return expr

        polys = forms(recursion, g, [ring.number(_number(float(a))) for a in arm.armature], bar)
        M = sp.zeros(n, n)
        for r in range(n):
            for c in range(r, n):
                M[r, c] = M[c, r] = form(polys.M[r][c])
        C = sp.Matrix(n, n, lambda r, c: form(polys.C[r][c]))
        V = sp.Matrix([form(v) for v in polys.V])
        G = sp.Matrix([form(v) for v in polys.G])
        T, P = form(polys.T), form(polys.P)
    return Derivation(arm.name, q, qd, M, V, C, G, T, P, parameters, values)


def _tidy(expr: sp.Expr) -> sp.Expr:
    """expr trigsimp'd when that is cheap (see SIMPLIFY_OPS)."""
    return sp.trigsimp(expr) if _at_most(expr, SIMPLIFY_OPS) else expr


def _at_most(expr: sp.Expr, size: int) -> bool:
    """True when expr's tree has at most 3 * size nodes (about ``size`` operations), counted
    with an early stop: sympy.count_ops walks a large tree whole."""
    for k, _ in enumerate(sp.preorder_traversal(expr)):
        if k > 3 * size:
            return False
    return True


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


def _placement(ring: TrigPolynomials, placement: Any) -> tuple[list[list[Any]], list[Any]]:
    """(R, p) of a joint placement as ring constants."""
    R = np.asarray(placement.rotation, dtype=float)
    rotation = [[ring.number(_number(float(R[r, c]))) for c in range(3)] for r in range(3)]
    return rotation, [ring.number(v) for v in _vec(placement.translation)]


def _bodies(
    arm: Manipulator, symbolic: bool, taken: set[str]
) -> tuple[list[list[sp.Expr]], list[sp.Symbol], dict[sp.Symbol, float]]:
    """Per joint its ten dynamic parameters in the joint frame (m, m c, I_o's ixx, ixy, iyy,
    ixz, iyz, izz: numbers or symbols), and the symbols kept (unique among ``taken``)."""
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
        bodies.append(params)
    return bodies, parameters, values


def _ring_body(
    ring: TrigPolynomials, body: list[sp.Expr], parameters: list[sp.Symbol]
) -> tuple[Any, list[Any], list[list[Any]]]:
    """(m, h, I_o) of one body's ten parameters (numbers or symbols) as ring elements."""
    index = {p: k for k, p in enumerate(parameters)}
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = (
        ring.parameters[index[v]] if v in index else ring.number(v) for v in body
    )
    return m, [hx, hy, hz], [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]
