"""What a realistic run costs per step: ur5 and the elbow under sampled computed torque (RK4 at
1 ms, control at 1 kHz), ideal against the same run with the URDF's limits (none active: the
target is <= 1.2x), with a 14-bit encoder, with both, and a run that rests on a stop (the
cylindrical arm's slider dropped onto it) against the same drop without a stop.

Run: python benchmarks/bench_limits.py [--rounds R]
"""

import argparse
import statistics
import time
import warnings

import numpy as np

import robodyn as rd
from robodyn.bench import environment

warnings.simplefilter("ignore", rd.RobodynWarning)


def per_step(run, steps: int) -> float:
    start = time.perf_counter()
    run()
    return (time.perf_counter() - start) / steps * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--seconds", type=float, default=0.5, help="simulated time per run")
    args = parser.parse_args()
    print(environment())
    print()
    print("| robot | ideal [us/step] | limits (none active) | 14-bit encoder | both | ratios |")
    print("|---|---:|---:|---:|---:|---|")
    steps = round(args.seconds / 1e-3)
    for name in ("elbow", "ur5"):
        arm = rd.load(name)
        q1 = np.full(arm.n, 0.3)
        reference = rd.trajectory.quintic(np.zeros(arm.n), q1, 0.75 * args.seconds)
        law = rd.control.ComputedTorque(arm, reference, 100.0, 20.0)
        limits = rd.Limits.from_arm(arm)
        encoder = rd.Sensor(resolution=2 * np.pi / 2**14)
        cases = {
            "ideal": {},
            "limits": {"limits": limits},
            "sensor": {"sensor": encoder},
            "both": {"limits": limits, "sensor": encoder},
        }
        times: dict[str, list[float]] = {key: [] for key in cases}
        zero = np.zeros(arm.n)
        for _ in range(args.rounds):  # interleaved: a busy moment hits every case alike
            for key, extra in cases.items():
                times[key].append(
                    per_step(
                        lambda arm=arm, law=law, zero=zero, extra=extra: rd.simulate(
                            arm, zero, zero, args.seconds, controller=law, control_dt=1e-3, **extra
                        ),
                        steps,
                    )
                )
        us = {key: statistics.median(value) for key, value in times.items()}
        ratios = ", ".join(
            f"{key} {us[key] / us['ideal']:.2f}x" for key in ("limits", "sensor", "both")
        )
        print(
            f"| {name} | {us['ideal']:.1f} | {us['limits']:.1f} | {us['sensor']:.1f} | "
            f"{us['both']:.1f} | {ratios} |"
        )
    print()
    print("| case | free fall [us/step] | onto a stop (impact, then resting) | ratio |")
    print("|---|---:|---:|---:|")
    arm = rd.arms.cylindrical()
    stops = rd.Limits.from_arm(arm)
    free = rd.Limits(lower=[-np.inf, -10.0, 0.1], upper=[np.inf, np.inf, 1.5])
    for method in ("rk4", "DOP853"):
        duration = 1.0 if method == "rk4" else 0.2
        n_steps = round(duration / 1e-3)
        times = {"free": [], "stop": []}
        for _ in range(args.rounds if method == "rk4" else 3):
            for key, limits in (("free", free), ("stop", stops)):
                # from h = 0.1 m the slider lands at 0.14 s and rests for the rest of the run
                run = lambda limits=limits, duration=duration, method=method: rd.simulate(  # noqa: E731
                    arm, [0, 0.1, 0.5], [0, 0, 0], duration, limits=limits, method=method
                )
                times[key].append(per_step(run, n_steps))
        f, s = statistics.median(times["free"]), statistics.median(times["stop"])
        print(f"| {method} | {f:.1f} | {s:.1f} | {s / f:.2f}x |")


if __name__ == "__main__":
    main()
