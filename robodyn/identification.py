"""Linearity in the parameters: the regressor W(q, qd, qdd), the parameters phi, identification.

    tau = M(q) qdd + V(q, qd) + F(qd) + G(q) = W(q, qd, qdd) phi

phi stacks, for each joint in ``arm.joint_names`` order, the 10 inertial parameters of the body it
moves (the child link with everything welded to it), expressed in that joint's frame,

    [m, m cx, m cy, m cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]   ([kg], [kg m], [kg m^2]; inertia about
                                                           the joint frame's origin)

followed by three parameters per joint: viscous friction (``damping``), Coulomb friction
(``friction``) and ``armature`` (the reflected rotor inertia Pinocchio adds to M's diagonal).
So p = 13 n. Many of these never act alone; :func:`identify` finds the identifiable (base)
combinations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from robodyn.checks import as_float_array, check_arm, check_scalar, require_joints
from robodyn.errors import InputError, RobodynError

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator

INERTIAL_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
JOINT_PARAMETER_NAMES = ("damping", "friction", "armature")
#: Relative size of a pivot below which a regressor column counts as dependent.
RANK_RTOL = 1e-8


def parameter_names(arm: Manipulator) -> list[str]:
    """Names of the entries of ``parameters(arm)``, e.g. ``"link1.m"``, ``"theta1.damping"``."""
    names = [f"{body}.{p}" for body in arm.body_names for p in INERTIAL_NAMES]
    return names + [f"{joint}.{p}" for joint in arm.joint_names for p in JOINT_PARAMETER_NAMES]


def parameters(arm: Manipulator) -> NDArray[np.float64]:
    """phi, shape (13 n,): the arm's inertial, friction and armature parameters (see module)."""
    model = arm.model
    inertial = [model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)]
    joint = np.column_stack([arm.damping, arm.friction, np.asarray(model.armature, dtype=float)])
    return np.concatenate([*inertial, joint.ravel()]).astype(float)


def regressor(
    arm: Manipulator, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, data: pin.Data | None = None
) -> NDArray[np.float64]:
    """W(q, qd, qdd), shape (n, 13 n), with ``W @ parameters(arm) == inverse_dynamics``,
    computed in ``data`` (default: the arm's own Data).

    Args:
        q: joint positions, shape (n,), [rad] or [m].
        qd: joint velocities, shape (n,), [rad/s] or [m/s].
        qdd: joint accelerations, shape (n,), [rad/s^2] or [m/s^2].
    """
    require_joints(arm, "regressor")
    config = arm.joints.config(q, "q")
    qd = arm.joints.vector(qd, "qd")
    qdd = arm.joints.vector(qdd, "qdd")
    n = arm.n
    # eigenpy hands a (1, 10) matrix back as shape (10,)
    data = arm.data if data is None else data
    inertial = pin.computeJointTorqueRegressor(arm.model, data, config, qd, qdd).reshape(n, -1)
    joint = np.zeros((n, n, len(JOINT_PARAMETER_NAMES)))
    rows = np.arange(n)
    joint[rows, rows, 0] = qd
    joint[rows, rows, 1] = np.sign(qd)
    joint[rows, rows, 2] = qdd
    return np.hstack([inertial, joint.reshape(n, -1)])


