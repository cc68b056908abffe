"""Many runs at once: :func:`simulate_batch` and the :class:`BatchTrajectory` it returns.

B runs of one arm step together in one vectorized RK4 on states of shape (B, 2n), their forward
dynamics in one ``abaInParallel`` per stage. Controllers get (t, Q, QD) of shape (B, n) and
return (B, n): robodyn's PD, PDGravity and ComputedTorque work unchanged (through the stacked
dynamics). A run that diverges (NaN or infinite state, singular M, a bad controller row, a
radius reaching 0) stops alone: its samples from then on repeat its last good state, and
``batch.failed`` says when and why; the other runs go on.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from robodyn import stacked
from robodyn.checks import MAX_INPUT, check_arm, check_path, check_time
from robodyn.errors import InputError, RobodynError
from robodyn.simulation.record import Trajectory, write_npz
from robodyn.simulation.simulate import hold_steps, step_count

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator

Array = NDArray[np.float64]


@dataclass
class BatchTrajectory:
    """B simulated runs sampled at common times ``t``.

    Attributes:
        t: times, shape (N,), [s].
        q, qd, qdd, tau: shape (B, N, n).
        energy: T + P, shape (B, N), [J].
        failed: run index -> (time [s], reason) for the runs that stopped.
        robot, joint_names: as in :class:`Trajectory`.
    """

    t: Array
    q: Array
    qd: Array
    qdd: Array
    tau: Array
    energy: Array
    failed: dict[int, tuple[float, str]] = field(default_factory=dict)
    robot: str = ""
    joint_names: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.q.shape[0])

    def __getitem__(self, b: int) -> Trajectory:
        """Run b as a :class:`Trajectory`."""
        if (
            isinstance(b, bool)
            or not isinstance(b, (int, np.integer))
            or not -len(self) <= b < len(self)
        ):
            raise InputError(
                f"run index must be an integer in [0, {len(self)}), got {b!r:.40}",
                argument="b",
                expected=f"0 <= b < {len(self)}",
                got=repr(b)[:40],
            )
        return Trajectory(
            self.t,
            self.q[b],
            self.qd[b],
            self.qdd[b],
            self.tau[b],
            self.energy[b],
            self.robot,
            list(self.joint_names),
        )

    def save(self, path: str | Path) -> Path:
        """Write the batch to a .npz file; returns the path."""
        failed = np.array([[b, t] for b, (t, _) in self.failed.items()], dtype=float).reshape(-1, 2)
        reasons = np.array([r for _, r in self.failed.values()], dtype=str)
        return write_npz(
            path,
            t=self.t,
            q=self.q,
            qd=self.qd,
            qdd=self.qdd,
            tau=self.tau,
            energy=self.energy,
            failed=failed,
            reasons=reasons,
            robot=np.array(self.robot),
            joint_names=np.array(self.joint_names, dtype=str),
        )

    @classmethod
    def load(cls, path: str | Path) -> BatchTrajectory:
        """Read a batch written by :meth:`save`.

        Raises:
            FileNotFoundError: no file there.
            RobodynError: not a robodyn batch, or inconsistent arrays.
        """
        import zipfile

        path = check_path(path, "path")
        if not path.exists():
            raise FileNotFoundError(f"no batch file at {str(path)!r}")
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {
                    k: np.asarray(data[k])
                    for k in (
                        "t",
                        "q",
                        "qd",
                        "qdd",
                        "tau",
                        "energy",
                        "failed",
                        "reasons",
                        "robot",
                        "joint_names",
                    )
                }
        except (OSError, ValueError, EOFError, KeyError, TypeError, zipfile.BadZipFile) as err:
            raise RobodynError(
                f"cannot read {str(path)!r} as a robodyn batch: {type(err).__name__}: {err}"
            ) from err
        B, N = arrays["q"].shape[:2] if arrays["q"].ndim == 3 else (-1, -1)
        shapes_ok = (
            arrays["t"].shape == (N,)
            and all(arrays[k].shape == arrays["q"].shape for k in ("qd", "qdd", "tau"))
            and arrays["energy"].shape == (B, N)
            and all(np.isfinite(arrays[k]).all() for k in ("t",))
        )
        if B < 0 or not shapes_ok:
            raise RobodynError(f"{str(path)!r} is not a consistent robodyn batch (array shapes)")
        failed = {
            int(b): (float(t), str(r)) for (b, t), r in zip(arrays["failed"], arrays["reasons"])
        }
        q, qd, qdd, tau, energy = (
            arrays[k].astype(float) for k in ("q", "qd", "qdd", "tau", "energy")
        )
        names = [str(x) for x in arrays["joint_names"]]
        t = arrays["t"].astype(float)
        return cls(t, q, qd, qdd, tau, energy, failed, str(arrays["robot"]), names)


def simulate_batch(
    arm: Manipulator,
    Q0: ArrayLike,
    QD0: ArrayLike,
    duration: float,
    dt: float = 1e-3,
    controller: Any = None,
    control_dt: float | None = None,
) -> BatchTrajectory:
    """B runs of ``arm`` from the rows of Q0, QD0 (shape (B, n)) for ``duration`` [s], RK4 with
    step dt [s]; ``controller(t, Q, QD) -> (B, n)`` (None: no torque), evaluated at every stage
    (``control_dt=None``) or sampled and held every control_dt seconds.

    Raises:
        InputError: bad arguments (shapes, times, a controller that is no callable or returns
            the wrong shape at t = 0).
    """
    check_arm(arm, "simulate_batch")
    Q = arm.joints.rows(Q0, "Q0")
    QD = arm.joints.rows(QD0, "QD0", len(Q))
    duration, dt = check_time(duration, "duration"), check_time(dt, "dt")
    steps = step_count(duration, dt)
    dt = duration / steps
    hold = hold_steps(control_dt, dt)
    if controller is not None and not callable(controller):
        raise InputError(
            f"controller must be a callable (t, Q, QD) -> (B, n), got {type(controller).__name__}",
            argument="controller",
            expected="callable",
            got=type(controller).__name__,
        )
    return _Batch(arm, controller, len(Q)).run(Q, QD, steps, dt, hold)


class _Batch:
    """The vectorized RK4 with per-run failure."""

    def __init__(self, arm: Manipulator, controller: Any, B: int) -> None:
        self.arm, self.controller, self.B, self.n = arm, controller, B, arm.n
        self.failed: dict[int, tuple[float, str]] = {}
        self.alive = np.ones(B, dtype=bool)
        self.zero = np.zeros((B, arm.n))
        self.radius = [arm.joint_names.index(j) for j in arm.radius_joints]

    def law(self, t: float, X: Array) -> Array:
        if self.controller is None:
            return self.zero
        n = self.n
        Q, QD = X[:, :n], X[:, n:]
        Q.setflags(write=False)
        QD.setflags(write=False)
        try:
            U = np.asarray(self.controller(t, Q, QD), dtype=np.float64)
        except RobodynError:
            if t == 0.0:
                raise
            U = self._row_by_row(t, Q, QD)  # find the runs it refuses, and stop those alone
        except (TypeError, ValueError) as err:
            if t == 0.0:
                raise InputError(
                    f"controller(0, Q0, QD0) failed on stacked states: {err}",
                    argument="controller",
                    expected="(t, Q, QD) -> (B, n)",
                    got=type(err).__name__,
                ) from err
            raise
        if U.shape != (self.B, n):
            raise InputError(
                f"controller returned shape {U.shape} at t = {t:g} s; expected ({self.B}, {n})",
                argument="controller",
                expected=f"shape ({self.B}, {n})",
                got=f"shape {U.shape}",
            )
        bad = ~np.isfinite(U).all(axis=1) & self.alive
        for b in np.flatnonzero(bad):
            self._fail(int(b), t, "the controller returned NaN or infinity")
        return np.where(self.alive[:, None], U, 0.0)

    def _row_by_row(self, t: float, Q: Array, QD: Array) -> Array:
        U = np.zeros((self.B, self.n))
        for b in np.flatnonzero(self.alive):
            try:
                U[b] = self.controller(t, Q[b], QD[b])
            except RobodynError as err:
                self._fail(int(b), t, f"the controller refused the state: {err}")
        return U

    def derivative(self, X: Array, U: Array) -> Array:
        n, arm = self.n, self.arm
        Q, QD = X[:, :n], X[:, n:]
        QDD = stacked.accelerations(arm, np.ascontiguousarray(Q), np.ascontiguousarray(QD), U)
        return np.hstack([QD, QDD])

    def _fail(self, b: int, t: float, reason: str) -> None:
        if self.alive[b]:
            self.alive[b] = False
            self.failed[b] = (t, reason)

    def run(self, Q: Array, QD: Array, steps: int, h: float, hold: int | None) -> BatchTrajectory:
        n, arm = self.n, self.arm
        X = np.hstack([Q, QD])
        half, h6 = 0.5 * h, h / 6.0
        continuous, period = hold is None, hold or 1
        states, inputs, rates = [X.copy()], [], []
        U = self.law(0.0, X)
        for k in range(steps):
            t = k * h
            if k and (continuous or k % period == 0):
                U = self.law(t, X)
            k1 = self.derivative(X, U)
            rates.append(k1[:, n:])
            inputs.append(U)
            tm = t + half
            X2 = X + half * k1
            k2 = self.derivative(X2, self.law(tm, X2) if continuous else U)
            X3 = X + half * k2
            k3 = self.derivative(X3, self.law(tm, X3) if continuous else U)
            X4 = X + h * k3
            k4 = self.derivative(X4, self.law(t + h, X4) if continuous else U)
            k23 = k2 + k3
            after = X + h6 * (k1 + k23 + k23 + k4)
            bad = ~(np.abs(after) <= MAX_INPUT).all(axis=1) & self.alive
            for b in np.flatnonzero(bad):
                singular = not np.isfinite(k1[b]).all()
                self._fail(int(b), t, "M(q) is singular" if singular else "the state diverged")
            for i in self.radius:  # a radius at or below 0: the model ends there
                for b in np.flatnonzero(~(after[:, i] > 0.0) & self.alive):
                    self._fail(
                        int(b), t, f"{arm.joint_names[i]} reached 0 (a radius must stay > 0)"
                    )
            X = np.where(self.alive[:, None], after, X)  # a stopped run keeps its last state
            states.append(X.copy())
        t_end = steps * h
        U = self.law(t_end, X) if continuous or steps % period == 0 else U
        inputs.append(U)
        rates.append(self.derivative(X, U)[:, n:])
        S = np.stack(states, axis=1)  # (B, N, 2n)
        QDD = np.nan_to_num(np.stack(rates, axis=1))
        TAU = np.stack(inputs, axis=1)
        energy = _energies(arm, S)
        return BatchTrajectory(
            np.arange(steps + 1, dtype=np.float64) * h,
            S[:, :, :n].copy(),
            S[:, :, n:].copy(),
            QDD,
            TAU,
            energy,
            dict(sorted(self.failed.items())),
            arm.name,
            list(arm.joint_names),
        )


def _energies(arm: Manipulator, S: Array) -> Array:
    """T + P of every sample of every run, (B, N), one Pinocchio pass each."""
    n, model, data = arm.n, arm.model, arm.create_data()
    energy, to_config = pin.computeMechanicalEnergy, arm.joints.to_config
    return np.array([[energy(model, data, to_config(s[:n]), s[n:]) for s in run] for run in S])
