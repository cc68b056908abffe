"""The control schemes' building blocks: the Slotine-Li reference regressor Y(q, qd, qd_r, qdd_r)
against the regressor W(q, qd, qdd) it is built from, on the same states (issue 17's target:
at most 5 regressor calls' worth per call).

Run: python benchmarks/bench_control.py [--number N]
"""

import argparse
import statistics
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
    args = parser.parse_args()
    print(environment())
    print()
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


if __name__ == "__main__":
    main()
