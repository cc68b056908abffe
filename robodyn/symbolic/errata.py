"""The book's printed forms of Examples 2.2-1 and 2.2-2 and Exercise 2.2-3, compared entry by
entry with their derivation (:func:`robodyn.symbolic.textbook`): :func:`errata`.

:data:`PRINTED` transcribes every printed equation of the three into sympy, as printed (with
their misprints): the scalar equations of motion and the matrix forms. A scalar equation i,
written ``lhs = tau_i``, is split into the M, V, G form: its coefficient of qdd_j is M<i><j>, its
terms in the rates V<i>, the rest G<i>. An entry that differs from the derivation is an
:class:`Erratum`. Nothing here is a typed list of errors: change a transcription and the errata
change.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from robodyn.checks import refused
from robodyn.symbolic import lazy
from robodyn.symbolic.textbook import PARAMETERS, textbook

if TYPE_CHECKING:
    import sympy as sp
else:
    sp = lazy.sympy

#: Printed equations: example -> [(equation, form)], form(q, qd, qdd, p) giving either
#: ("scalar", i, lhs) for equation ``lhs = tau_i`` (i 1-based) or ("matrix", M, V, G).
Form = Callable[[list[Any], list[Any], list[Any], list[Any]], tuple[Any, ...]]


def _polar_9(q, qd, qdd, p):  # type: ignore[no-untyped-def]
    (theta, r), (thetad, rd), (thetadd, _), (m, g) = q, qd, qdd, p
    return ("scalar", 1, m * r**2 * thetadd + 2 * m * r * rd * thetad + m * g * r * sp.cos(theta))


def _polar_10(q, qd, qdd, p):  # type: ignore[no-untyped-def]
    (theta, r), (thetad, _), (_, rdd), (m, g) = q, qd, qdd, p
    return ("scalar", 2, m * rdd - m * r * thetad**2 - m * g * sp.sin(theta))


def _polar_11(q, qd, qdd, p):  # type: ignore[no-untyped-def]
    (theta, r), (thetad, _), _, (m, g) = q, qd, qdd, p
    M = sp.Matrix([[m * r**2, 0], [0, m]])
    V = sp.Matrix([2 * m * r * thetad, -m * r * thetad**2])
    G = sp.Matrix([m * g * r * sp.cos(theta), m * g * sp.sin(theta)])
    return ("matrix", M, V, G)


def _elbow_13(q, qd, qdd, p):  # type: ignore[no-untyped-def]
    (t1, t2), (t1d, t2d), (t1dd, t2dd), (m1, m2, a1, a2, g) = q, qd, qdd, p
    c2, s2 = sp.cos(t2), sp.sin(t2)
    return (
        "scalar",
        1,
        ((m1 + m2) * a1**2 + m2 * a2**2 + 2 * m2 * a1 * a2 * c2) * t1dd
        + (m2 * a2**2 + m2 * a1 * a2 * c2) * t2dd
        - m2 * a1 * a2 * (2 * t1d * t2d + t2d**2) * s2
        + (m1 + m2) * g * a1 * sp.cos(t1)
        + m2 * g * a2 * sp.cos(t1 + t2),
    )


def _elbow_14(q, qd, qdd, p):  # type: ignore[no-untyped-def]
    (t1, t2), (t1d, _), (t1dd, t2dd), (_, m2, a1, a2, g) = q, qd, qdd, p
    return (
        "scalar",
        2,
        (m2 * a2**2 + m2 * a1 * a2 * sp.cos(t2)) * t1dd
        + m2 * a2**2 * t2dd
        + m2 * a1 * a2 * t1d**2 * sp.sin(t2)
        + m2 * g * a2 * sp.cos(t1 + t2),
    )


def _elbow_15(q, qd, qdd, p):  # type: ignore[no-untyped-def]
    (t1, t2), (t1d, t2d), _, (m1, m2, a1, a2, g) = q, qd, qdd, p
    c2, s2 = sp.cos(t2), sp.sin(t2)
    M = sp.Matrix([[m1 + m2, m2 * a1 * a2 * c2], [m2 * a1 * a2 * c2, m2 * a2**2]])
    V = sp.Matrix([-m2 * a1 * a2 * (2 * t1d * t2d + t2d**2) * s2, m2 * a1 * a2 * t1d**2 * s2])
    G = sp.Matrix(
        [
            (m1 + m2) * g * a1 * sp.cos(t1) + m2 * g * a2 * sp.cos(t1 + t2),
            m2 * g * a2 * sp.cos(t1 + t2),
        ]
    )
    return ("matrix", M, V, G)


def _cylindrical_2(q, qd, qdd, p):  # type: ignore[no-untyped-def]
    (_, h, r), (thetad, _, rd), _, (J, m1, m2, g) = q, qd, qdd, p
    M = sp.diag(J + m2 * r**2, m1 + m2, m2)
    V = sp.Matrix([2 * m2 * r * rd * thetad, 0, -m2 * thetad**2])
    G = sp.Matrix([0, (m1 + m2) * g * h, 0])
    return ("matrix", M, V, G)


#: example -> (textbook arm, [(printed equation number, its transcription)])
PRINTED: dict[str, tuple[str, list[tuple[str, Form]]]] = {
    "2.2-1": ("polar", [("(9)", _polar_9), ("(10)", _polar_10), ("(11)", _polar_11)]),
    "2.2-2": ("elbow", [("(13)", _elbow_13), ("(14)", _elbow_14), ("(15)", _elbow_15)]),
    "2.2-3": ("cylindrical", [("(2)", _cylindrical_2)]),
}


@dataclass(frozen=True)
class Erratum:
    """One printed entry that differs from the derivation.

    Attributes:
        example: the book's number, e.g. "2.2-2" (Example 2.2-1, 2.2-2; Exercise 2.2-3).
        equation: the printed equation number, e.g. "(15)".
        entry: "M<i><j>", "V<i>" or "G<i>" (1-based).
        printed, derived: the two forms (sympy).
    """

    example: str
    equation: str
    entry: str
    printed: sp.Expr
    derived: sp.Expr

    def __str__(self) -> str:
        return (
            f"{self.example} eq. {self.equation}, {self.entry}: printed {self.printed}, "
            f"derived {self.derived}"
        )


def errata(printed: dict[str, tuple[str, list[tuple[str, Form]]]] | None = None) -> list[Erratum]:
    """Every printed entry of :data:`PRINTED` (or of ``printed``, a transcription of the same
    shape) that differs from the book's own derivation, in book order.

    Raises:
        InputError: ``printed`` is not of :data:`PRINTED`'s shape.
        MissingDependencyError: sympy is not installed (the ``symbolic`` extra).
    """
    if printed is not None:
        _check_printed(printed)
    lazy.load()
    found: list[Erratum] = []
    for example, (arm, equations) in (printed or PRINTED).items():
        d = textbook(arm)
        qdd = [sp.Symbol(f"{s}_ddot", real=True) for s in d.q]
        for equation, form in equations:
            for entry, ours, theirs in _entries(form(d.q, d.qd, qdd, d.parameters), d, qdd):
                if sp.simplify(sp.expand_trig(ours - theirs)) != 0:
                    found.append(Erratum(example, equation, entry, ours, sp.factor(theirs)))
    return found


def _check_printed(printed: Any) -> None:
    """Refuse a transcription that is not {example: (textbook arm, [(equation, form)])}."""

    def valid(arm: Any, equations: Any) -> bool:
        return (
            arm in PARAMETERS
            and isinstance(equations, list)
            and all(
                isinstance(e, tuple) and len(e) == 2 and isinstance(e[0], str) and callable(e[1])
                for e in equations
            )
        )

    entries = printed.items() if isinstance(printed, dict) else None
    if entries is None or not all(
        isinstance(k, str) and isinstance(v, tuple) and len(v) == 2 and valid(*v)
        for k, v in entries
    ):
        raise refused(
            "printed",
            "dict like robodyn.symbolic.errata.PRINTED",
            repr(printed)[:60],
            "printed must map each example to (textbook arm, [(equation, form), ...]) like "
            f"errata.PRINTED, with arms {', '.join(PARAMETERS)}; got {printed!r:.60}",
        )


def compared() -> list[str]:
    """The printed equations :func:`errata` compares, e.g. ``"Example 2.2-1, eq. (9)"``."""
    kinds = {"2.2-3": "Exercise"}
    return [
        f"{kinds.get(example, 'Example')} {example}, eq. {equation}"
        for example, (_, equations) in PRINTED.items()
        for equation, _ in equations
    ]


def _entries(form: tuple[Any, ...], d: Any, qdd: list[sp.Symbol]) -> Any:
    """(entry, printed, derived) for every entry a printed form shows."""
    n = d.n
    if form[0] == "matrix":
        _, M, V, G = form
        for i in range(n):
            for j in range(n):
                yield f"M{i + 1}{j + 1}", M[i, j], d.M[i, j]
            yield f"V{i + 1}", V[i], d.V[i]
            yield f"G{i + 1}", G[i], d.G[i]
        return
    _, row, lhs = form
    i = row - 1
    lhs = sp.expand(lhs)
    rest = lhs.subs({a: 0 for a in qdd})
    gravity = rest.subs({v: 0 for v in d.qd})
    for j in range(n):
        yield f"M{row}{j + 1}", sp.diff(lhs, qdd[j]), d.M[i, j]
    yield f"V{row}", sp.expand(rest - gravity), d.V[i]
    yield f"G{row}", gravity, d.G[i]


def markdown() -> str:
    """The README's errata table: one row per erratum, then the equations compared."""
    rows = [
        "| example | equation | entry | printed | derived |",
        "|---|---|---|---|---|",
    ]
    for e in errata():
        rows.append(f"| {e.example} | {e.equation} | {e.entry} | `{e.printed}` | `{e.derived}` |")
    rows += ["", "Compared (every entry each shows): " + "; ".join(compared()) + "."]
    return "\n".join(rows)
