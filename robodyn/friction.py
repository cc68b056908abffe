"""Joint friction, the F of ``tau = M(q) qdd + V(q, qd) + F(qd) + G(q)``: viscous plus Coulomb.

    F(qd) = damping * qd + coulomb * sign(qd)

from the URDF's ``<dynamics damping=... friction=...>`` (robodyn calls the Coulomb level
``friction``), with ``sign(0) = 0``: a joint at rest feels no friction (stiction is not
modelled). Pinocchio stores these coefficients but its algorithms ignore them, so robodyn adds
F itself in inverse and forward dynamics. This module is the one place the law is written.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def friction_law(damping: Array, coulomb: Array) -> Callable[[Array], Array] | None:
    """``F(qd)``: the friction torques of joint velocities qd, shape (n,) or stacked (N, n),
    [N m] or [N]; None when both coefficients are zero (no friction to add).

    The terms whose coefficients are all zero are left out of the computation (the hot paths
    of inverse and forward dynamics call it on every step), not out of the law.

    Args:
        damping: viscous coefficient per joint, shape (n,), [N m s/rad] or [N s/m].
        coulomb: Coulomb friction per joint, shape (n,), [N m] or [N].
    """
    viscous, dry = bool(damping.any()), bool(coulomb.any())
    if not dry:
        # damping * qd, as the bound product (one call less on the hot path)
        return damping.__mul__ if viscous else None
    sign = np.sign
    if not viscous:
        return lambda qd: coulomb * sign(qd)
    return lambda qd: damping * qd + coulomb * sign(qd)
