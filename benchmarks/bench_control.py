"""The control schemes' building blocks: the Slotine-Li reference regressor Y(q, qd, qd_r, qdd_r)
against the regressor W(q, qd, qdd) it is built from, on the same states (issue 17's target:
at most 5 regressor calls' worth per call); the cost of a simulated step under each control
scheme against computed torque (elbow and ur5, RK4 at 1 ms, control at every stage); and a PID
on ur5 (2 s at 1 ms) continuous and sampled against the same run without a controller.

Run: python benchmarks/bench_control.py [--number N] [--pid]  (--pid: the PID table only)
"""

import argparse
import statistics
import time
import timeit
import warnings

import numpy as np

import robodyn as rd
from robodyn.bench import environment

warnings.simplefilter("ignore", rd.RobodynWarning)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--number", type=int, default=2000)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--pid", action="store_true", help="the PID table only")
    args = parser.parse_args()
    print(environment())
    print()
    if args.pid:
        pid_table(args.rounds)
        return
    print("| robot | regressor W [us] | reference regressor Y [us] | Y / W (target <= 5) |")
    print("|---|---:|---:|---:|")
    for name in ("elbow", "ur5", "panda"):
        arm = rd.load(name)
        rng = np.random.default_rng(0)
        q, qd, qd_r, qdd_r = (rng.uniform(-1, 1, arm.n) for _ in range(4))
        times = {"W": [], "Y": []}
        for _ in range(args.rounds):  # interleaved
            times["W"].append(
                timeit.timeit(lambda: arm.regressor(q, qd, qdd_r), number=args.number)
            )
            times["Y"].append(
                timeit.timeit(
                    lambda: arm.reference_regressor(q, qd, qd_r, qdd_r), number=args.number
                )
            )
        W, Y = (statistics.median(times[k]) / args.number * 1e6 for k in ("W", "Y"))
        print(f"| {name} | {W:.1f} | {Y:.1f} | {Y / W:.2f} |")
    print()
    step_table(args.rounds)
    print()
    pid_table(args.rounds)


def step_table(rounds: int, seconds: float = 0.2) -> None:
    """us per RK4 step of a tracking run under each scheme, interleaved, medians."""
    print(
        "| robot | computed torque [us/step] | passivity | slotine-li | robust | (ratios to CT) |"
    )
    print("|---|---:|---:|---:|---:|---|")
    for name in ("elbow", "ur5"):
        arm = rd.load(name)
        q1 = np.full(arm.n, 0.3)
        ref = rd.trajectory.quintic(np.zeros(arm.n), q1, seconds)
        laws = {
            "ct": rd.control.ComputedTorque(arm, ref, 100.0, 20.0),
            "passivity": rd.control.PassivityBased(arm, ref, 10.0, 20.0),
            "slotine-li": rd.control.SlotineLi(arm, ref, 10.0, 20.0, 1.0),
            "robust": rd.control.Robust(arm, ref, 10.0, 20.0, 1.0, boundary_layer=0.5),
        }
        steps = round(seconds / 1e-3)
        times: dict[str, list[float]] = {k: [] for k in laws}
        for _ in range(rounds):
            for key, law in laws.items():
                start = time.perf_counter()
                rd.simulate(arm, np.zeros(arm.n), np.zeros(arm.n), seconds, controller=law)
                times[key].append((time.perf_counter() - start) / steps * 1e6)
        med = {k: statistics.median(v) for k, v in times.items()}
        ratios = ", ".join(
            f"{med[k] / med['ct']:.2f}" for k in ("passivity", "slotine-li", "robust")
        )
        print(
            f"| {name} | {med['ct']:.1f} | {med['passivity']:.1f} | {med['slotine-li']:.1f} | "
            f"{med['robust']:.1f} | {ratios} |"
        )


def pid_table(rounds: int, seconds: float = 2.0) -> None:
    """us per RK4 step (1 ms) of ur5 held at a set point by a PID, continuous (its state
    integrated at every stage) and sampled every step, and without a controller; interleaved,
    medians, ratios to the run without a controller."""
    arm = rd.load("ur5")
    q_ref, q0 = np.full(arm.n, 0.3), np.zeros(arm.n)
    laws = {
        "none": None,
        "continuous": rd.control.PID(arm, q_ref, 100.0, 50.0, 20.0),
        "sampled": rd.control.PID(arm, q_ref, 100.0, 50.0, 20.0, period=1e-3),
    }
    steps = round(seconds / 1e-3)
    times: dict[str, list[float]] = {k: [] for k in laws}
    for _ in range(rounds):
        for key, law in laws.items():
            start = time.perf_counter()
            rd.simulate(arm, q0, q0, seconds, dt=1e-3, controller=law)
            times[key].append((time.perf_counter() - start) / steps * 1e6)
    med = {k: statistics.median(v) for k, v in times.items()}
    print("| ur5, 2 s at 1 ms, RK4 | us per step | ratio to no controller |")
    print("|---|---:|---:|")
    for key in laws:
        print(f"| PID {key} | {med[key]:.1f} | {med[key] / med['none']:.2f} |")


if __name__ == "__main__":
    main()
