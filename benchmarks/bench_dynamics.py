"""Per-call cost of robodyn's M, V, C, G, ID, FD against the raw Pinocchio call (ur5, panda).

Run: python benchmarks/bench_dynamics.py [--robots ur5 panda] [--rounds 15] [--number 20000]
(the same as ``robodyn bench``). Target: every ratio <= 1.5; start-up < 0.5 s.
"""

import argparse

from robodyn.bench import report

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["ur5", "panda"])
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--number", type=int, default=20000)
    args = parser.parse_args()
    print(report(args.robots, args.rounds, args.number))
