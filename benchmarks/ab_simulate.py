"""A/B timing of single runs: this checkout's rd.simulate against another copy (``--old PATH``:
a folder holding a package ``robodyn_old``, e.g. ``git archive a063e11 robodyn`` renamed),
interleaved in one process: ur5 and the elbow under computed torque (sampled per step and at
every stage) and the elbow on two DC motors with inductance, RK4 at 1 ms.

    python benchmarks/ab_simulate.py --old /tmp/ab
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np


def cases(rd):
    """name -> a run of the package ``rd``."""
    out = {}
    for name in ("ur5", "elbow"):
        arm = rd.load(name)
        q0, q1 = np.zeros(arm.n), np.full(arm.n, 0.5)
        reference = rd.trajectory.quintic(q0, q1, 0.75)
        law = rd.control.ComputedTorque(arm, reference, 100.0, 20.0)
        out[f"{name}, computed torque sampled"] = lambda arm=arm, law=law, q0=q0: rd.simulate(
            arm, q0, q0, 1.0, controller=law, control_dt=1e-3
        )
        out[f"{name}, computed torque every stage"] = lambda arm=arm, law=law, q0=q0: rd.simulate(
            arm, q0, q0, 1.0, controller=law
        )
    motor = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, L=2e-3, Jm=1e-4, Bm=1e-5, gear=50)
    plant = rd.actuated(rd.load("elbow"), [motor, motor])
    volts = rd.control.Voltage(
        plant,
        rd.control.ComputedTorque(
            plant, rd.trajectory.quintic([0, 0], [0.5, 0.5], 0.75), 100.0, 20.0
        ),
    )
    out["elbow on motors, voltage sampled"] = lambda: rd.simulate(
        plant, [0, 0], [0, 0], 1.0, controller=volts, control_dt=1e-3
    )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", required=True, help="folder with the package robodyn_old")
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args()
    sys.path.insert(0, args.old)
    import robodyn_old  # type: ignore[import-not-found]

    import robodyn

    table(
        interleaved(cases(robodyn_old), cases(robodyn), args.rounds, 1000), "run (1000 RK4 steps)"
    )


def interleaved(old: dict, new: dict, rounds: int, steps: int) -> dict:
    """key -> {"old": [...], "new": [...]} us per step of each round, old and new in turn."""
    times: dict[str, dict[str, list[float]]] = {key: {"old": [], "new": []} for key in new}
    for _ in range(rounds):
        for key in new:
            for label, run in (("old", old[key]), ("new", new[key])):
                start = time.perf_counter()
                run()
                times[key][label].append((time.perf_counter() - start) / steps * 1e6)
    return times


def table(times: dict, what: str) -> None:
    """Print the medians, their ratio and the ratio of the fastest rounds."""
    print(
        f"| {what} | before [us/step] | after [us/step] | after / before "
        "(medians) | after / before (fastest rounds) |"
    )
    print("|---|---:|---:|---:|---:|")
    for key, pair in times.items():
        before, after = statistics.median(pair["old"]), statistics.median(pair["new"])
        fastest = min(pair["new"]) / min(pair["old"])
        print(f"| {key} | {before:.1f} | {after:.1f} | {after / before:.2f} | {fastest:.2f} |")


if __name__ == "__main__":
    main()
