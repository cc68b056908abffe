"""A/B timing of the single-state fast path: this checkout's robodyn against another copy
(``--old PATH``: a folder holding a package ``robodyn_old``), interleaved in one process.

    python benchmarks/ab_dynamics.py --old /tmp/ab
"""

from __future__ import annotations

import argparse
import statistics
import sys
import timeit

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", required=True, help="folder with the package robodyn_old")
    parser.add_argument("--robots", nargs="+", default=["ur5", "panda"])
    parser.add_argument("--rounds", type=int, default=21)
    parser.add_argument("--number", type=int, default=20000)
    args = parser.parse_args()
    sys.path.insert(0, args.old)
    import robodyn_old  # type: ignore[import-not-found]

    import robodyn

    print("| robot | call | before [us] | after [us] | after / before |")
    print("|---|---|---:|---:|---:|")
    calls = {
        "M": "arm.M(q)",
        "V": "arm.V(q, qd)",
        "C": "arm.C(q, qd)",
        "G": "arm.G(q)",
        "ID": "arm.inverse_dynamics(q, qd, qdd)",
        "FD": "arm.forward_dynamics(q, qd, tau)",
    }
    rng = np.random.default_rng(0)
    for robot in args.robots:
        arms = {"old": robodyn_old.load(robot), "new": robodyn.load(robot)}
        n = arms["new"].n
        q, qd, qdd, tau = (rng.uniform(-1, 1, n) for _ in range(4))
        for call, statement in calls.items():
            times: dict[str, list[float]] = {"old": [], "new": []}
            for _ in range(args.rounds):
                for key, arm in arms.items():
                    env = dict(arm=arm, q=q, qd=qd, qdd=qdd, tau=tau)
                    total = timeit.timeit(statement, globals=env, number=args.number)
                    times[key].append(total / args.number * 1e6)
            old, new = (statistics.median(times[k]) for k in ("old", "new"))
            print(f"| {robot} | {call} | {old:.3f} | {new:.3f} | {new / old:.2f} |")


if __name__ == "__main__":
    main()
