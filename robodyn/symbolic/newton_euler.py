"""The recursive Newton-Euler pass of :func:`robodyn.symbolic.derive`, over polynomials.

Each joint angle enters through two plain variables s_i = sin q_i and c_i = cos q_i (a prismatic
joint's q_i is a variable itself), so every quantity of the recursion is a polynomial with exact
rational coefficients in them, the rates and (``symbols="inertial"``) the inertial parameters.
sympy's sparse polynomials (``sympy.polys.rings``) do that arithmetic orders of magnitude faster
than expression trees, and each product is reduced by s_i^2 = 1 - c_i^2: every entry leaves in
its normal form (s_i to the power 0 or 1), expanded, with whatever cancels cancelled exactly.

Each body is expressed in its own joint frame (after the joint's motion), where its inertia is
constant: the textbook's outward-inward recursion (Craig, ch. 6), each body's wrench about its
joint origin (f = m a_o + alpha x h + w x (w x h), n = I_o alpha + w x (I_o w) + h x a_o).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction
from typing import TYPE_CHECKING, Any, NamedTuple

from robodyn.symbolic import lazy

if TYPE_CHECKING:
    import sympy as sp
else:
    sp = lazy.sympy

Poly = Any  # a sympy.polys.rings.PolyElement
Vector = list[Poly]  # 3 entries
Matrix3 = list[list[Poly]]  # 3 rows of 3


class TrigPolynomials:
    """The ring of the recursion: generators s_i, c_i (revolute joint i) or x_i (prismatic), the
    rates qd_i, the accelerations qdd_i and the ``parameters``, over the rationals."""

    def __init__(self, kinds: Sequence[str], parameters: Sequence[sp.Symbol]) -> None:
        from sympy.polys.domains import QQ
        from sympy.polys.rings import ring

        names: list[str] = []
        for i, kind in enumerate(kinds):
            names += [f"s{i}", f"c{i}"] if kind == "R" else [f"x{i}"]
        n = len(kinds)
        names += [f"qd{i}" for i in range(n)] + [f"qdd{i}" for i in range(n)]
        names += [f"p{k}" for k in range(len(parameters))]
        self.ring = ring(names, QQ)[0]
        self.parameters = [self.ring.gens[names.index(f"p{k}")] for k in range(len(parameters))]
        self.qd = [self.ring.gens[names.index(f"qd{i}")] for i in range(n)]
        self.qdd = [self.ring.gens[names.index(f"qdd{i}")] for i in range(n)]
        #: per joint, the generator indices (s, c) of a revolute joint, (x,) of a prismatic one
        self.joint_gens = [
            (names.index(f"s{i}"), names.index(f"c{i}")) if k == "R" else (names.index(f"x{i}"),)
            for i, k in enumerate(kinds)
        ]
        self._pairs = [g for g in self.joint_gens if len(g) == 2]
        self.exact = True  # False once a number that is no short decimal came in

    def gen(self, index: int) -> Poly:
        return self.ring.gens[index]

    def number(self, value: Any) -> Poly:
        """A sympy number or float as a constant polynomial, exactly (a float's binary value)."""
        if isinstance(value, (sp.Float, float)):
            self.exact = False
            fraction = Fraction(float(value))
        else:
            rational = sp.Rational(value)
            fraction = Fraction(int(rational.p), int(rational.q))
        return self.ring.ground_new(self.ring.domain(fraction.numerator, fraction.denominator))

    def reduce(self, p: Poly) -> Poly:
        """p with every s_i^e (e >= 2) rewritten as s_i^(e mod 2) (1 - c_i^2)^(e // 2)."""
        if not any(m[s] > 1 for m in p.itermonoms() for s, _ in self._pairs):
            return p
        out: dict[tuple[int, ...], Any] = {}
        for monom, coeff in p.iterterms():
            terms = [(list(monom), coeff)]
            for s, c in self._pairs:
                power = monom[s]
                if power < 2:
                    continue
                half, expanded = power // 2, []
                for m, a in terms:
                    for j in range(half + 1):
                        m2 = m.copy()
                        m2[s], m2[c] = power % 2, m[c] + 2 * j
                        expanded.append((m2, a * (-1) ** j * math.comb(half, j)))
                terms = expanded
            for m, a in terms:
                key = tuple(m)
                out[key] = out.get(key, 0) + a
        return self.ring({m: a for m, a in out.items() if a})

    def diff_q(self, p: Poly, i: int) -> Poly:
        """dp/dq_i: ds/dq = c, dc/dq = -s for a revolute joint."""
        gens = self.joint_gens[i]
        if len(gens) == 1:
            return p.diff(self.gen(gens[0]))
        s, c = (self.gen(k) for k in gens)
        return self.reduce(p.diff(s) * c - p.diff(c) * s)

    def rotation(self, axis: Vector, i: int) -> Matrix3:
        """Rodrigues' rotation about the unit axis by q_i: I + s K + (1 - c) K^2."""
        s, c = (self.gen(k) for k in self.joint_gens[i])
        k = axis
        zero = self.ring.zero
        K = [[zero, -k[2], k[1]], [k[2], zero, -k[0]], [-k[1], k[0], zero]]
        KK = matmul(K, K)
        one = self.ring.one
        return [
            [
                (one if r == col else zero) + s * K[r][col] + (one - c) * KK[r][col]
                for col in range(3)
            ]
            for r in range(3)
        ]

    def to_expr(self, p: Poly, gens: Sequence[sp.Expr]) -> sp.Expr:
        """p as a sympy expression, ``gens`` standing for the generators (sin q_i, cos q_i, q_i,
        qd_i, qdd_i, parameters): a sum over the monomials of the rates and parameters, each
        times its polynomial in the joint variables (fewer operations than fully expanded).
        Coefficients are rationals, or floats when an inexact number came in."""
        joint = sum(len(g) for g in self.joint_gens)
        groups: dict[tuple[int, ...], list[sp.Expr]] = {}
        for monom, coeff in p.iterterms():
            if self.exact:
                number: sp.Expr = sp.Rational(int(coeff.numerator), int(coeff.denominator))
            else:
                number = sp.Float(int(coeff.numerator) / int(coeff.denominator), 17)
            powers = [g**e for g, e in zip(gens[:joint], monom[:joint]) if e]
            groups.setdefault(monom[joint:], []).append(sp.Mul(number, *powers))
        return sp.Add(
            *(
                sp.Mul(sp.Add(*terms), *(g**e for g, e in zip(gens[joint:], outer) if e))
                for outer, terms in groups.items()
            )
        )


class Forms(NamedTuple):
    """The polynomial forms: M, C (n, n), V, G (n,), T, P."""

    M: list[list[Poly]]
    C: list[list[Poly]]
    V: list[Poly]
    G: list[Poly]
    T: Poly
    P: Poly


def forms(recursion: Recursion, g: Poly, armature: Sequence[Poly], bar: Any) -> Forms:
    """M (armature on its diagonal), C, V = C qd, G, T = qd^T M qd / 2 and P of the arm under
    gravity g [m/s^2] along -z; ``bar`` (tqdm) ticks three times."""
    P = recursion.P
    n, zero = len(P.qd), P.ring.zero
    G = recursion.torques([zero] * n, [zero] * n, g)  # qd = qdd = 0: gravity alone
    bar.update()
    M = mass_matrix(recursion)
    for i, a in enumerate(armature):  # reflected rotor inertia
        M[i][i] += a
    bar.update()
    C = christoffel(P, M)
    V = [sum((C[k][j] * P.qd[j] for j in range(n)), zero) for k in range(n)]
    T = sum((M[r][c] * P.qd[r] * P.qd[c] for r in range(n) for c in range(n)), zero) / 2
    bar.update()
    return Forms(M, C, V, G, T, recursion.potential(g))


def mass_matrix(recursion: Recursion) -> list[list[Poly]]:
    """M (n, n): the torques at qd = 0 and no gravity are M qdd, read off by qdd's
    coefficients (and symmetrized against rounding of the inputs)."""
    P = recursion.P
    n = len(P.qd)
    tau = recursion.torques([P.ring.zero] * n, P.qdd, P.ring.zero)
    M = [[tau[k].diff(P.qdd[j]) for j in range(n)] for k in range(n)]
    return [[(M[k][j] + M[j][k]) / 2 for j in range(n)] for k in range(n)]


def christoffel(P: TrigPolynomials, M: list[list[Poly]]) -> list[list[Poly]]:
    """C (n, n) by the Christoffel symbols of M:
    C_kj = sum_i (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) qd_i / 2, so that Mdot - 2C is
    skew-symmetric and C qd = V exactly."""
    n = len(M)
    dM = [[[P.diff_q(M[k][j], i) for i in range(n)] for j in range(n)] for k in range(n)]
    return [
        [
            sum(
                ((dM[k][j][i] + dM[k][i][j] - dM[i][j][k]) * P.qd[i] for i in range(n)),
                P.ring.zero,
            )
            / 2
            for j in range(n)
        ]
        for k in range(n)
    ]


def matmul(A: Matrix3, B: Matrix3) -> Matrix3:
    return [
        [A[r][0] * B[0][c] + A[r][1] * B[1][c] + A[r][2] * B[2][c] for c in range(3)]
        for r in range(3)
    ]


def transpose(A: Matrix3) -> Matrix3:
    return [[A[c][r] for c in range(3)] for r in range(3)]


def matvec(A: Matrix3, v: Vector) -> Vector:
    return [A[r][0] * v[0] + A[r][1] * v[1] + A[r][2] * v[2] for r in range(3)]


def cross(a: Vector, b: Vector) -> Vector:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def add(*vectors: Vector) -> Vector:
    return [sum(parts[1:], parts[0]) for parts in zip(*vectors)]


def scale(v: Vector, k: Poly) -> Vector:
    return [x * k for x in v]


def dot(a: Vector, b: Vector) -> Poly:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


class Recursion:
    """The recursive Newton-Euler pass in the joint frames over :class:`TrigPolynomials`.

    Args:
        P: the ring.
        axes: per joint its kind ("R" or "P") and unit axis (3 ring constants) in its frame.
        parents: per joint its parent joint's index, -1 for the base.
        placements: per joint (R, p) of its frame (before its motion) in its parent's frame.
        bodies: per joint (m, h (3,), I_o (3, 3)) in its frame, ring elements.
    """

    def __init__(
        self,
        P: TrigPolynomials,
        axes: Sequence[tuple[str, Vector]],
        parents: Sequence[int],
        placements: Sequence[tuple[Matrix3, Vector]],
        bodies: Sequence[tuple[Poly, Vector, Matrix3]],
    ) -> None:
        self.P, self.parents, self.bodies = P, list(parents), list(bodies)
        self.kinds = [kind for kind, _ in axes]
        self.axes = [axis for _, axis in axes]
        #: per joint, R (its frame in its parent's) and r (its origin in its parent's frame)
        self.relative: list[tuple[Matrix3, Vector]] = []
        for i, ((kind, axis), (R_pl, p_pl)) in enumerate(zip(axes, placements)):
            if kind == "R":
                R = [[P.reduce(x) for x in row] for row in matmul(R_pl, P.rotation(axis, i))]
                self.relative.append((R, p_pl))
            else:
                x = P.gen(P.joint_gens[i][0])
                self.relative.append((R_pl, add(p_pl, scale(matvec(R_pl, axis), x))))
        self.children: list[list[int]] = [[] for _ in parents]
        for i, p in enumerate(parents):
            if p >= 0:
                self.children[p].append(i)

    def _rmul(self, A: Matrix3, v: Vector) -> Vector:
        return [self.P.reduce(x) for x in matvec(A, v)]

    def _cross(self, a: Vector, b: Vector) -> Vector:
        return [self.P.reduce(x) for x in cross(a, b)]

    def torques(self, qd: Sequence[Poly], qdd: Sequence[Poly], g: Poly) -> list[Poly]:
        """tau (n,) of the rates qd and accelerations qdd under gravity g [m/s^2] along -z."""
        P, n = self.P, len(self.parents)
        zero = [P.ring.zero] * 3
        w, alpha, a = [zero] * n, [zero] * n, [zero] * n
        for i, p in enumerate(self.parents):
            w_p, alpha_p, a_p = (w[p], alpha[p], a[p]) if p >= 0 else (zero, zero, [*zero[:2], g])
            R, r = self.relative[i]
            Rt, z = transpose(R), self.axes[i]
            a_i = self._rmul(Rt, add(a_p, cross(alpha_p, r), cross(w_p, cross(w_p, r))))
            w_in, alpha_in = self._rmul(Rt, w_p), self._rmul(Rt, alpha_p)
            if self.kinds[i] == "R":
                w[i] = add(w_in, scale(z, qd[i]))
                alpha[i] = add(alpha_in, scale(z, qdd[i]), self._cross(w_in, scale(z, qd[i])))
            else:
                w[i], alpha[i] = w_in, alpha_in
                a_i = add(a_i, scale(z, qdd[i]), scale(self._cross(w_in, z), 2 * qd[i]))
            a[i] = a_i
        forces, moments = [zero] * n, [zero] * n
        tau = [P.ring.zero] * n
        for i in reversed(range(n)):
            m, h, inertia = self.bodies[i]
            f = add(scale(a[i], m), cross(alpha[i], h), cross(w[i], cross(w[i], h)))
            moment = add(
                matvec(inertia, alpha[i]), cross(w[i], matvec(inertia, w[i])), cross(h, a[i])
            )
            for c in self.children[i]:
                R, r = self.relative[c]
                f_c = matvec(R, forces[c])
                f = add(f, f_c)
                moment = add(moment, matvec(R, moments[c]), cross(r, f_c))
            forces[i] = [P.reduce(x) for x in f]
            moments[i] = [P.reduce(x) for x in moment]
            tau[i] = dot(self.axes[i], moments[i] if self.kinds[i] == "R" else forces[i])
        return tau

    def potential(self, g: Poly) -> Poly:
        """P = sum g (m z_o + (R h)_z): world heights from the z rows of the frames."""
        P = self.P
        one, zero = P.ring.one, P.ring.zero
        rows: list[Vector] = []  # e_z^T R_world<-i
        heights: list[Poly] = []
        total = zero
        for i, parent in enumerate(self.parents):
            row_p, z_p = (
                (rows[parent], heights[parent]) if parent >= 0 else ([zero, zero, one], zero)
            )
            R, r = self.relative[i]
            rows.append([P.reduce(dot(row_p, [R[0][c], R[1][c], R[2][c]])) for c in range(3)])
            heights.append(P.reduce(z_p + dot(row_p, r)))
            m, h, _ = self.bodies[i]
            total += g * (m * heights[i] + dot(rows[i], h))
        return P.reduce(total)