def reference_regressor(
    arm: Manipulator,
    q: ArrayLike,
    qd: ArrayLike,
    qd_r: ArrayLike,
    qdd_r: ArrayLike,
    data: pin.Data | None = None,
) -> NDArray[np.float64]:
    """Y(q, qd, qd_r, qdd_r), shape (n, 13 n), the Slotine-Li regressor:
    ``Y @ parameters(arm) == M(q) qdd_r + C(q, qd) qd_r + G(q) + F(qd)``, C the Christoffel
    Coriolis matrix (``arm.C``); ``Y == regressor(q, qd, qdd_r)`` when qd_r = qd. Computed in
    ``data`` (default: the arm's own Data).

    Three of Pinocchio's torque regressors: C(q, a) b is symmetric in a and b for the
    Christoffel C, so polarizing the quadratic velocity term c(v) = C(q, v) v gives
    C(q, qd) e = (c(qd + e) - c(qd - e)) / 4 with e = qd_r - qd (gravity cancels in the
    difference). The friction columns are taken at qd, the armature's at qdd_r.

    Args:
        q: joint positions, shape (n,), [rad] or [m].
        qd: joint velocities, shape (n,), [rad/s] or [m/s].
        qd_r, qdd_r: reference velocity and acceleration, shape (n,) each.
    """
    require_joints(arm, "reference_regressor")
    config = arm.joints.config(q, "q")
    qd, qd_r, qdd_r = (
        arm.joints.vector(v, name) for v, name in ((qd, "qd"), (qd_r, "qd_r"), (qdd_r, "qdd_r"))
    )
    n, model, data = arm.n, arm.model, arm.data if data is None else data
    torque_regressor = pin.computeJointTorqueRegressor
    e, zero = qd_r - qd, np.zeros(n)
    inertial = torque_regressor(model, data, config, qd, qdd_r).reshape(n, -1)
    plus = torque_regressor(model, data, config, qd + e, zero).reshape(n, -1)
    minus = torque_regressor(model, data, config, qd - e, zero).reshape(n, -1)
    inertial = inertial + 0.25 * (plus - minus)
    joint = np.zeros((n, n, len(JOINT_PARAMETER_NAMES)))
    rows = np.arange(n)
    joint[rows, rows, 0] = qd
    joint[rows, rows, 1] = np.sign(qd)
    joint[rows, rows, 2] = qdd_r
    return np.hstack([inertial, joint.reshape(n, -1)])


@dataclass(frozen=True)
class Identification:
    """The result of :func:`identify`.

    Attributes:
        parameters: phi, shape (p,): the minimum-norm parameters reproducing the identified
            torques; ``arm.regressor(q, qd, qdd) @ parameters`` predicts tau.
        base_parameters: the identified base parameters, shape (r,).
        base_matrix: E, shape (r, p): base_parameters = E @ phi for every phi that fits.
        base_names: each base parameter as a readable combination of ``parameter_names``.
        residual_rms: RMS of the torque residual over the samples, [N m] or [N].
        condition_number: of the (column-scaled) base regressor over the samples.
        samples: the number of samples used.
    """

    parameters: NDArray[np.float64]
    base_parameters: NDArray[np.float64]
    base_matrix: NDArray[np.float64]
    base_names: list[str]
    residual_rms: float
    condition_number: float
    samples: int

    @property
    def rank(self) -> int:
        """Number of identifiable (base) parameter combinations."""
        return len(self.base_parameters)


def identify(
    arm: Manipulator,
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    tau: ArrayLike,
    max_condition: float = 1e8,
) -> Identification:
    """Least-squares identification of the arm's parameters from measured samples.

    Args:
        arm: the arm whose structure (kinematics, joint types) is known.
        q, qd, qdd: joint positions, velocities, accelerations, shape (N, n): one row a sample.
        tau: measured joint torques, shape (N, n), [N m] or [N].
        max_condition: refuse samples whose base regressor is worse conditioned than this.

    Raises:
        InputError: arrays not of shape (N, n) alike, or holding NaN or infinity; a
            max_condition that is not a number >= 1.
        RobodynError: fewer equations than identifiable parameters, or samples not exciting
            enough (condition number above ``max_condition``).
    """
    check_arm(arm, "identify")
    require_joints(arm, "identify")
    max_condition = check_scalar(max_condition, "max_condition", minimum=1.0, maximum=1e300)
    arrays = _samples(arm, {"q": q, "qd": qd, "qdd": qdd, "tau": tau})
    count = arrays["q"].shape[0]
    independent, E = base_structure(arm)
    names = parameter_names(arm)
    r = len(independent)
    if count * arm.n < r:
        raise RobodynError(
            f"identification of {arm.name} needs at least {math.ceil(r / arm.n)} samples "
            f"({r} identifiable parameter combinations, {arm.n} equations per sample), got {count}"
        )
    Y = np.vstack(
        [regressor(arm, arrays["q"][k], arrays["qd"][k], arrays["qdd"][k]) for k in range(count)]
    )
    y = arrays["tau"].reshape(-1)
    Y_base = Y[:, independent]
    scale = np.linalg.norm(Y_base, axis=0)
    scale[scale == 0.0] = 1.0
    singular = np.linalg.svd(Y_base / scale, compute_uv=False)
    condition = float(singular[0] / singular[-1]) if singular[-1] > 0 else math.inf
    if not condition <= max_condition:
        raise RobodynError(
            f"the samples do not excite {arm.name} enough: the base regressor's condition number "
            f"is {condition:.3g}, above {max_condition:.3g}; use more varied positions, "
            f"velocities and accelerations (every joint moving, both directions)"
        )
    beta = np.linalg.lstsq(Y_base / scale, y, rcond=None)[0] / scale
    residual = y - Y_base @ beta
    return Identification(
        parameters=np.linalg.pinv(E) @ beta,
        base_parameters=beta,
        base_matrix=E,
        base_names=[_combination(E[i], names) for i in range(r)],
        residual_rms=float(np.sqrt(np.mean(residual**2))),
        condition_number=condition,
        samples=count,
    )


