"""The one recorder: an integrator's samples of one run or a batch become a
:class:`~robodyn.simulation.results.Trajectory` or a
:class:`~robodyn.simulation.results.BatchTrajectory`, with the applied torques, the energies
and the stops' resting reactions (:class:`Samples`, rows first)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robodyn.simulation.results import BatchTrajectory, Trajectory

Array = NDArray[np.float64]


@dataclass
class Samples:
    """An integrator's samples, rows first: t (N,), X (B, N, state_size), U (B, N, inputs),
    XD (B, N, state_size); a single run has B = 1."""

    t: Array
    X: Array
    U: Array
    XD: Array

    @classmethod
    def of(cls, t: Array, X: Array, U: Array, XD: Array, batch: bool) -> Samples:
        """From the integrator's arrays: (N, ...) for one run, (N, B, ...) for a batch."""
        if not batch:
            return cls(t, X[None], U[None], XD[None])
        return cls(t, *(np.transpose(A, (1, 0, 2)) for A in (X, U, XD)))


def record(
    system: Any,
    drive: Any,
    loop: Any,
    samples: Samples,
    limited: Any = None,
    stops: Any = None,
    failed: dict[int, tuple[float, str]] | None = None,
    measured: Array | None = None,
    row_limited: Callable[[int], Any] | None = None,
) -> Trajectory | BatchTrajectory:
    """The record of a run (``failed`` None: a Trajectory) or of a batch (``failed``: the
    runs that stopped, a BatchTrajectory).

    Args:
        system: the model's system (:class:`~robodyn.simulation.system.DrivenSystem`).
        drive: its drive; loop: the :class:`~robodyn.simulation.closed_loop.Loop` run.
        samples: the integrator's samples.
        limited: the :class:`Limited` system applying limits, or None; stops: its stops.
        measured: what a sensor gave the controller, (B, N, n) (None: no sensor).
        row_limited: b -> the limited system of batch row b alone (its reactions).
    """
    t, X, U, XD = samples.t, samples.X, samples.U, samples.XD
    n, S, m = system.n, system.state_size, loop.m
    Q, QD = X[:, :, :n].copy(), X[:, :, n : 2 * n].copy()
    Z = X[:, :, 2 * n : S].copy()
    command = np.ascontiguousarray(U[:, :, :m])
    inputs = command if limited is None else limited.applied(command)
    tau = inputs
    drives = system.drives  # each row's model (one for all where the rows share it)
    if drive.actuated:  # the integrator's samples (a failed run may hold NaN): unchecked
        tau = np.array([d.joint_torques(qd, z, u) for d, qd, z, u in zip(drives, QD, Z, inputs)])
    qdd = XD[:, :, n : 2 * n]
    qdd = np.nan_to_num(qdd) if failed else qdd.copy()
    energy = np.array(
        [
            (system if d is drive else system.row(b)).energy(run[:, :S])
            for b, (d, run) in enumerate(zip(drives, X))
        ]
    )
    fields: dict[str, Any] = {
        "u": inputs,
        "actuator_state": Z,
        "actuator_state_names": list(drive.state_names),
        "controller_state": X[:, :, S:].copy(),
        "controller_state_names": list(loop.state_names),
    }
    if limited is not None:
        fields["tau_command"] = tau if drive.actuated else command
        fields["limit_torque"] = np.zeros_like(tau)
        if stops is not None:
            one = row_limited or (lambda b: limited)
            fields["limit_torque"] = _reactions(one, stops, samples, S, m, failed)
    if measured is not None:
        fields["q_measured"] = measured
    names = list(drive.mechanics.joint_names)
    if failed is None:
        return Trajectory(
            t,
            Q[0],
            QD[0],
            qdd[0],
            tau[0],
            energy[0],
            drive.name,
            names,
            **{k: v[0] if isinstance(v, np.ndarray) else v for k, v in fields.items()},
        )
    return BatchTrajectory(
        t, Q, QD, qdd, tau, energy, dict(sorted(failed.items())), drive.name, names, **fields
    )


def _reactions(
    row_limited: Callable[[int], Any],
    stops: Any,
    samples: Samples,
    S: int,
    m: int,
    failed: dict[int, tuple[float, str]] | None,
) -> Array:
    """The stops' reactions (B, N, n) at the samples where a run rests on a stop (a batch
    row's as its single run records it: its own disturbance row); zero for a failed run from
    its failure on (its held state is no motion)."""
    t, X, U = samples.t, samples.X, samples.U
    sides = stops.sides(len(t))
    sides = sides[None] if sides.ndim == 2 else sides  # (B, N, n)
    B, N, n = sides.shape
    out = np.zeros((B, N, n))
    for b in map(int, np.flatnonzero(sides.any(axis=(1, 2)))):
        failure = (failed or {}).get(b)
        end = N if failure is None else int(np.searchsorted(t, [failure[0]], "right")[0])
        resting = np.flatnonzero(sides[b, :end].any(axis=1))
        if not resting.size:
            continue
        one = row_limited(b)
        for k in resting:
            out[b, k] = one.reaction(t[k], X[b, k, :S], U[b, k, :m], sides[b, k])
    return out
