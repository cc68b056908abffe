"""A/B timing of batches: this checkout's rd.simulate_batch against another copy (``--old
PATH``: a folder holding a package ``robodyn_old``, as for ab_simulate.py), interleaved in one
process: ur5 and the elbow under computed torque (stacked rows, per-run gains), PID, the elbow
on DC motors, B = 1, 16 and 256, RK4 at 1 ms.

    python benchmarks/ab_batch.py --old /tmp/ab
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from ab_simulate import interleaved, table


def cases(rd, B: int):
    """name -> a batch of B runs of the package ``rd`` (0.2 s, 200 RK4 steps each)."""
    out = {}
    rng = np.random.default_rng(0)
    for name in ("ur5", "elbow"):
        arm = rd.load(name)
        Q0 = rng.uniform(-0.3, 0.3, (B, arm.n))
        QD0 = np.zeros((B, arm.n))
        reference = rd.trajectory.quintic(np.zeros(arm.n), np.full(arm.n, 0.5), 0.2)
        law = rd.control.ComputedTorque(arm, reference, 100.0, 20.0)
        out[f"{name}, computed torque, B = {B}"] = lambda arm=arm, law=law, Q0=Q0, QD0=QD0: (
            rd.simulate_batch(arm, Q0, QD0, 0.2, controller=law)
        )
        pid = rd.control.PID(arm, reference, 100.0, 10.0, 20.0)
        out[f"{name}, PID, B = {B}"] = lambda arm=arm, pid=pid, Q0=Q0, QD0=QD0: rd.simulate_batch(
            arm, Q0, QD0, 0.2, controller=pid
        )
    motor = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, L=2e-3, Jm=1e-4, Bm=1e-5, gear=50)
    plant = rd.actuated(rd.load("elbow"), [motor, motor])
    Q0 = rng.uniform(-0.3, 0.3, (B, 2))
    out[f"elbow on motors, no input, B = {B}"] = lambda: rd.simulate_batch(
        plant, Q0, np.zeros((B, 2)), 0.2
    )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", required=True, help="folder with the package robodyn_old")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 16, 256])
    args = parser.parse_args()
    sys.path.insert(0, args.old)
    import robodyn_old  # type: ignore[import-not-found]

    import robodyn

    old, new = {}, {}
    for B in args.sizes:
        old.update(cases(robodyn_old, B))
        new.update(cases(robodyn, B))
    table(interleaved(old, new, args.rounds, 200), "batch (200 RK4 steps)")


if __name__ == "__main__":
    main()