def base_structure(arm: Manipulator, seed: int = 0) -> tuple[list[int], NDArray[np.float64]]:
    """The identifiable parameter combinations of ``arm``, from its regressor at random states.

    Returns:
        (independent, E): the indices of r regressor columns that are linearly independent, and
        E, shape (r, p), with W = W[:, independent] @ E for every state, so that E @ phi are the
        base parameters.
    """
    rng = np.random.default_rng(seed)
    lower, upper = arm.position_limits
    lower = np.where(np.isfinite(lower), lower, -np.pi)
    upper = np.where(np.isfinite(upper), upper, np.pi)
    p = len(JOINT_PARAMETER_NAMES) * arm.n + len(INERTIAL_NAMES) * arm.n
    rows = []
    for _ in range(max(20, 3 * p // max(arm.n, 1))):
        q = rng.uniform(lower, upper)
        rows.append(regressor(arm, q, rng.uniform(-2, 2, arm.n), rng.uniform(-5, 5, arm.n)))
    W = np.vstack(rows)
    scale = np.linalg.norm(W, axis=0)
    usable = scale > RANK_RTOL * scale.max(initial=0.0)  # rounding noise is no column
    from scipy.linalg import qr

    _, R, pivots = qr(W[:, usable] / scale[usable], mode="economic", pivoting=True)
    diagonal = np.abs(np.diag(R))
    r = int(np.sum(diagonal > RANK_RTOL * diagonal[0])) if diagonal.size else 0
    columns = np.flatnonzero(usable)[pivots]
    independent = sorted(columns[:r].tolist())
    W_base = W[:, independent]
    E = np.asarray(np.linalg.lstsq(W_base, W, rcond=None)[0], dtype=np.float64)
    E[np.abs(E) < 1e-10] = 0.0
    return independent, E


def _combination(row: NDArray[np.float64], names: list[str]) -> str:
    terms = []
    for coefficient, name in zip(row, names):
        if coefficient == 0.0:
            continue
        if math.isclose(coefficient, 1.0, rel_tol=1e-9):
            terms.append(name)
        else:
            terms.append(f"{coefficient:.6g}*{name}")
    return " + ".join(terms).replace("+ -", "- ")


def _samples(arm: Manipulator, arrays: dict[str, ArrayLike]) -> dict[str, NDArray[np.float64]]:
    out = {}
    for name, raw in arrays.items():
        value = as_float_array(raw, name)
        if value.ndim != 2 or value.shape[1] != arm.n or value.shape[0] == 0:
            raise InputError(
                f"{name} has shape {value.shape}, expected (N, {arm.n}) for {arm.name}: "
                "one row per sample, one column per joint",
                argument=name,
                expected=f"shape (N, {arm.n})",
                got=f"shape {value.shape}",
            )
        if not np.isfinite(value).all():
            raise InputError(
                f"{name} holds NaN or infinity", argument=name, expected="finite", got="non-finite"
            )
        out[name] = value
    shapes = {name: v.shape for name, v in out.items()}
    if len(set(shapes.values())) > 1:
        raise InputError(
            "q, qd, qdd and tau must have the same number of rows (samples), got "
            + ", ".join(f"{k} {v}" for k, v in shapes.items()),
            argument="tau",
            expected=f"shape {out['q'].shape}",
            got=f"shape {out['tau'].shape}",
        )
    return out
