"""Robust control for a bounded model error: the saturation-type law with a boundary layer on
the passivity structure (Lewis, Dawson & Abdallah, the robust controllers of chapter 4).

With e = q_d - q, the reference velocity qd_r = qd_d + Lambda e, s = qd - qd_r and
qdd_r = qdd_d + Lambda (qd_d - qd):

    tau = Y(q, qd, qd_r, qdd_r) theta_0 - Kd s - v,   v = rho sat(s / epsilon),

theta_0 the parameters of the arm the controller is built on (the nominal model), Y the
reference regressor (``arm.reference_regressor``), sat the vector saturation
(sat(x) = x for ||x|| <= 1, x / ||x|| beyond) and rho >= ||Y (theta - theta_0)|| the bound on
the model error, theta the true parameters.

What it guarantees. On the true arm, M sdot + C s = -Kd s - v - Y (theta - theta_0). With
V = 1/2 s^T M s and Mdot - 2C skew-symmetric (Table 2.3-1), V' = -s^T Kd s - s^T v
- s^T Y (theta - theta_0), so wherever ||Y (theta - theta_0)|| <= rho:

- outside the layer (||s|| > epsilon): s^T v = rho ||s||, V' <= -Kd_min ||s||^2 < 0;
- inside (||s|| <= epsilon): s^T v = rho ||s||^2 / epsilon, and
  V' <= -||s|| ((Kd_min + rho / epsilon) ||s|| - rho) < 0 for ||s|| > delta,
  delta = epsilon rho / (rho + epsilon Kd_min) <= epsilon.

V decreases outside the ball ||s|| <= delta, so s enters and stays in the set
V <= m2 delta^2 / 2, where ||s|| <= sqrt(m2 / m1) delta (m1 I <= M <= m2 I): the ultimate
bound on ||s||. And s = -(e_dot + Lambda e): with W = 1/2 e^T e, W' <= -Lambda_min ||e||^2
+ ||e|| ||s||, so ||e|| ends within sqrt(m2 / m1) delta / Lambda_min (approached, at the rate
Lambda_min). :meth:`Robust.ultimate_bound` gives both; :meth:`Robust.check` says where a run
left the assumption ||Y (theta - theta_0)|| <= rho.

Inside the layer the switching term is a gain rho / epsilon on s: s moves at rates up to
rho / (epsilon m1) [1/s] (``ultimate_bound()["rate"]``), which a fixed-step integrator must
resolve (RK4: dt rate below 2.78, its stability limit on the real axis); a coarser step
chatters in a numerical limit cycle that the bound does not describe (on the elbow, rho = 256
and epsilon = 0.01 at dt = 1 ms ends with ||s|| near 0.27 instead of below 0.08).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from robodyn.checks import as_float_array, check_arm, check_callable, check_scalar, refused
from robodyn.control.base import Array, checked_memory, checked_protocol
from robodyn.control.sliding import (
    SlidingLaw,
    finite_result,
    inertia_matrix,
    quadratic,
    sliding,
    stacked_states,
)
from robodyn.errors import InputError

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator
    from robodyn.simulation import Trajectory

Bound = Callable[[float, Array, Array], float]


@dataclass(frozen=True)
class BoundCheck:
    """Where a run met the bound's assumption ``||Y (theta - theta_0)|| <= rho``.

    Attributes:
        ok: the assumption held at every sample.
        exceeded: samples where it did not (count); samples: samples checked.
        worst_ratio: the largest ||Y (theta - theta_0)|| / rho seen (> 1: the bound was left).
        first_time: the first time [s] it was exceeded, None if never.
        mismatch: ||Y (theta - theta_0)|| per sample, shape (N,), [N m] or [N].
        rho: rho per sample, shape (N,).
    """

    ok: bool
    exceeded: int
    samples: int
    worst_ratio: float
    first_time: float | None
    mismatch: Array
    rho: Array

    def __str__(self) -> str:
        if self.ok:
            return (
                f"the model error stayed within rho on all {self.samples} samples "
                f"(worst ||Y (theta - theta_0)|| / rho = {self.worst_ratio:.3g})"
            )
        return (
            f"the model error exceeded rho on {self.exceeded} of {self.samples} samples, first "
            f"at t = {self.first_time:g} s (worst ratio {self.worst_ratio:.3g}): the ultimate "
            "bound does not apply to this run"
        )


class Robust(SlidingLaw):
    """The saturation-type robust law with a boundary layer (see the module for the law and its
    ultimate bound): tau = Y(q, qd, qd_r, qdd_r) theta_0 - Kd s - rho sat(s / epsilon).

    Args:
        arm: the nominal model (an rd.Manipulator or a plant's mechanical part); theta_0 its
            ``parameters()``.
        reference: ``reference(t) -> (q_d, qd_d, qdd_d)``, or a set point of shape (n,).
        Lambda: scalar or shape (n,), > 0, [1/s]: qd_r = qd_d + Lambda e.
        Kd: scalar or shape (n,), > 0, [N m s/rad]: the damping on s.
        bound: rho >= ||Y (theta - theta_0)||, [N m]: a number >= 0 or a function
            ``rho(t, q, qd) -> float`` of the state (e.g. from :meth:`bound_from`).
        boundary_layer: epsilon > 0, [rad/s]: the width of the layer around s = 0 where the
            switching term is linear (smaller: a tighter bound, a stiffer law).

    Raises:
        InputError: a gain not > 0, a bound neither a number >= 0 nor a callable, a
            boundary_layer not > 0, or a reference of the wrong size.
    """

    def __init__(
        self,
        arm: Manipulator,
        reference: Any,
        Lambda: ArrayLike,
        Kd: ArrayLike,
        bound: float | Bound,
        *,
        boundary_layer: float = 0.01,
    ) -> None:
        super().__init__(arm, reference, Lambda, Kd, positive=True)
        self.rho: float | None = None
        self.rho_function: Bound | None = None
        if callable(bound):
            self.rho_function = check_callable(bound, "bound", "rho(t, q, qd) -> float", 3)
        else:
            self.rho = check_scalar(bound, "bound", minimum=0.0, what="bound rho [N m]")
        self.epsilon = check_scalar(
            boundary_layer, "boundary_layer", minimum=0.0, strict=True, what="layer width"
        )
        self.theta_0 = arm.parameters()

    # --- the law -------------------------------------------------------------------------

    def references(self, t: float, q: Array, qd: Array) -> tuple[Array, Array, Array]:
        """(qd_r, qdd_r, s) at time t [s] for one state q, qd (shape (n,)): each shape (n,).

        Raises:
            InputError: t, q or qd not finite, or q, qd of another shape.
        """
        checked_protocol(self, t, q, qd)
        _, _, _, qd_r, qdd_r, s = sliding(self, t, q, qd)
        return qd_r, qdd_r, s

    def _bound_at(self, t: float, q: Array, qd: Array) -> float:
        """rho at (t, q, qd): the given number, or the bound function's value (>= 0).

        Raises:
            InputError: the bound function gave no finite number >= 0.
        """
        function = self.rho_function
        if function is None:
            return float(self.rho or 0.0)
        value = function(t, q, qd)
        try:
            return check_scalar(value, "bound(t, q, qd)", minimum=0.0, what="bound rho [N m]")
        except InputError as err:
            raise refused(
                "bound",
                "finite number >= 0",
                repr(value)[:40],
                f"the bound function gave {value!r:.40} at t = {t:g}; expected a finite "
                "number >= 0 (rho [N m])",
            ) from err

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        """tau, shape (n,) (or (B, n) for stacked states, row by row)."""
        q, qd = stacked_states(self, q, qd)
        if q.ndim == 2:
            return np.array([self(t, qi, qdi) for qi, qdi in zip(q, qd)])
        qd_r, qdd_r, s = self.references(t, q, qd)
        Y = self.arm.reference_regressor(q, qd, qd_r, qdd_r)
        rho = self._bound_at(t, q, qd)
        size = float(np.linalg.norm(s))
        v = rho * s / max(size, self.epsilon)  # rho sat(s / epsilon)
        return finite_result(self, t, Y @ self.theta_0 - self.Kd * s - v, "torque")

    def lyapunov(
        self, t: float, q: Array, qd: Array, z: Array, parameters: ArrayLike | None = None
    ) -> Any:
        """V = 1/2 s^T M(q) s [J], M of the true parameters (shape (p,), the arm's
        ``parameters()`` layout) or, with None, of the nominal model: a float, or shape (B,)
        for stacked states (B, n). z: None or the (empty) state, shape (0,) or (B, 0).

        Raises:
            InputError: bad t, states or z, or parameters of another shape or not finite.
        """
        check_scalar(t, "t", what="time", maximum=1e9)
        q, qd, _, _, _, s = sliding(self, t, q, qd)
        if z is not None:
            checked_memory(self, z, q)
        theta = None if parameters is None else self._parameters(parameters)
        V = finite_result(self, t, quadratic(s, inertia_matrix(self.arm, q, theta)), "Lyapunov")
        return float(V) if V.ndim == 0 else V

    # --- the guarantee -------------------------------------------------------------------

    def ultimate_bound(
        self, plant: Manipulator | None = None, *, rho: float | None = None, samples: int = 200
    ) -> dict[str, float]:
        """The ultimate bounds of the module: ``{"s": sqrt(m2 / m1) delta, "e": that over
        Lambda_min, "delta": delta, "m1": m1, "m2": m2, "rho": rho, "rate": rho / (epsilon
        m1)}`` (rate [1/s]: the fastest the layer moves s, for the integrator step),
        delta = epsilon rho / (rho + epsilon Kd_min), m1 and m2 from
        ``rd.check_properties(plant)`` (the true arm; None: the nominal model), sampled
        extremes of M's eigenvalues. They hold while ||Y (theta - theta_0)|| <= rho (see
        :meth:`check`).

        Args:
            plant: the arm the controller runs on (its M bounds), or None.
            rho: the bound to use when the controller's bound is a function (its largest value
                along the runs considered); with a number bound, None.
            samples: states sampled for m1, m2.

        Raises:
            InputError: rho missing for a function bound (or given for a number bound).
        """
        from robodyn.properties import check_properties

        if self.rho is not None:
            if rho is not None:
                raise refused(
                    "rho",
                    "None",
                    repr(rho)[:20],
                    f"rho = {rho!r:.20} given, but this controller's bound is the number "
                    f"{self.rho:g}; pass rho only for a function bound",
                )
            rho = self.rho
        elif rho is None:
            raise refused(
                "rho",
                "number >= 0",
                "None",
                "the controller's bound is a function of the state: pass rho=, its largest "
                "value along the runs the ultimate bound is for",
            )
        rho = check_scalar(rho, "rho", minimum=0.0, what="bound rho [N m]")
        target = self.arm if plant is None else plant
        check_arm(target, "Robust.ultimate_bound", plants=True)
        inertia = check_properties(target, samples=samples)["inertia"].figures
        m1, m2 = inertia["m1"], inertia["m2"]
        epsilon, kd = self.epsilon, float(self.Kd.min())
        delta = epsilon * rho / (rho + epsilon * kd) if rho > 0 else 0.0
        s = float(np.sqrt(m2 / m1) * delta)
        return {
            "s": s,
            "e": s / float(self.Lambda.min()),
            "delta": delta,
            "m1": m1,
            "m2": m2,
            "rho": rho,
            "rate": rho / (epsilon * m1),
        }

    def check(self, trajectory: Trajectory, plant: Manipulator) -> BoundCheck:
        """Whether a run (``rd.simulate`` of this controller on ``plant``) met the bound's
        assumption: ||Y(q, qd, qd_r, qdd_r) (theta - theta_0)|| <= rho at each sample, theta
        = ``plant.parameters()``.

        Raises:
            InputError: a plant whose parameters do not match the model's layout, or a
                trajectory of another arm's width.
        """
        check_arm(plant, "Robust.check", plants=True)
        theta = self._parameters(plant.parameters(), "the plant's parameters")
        t, q, qd = (np.asarray(getattr(trajectory, k, None)) for k in ("t", "q", "qd"))
        n = self.arm.n
        if q.ndim != 2 or q.shape[1:] != (n,) or qd.shape != q.shape or t.shape != q.shape[:1]:
            raise refused(
                "trajectory",
                f"Trajectory of {n} joints",
                f"q of shape {q.shape}",
                f"trajectory must be an rd.Trajectory of {n} joints (t (N,), q and qd (N, "
                f"{n})), got {type(trajectory).__name__} with q of shape {q.shape}",
            )
        delta = theta - self.theta_0
        mismatch, rho = np.empty(len(t)), np.empty(len(t))
        for k, (tk, qk, qdk) in enumerate(zip(t, q, qd)):
            qd_r, qdd_r, _ = self.references(float(tk), qk, qdk)
            Y = self.arm.reference_regressor(qk, qdk, qd_r, qdd_r)
            mismatch[k] = np.linalg.norm(Y @ delta)
            rho[k] = self._bound_at(float(tk), qk, qdk)
        over = mismatch > rho
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(mismatch > 0, mismatch / rho, 0.0)
        return BoundCheck(
            ok=not over.any(),
            exceeded=int(over.sum()),
            samples=len(t),
            worst_ratio=float(ratio.max(initial=0.0)),
            first_time=float(t[over][0]) if over.any() else None,
            mismatch=mismatch,
            rho=rho,
        )

    @staticmethod
    def bound_from(
        nominal: Manipulator,
        true: Manipulator,
        *,
        speed: float,
        acceleration: float,
        samples: int = 200,
    ) -> float:
        """A constant rho >= ||Y(q, qd, qd_r, qdd_r) (theta - theta_0)|| from
        ``rd.check_properties`` of the nominal and the true arm.

        Y (theta - theta_0) = (M_t - M_0) qdd_r + (C_t - C_0) qd_r + (G_t - G_0) + (F_t - F_0),
        each term bounded by the reports' figures (m2, v_b, g_b of each arm):

        - ||M_t - M_0|| <= max(m2_t, m2_0) (both positive definite: -M_0 < M_t - M_0 < M_t);
        - ||C(q, qd) qd_r|| <= v_b (||qd||^2 + ||qd_r||^2) / 2 (polarizing V = C(q, qd) qd);
        - ||G_t - G_0|| <= g_b,t + g_b,0; ||F_t - F_0|| <= ||d_t - d_0|| speed + ||f_t - f_0||
          (viscous d and Coulomb f friction).

        Assumes, along the runs the bound is for: ||qd|| <= speed and ||qd_r|| <= speed,
        ||qdd_r|| <= acceleration; and that the figures, extremes over sampled states (q in the
        joint limits, |qd_i| <= 2 for v_b), bound M, V and G everywhere the run goes. It is
        conservative (the triangle inequality on each term); :meth:`check` measures the real
        ||Y (theta - theta_0)|| of a run.

        Args:
            nominal: the model the controller is built on; true: the arm it runs on.
            speed: [rad/s], >= 0; acceleration: [rad/s^2], >= 0.
            samples: states sampled by each ``check_properties``.

        Raises:
            InputError: arms of different joints, or speed or acceleration not >= 0.
        """
        from robodyn.properties import check_properties

        check_arm(nominal, "Robust.bound_from", plants=True)
        check_arm(true, "Robust.bound_from", plants=True)
        if nominal.n != true.n:
            raise refused(
                "true",
                f"{nominal.n} joints",
                f"{true.n} joints",
                f"nominal has {nominal.n} joints and true has {true.n}; expected the same arm "
                "with other parameters",
            )
        speed = check_scalar(speed, "speed", minimum=0.0, what="speed [rad/s]")
        acceleration = check_scalar(
            acceleration, "acceleration", minimum=0.0, what="acceleration [rad/s^2]"
        )
        figures = [check_properties(arm, samples=samples) for arm in (nominal, true)]
        m2 = max(report["inertia"].figures["m2"] for report in figures)
        v_b = sum(report["v_bound"].figures["v_b"] for report in figures)
        g_b = sum(report["gravity"].figures["g_b"] for report in figures)
        damping = float(np.linalg.norm(true.damping - nominal.damping))
        friction = float(np.linalg.norm(true.friction - nominal.friction))
        return float(m2 * acceleration + v_b * speed**2 + g_b + damping * speed + friction)

    def _parameters(self, parameters: ArrayLike | None, name: str = "parameters") -> Array:
        if parameters is None:
            return self.theta_0
        shape = self.theta_0.shape
        value = as_float_array(parameters, "parameters")
        if value.shape != shape or not np.isfinite(value).all():
            raise refused(
                "parameters",
                f"finite, shape {shape}",
                f"shape {value.shape}",
                f"{name} must be finite numbers of shape {shape} (the layout of "
                f"{self.arm.name}'s parameters()), got {type(parameters).__name__} of shape "
                f"{value.shape}",
            )
        return value
