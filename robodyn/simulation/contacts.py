"""Joints on their stops as contacts: the impulses of an impact and the reactions of resting
joints, each the solution of one linear complementarity problem (LCP).

A contact is a joint j on a stop, with sign s_j = +1 at a lower stop and -1 at an upper one
(s_j qd_j > 0 moves away from it): the rows J = s_j e_j^T. With D = J M^-1 J^T (m x m, m <= n,
symmetric positive definite), the stops' pushes mu >= 0 (on joint j the torque or impulse
s_j mu_j) are the unique solution of

    w = D mu + b >= 0,  mu >= 0,  mu . w = 0

(each stop pushes or the joint leaves it, never both, never a pull):

- an impact (:func:`impulse`): b_i = (1 + e_i) v_i with v = J qd- <= 0 (approaching, or 0 for
  a joint resting); qd+ = qd- + M^-1 J^T mu. A contact that pushes leaves at -e_i v_i; one that
  does not push keeps w_i = J qd+ >= 0 (a resting joint pulled off by the others' impulse
  leaves its stop with the momentum it had). The kinetic energy changes by
  sum_i mu_i v_i (1 - e_i) / 2 <= 0: it never rises for e_i <= 1.
- resting joints (:func:`resting`): b = J a0 with a0 the free accelerations; qdd = a0 +
  M^-1 J^T mu. A joint whose free acceleration (with the others' reactions) leaves its stop
  gets no reaction and accelerates away.

:func:`solve_lcp` solves it exactly by Murty's least-index principal pivoting (finite for
positive definite D; the common cases of one contact, or all contacts pushing, take one solve).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
#: Relative tolerance of the complementarity (against the largest |b|).
_ROUNDOFF = 1e-12


def solve_lcp(D: Array, b: Array) -> Array:
    """mu, shape (m,), with mu >= 0, w = D mu + b >= 0 and mu . w = 0 (to round-off) for D
    (m, m) symmetric positive definite and b (m,)."""
    m = len(b)
    if m == 1:
        return np.array([max(0.0, -float(b[0]) / float(D[0, 0]))])
    tol = _ROUNDOFF * float(np.max(np.abs(b)))
    scale = np.diag(D)
    active = b < 0.0  # the guess: the contacts pressed into their stops push
    mu = np.zeros(m)
    for _ in range(2 ** min(m, 16) + m):  # Murty: finite for a P-matrix, few pivots in practice
        mu = np.zeros(m)
        if active.any():
            mu[active] = np.linalg.solve(D[np.ix_(active, active)], -b[active])
        w = D @ mu + b
        wrong = np.flatnonzero((active & (mu * scale < -tol)) | (~active & (w < -tol)))
        if not wrong.size:
            break
        i = int(wrong[0])  # the least index: flip it in or out of the pushing set
        active[i] = not active[i]
    return np.maximum(mu, 0.0)


def resting(Minv: Array, a0: Array, side: Array) -> tuple[Array, Array]:
    """(qdd, reactions), shapes (n,), of one state: the accelerations with the joints of
    ``side`` (-1 at the lower stop, +1 at the upper, 0 free) held where their stops push, and
    the stops' reactions [N m or N] (0 for a joint not held; > 0 at a lower stop, < 0 at an
    upper). Minv: M^-1 (n, n); a0: the free accelerations (n,)."""
    active = np.flatnonzero(side)
    reaction = np.zeros(len(a0))
    if len(active) == 1:  # one joint at a stop (the common case): scalars
        j = int(active[0])
        push = -a0[j] / Minv[j, j]
        if side[j] * push > 0.0:  # it would have to pull: the joint leaves
            return a0, reaction
        reaction[j] = push
        qdd = a0 + Minv[:, j] * push
        qdd[j] = 0.0
        return qdd, reaction
    if not active.size:
        return a0, reaction
    s = -side[active].astype(np.float64)  # +1 at a lower stop: away is qdd > 0
    D = Minv[np.ix_(active, active)] * np.outer(s, s)
    mu = solve_lcp(D, s * a0[active])
    torque = s * mu
    qdd = a0 + Minv[:, active] @ torque
    qdd[active[mu > 0.0]] = 0.0  # held (exactly, not to round-off)
    reaction[active] = torque
    return qdd, reaction


def impulse(
    Minv: Array, qd: Array, joints: NDArray[np.intp], away: Array, restitution: Array
) -> tuple[Array, Array]:
    """(qd+, impulses) of one impact: the velocities (n,) after the stops' impulses on the
    contacts ``joints`` (m,) with signs ``away`` (m,: +1 at a lower stop, -1 at an upper) and
    restitutions (m,) in [0, 1], and the impulses on those joints [N m s or N s] (m,: signed
    as torques, > 0 at a lower stop). A contact's velocity into its stop counts up to 0
    (a joint leaving is no contact). Minv: M^-1 (n, n); qd: the velocities before (n,)."""
    if not len(joints):
        return qd, np.zeros(0)
    v = away * qd[joints]
    b = (1.0 + restitution) * np.minimum(v, 0.0)
    D = Minv[np.ix_(joints, joints)] * np.outer(away, away)
    pushes = away * solve_lcp(D, b)
    return qd + Minv[:, joints] @ pushes, pushes
