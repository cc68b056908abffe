"""rd.compile: compile time, a second process's load from the cache, and the cost of a call
(one state and 1000 stacked rows) against the arm's own Pinocchio calls, measured in one run.

Run: python benchmarks/bench_compiled.py   (needs the compiled extra and a C compiler)
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
import timeit
import warnings

import numpy as np

import robodyn as rd

SECOND = (
    "import time, warnings; warnings.simplefilter('ignore'); t = time.perf_counter(); "
    "import robodyn as rd, numpy as np; arm = rd.load('{name}'); f = rd.compile(arm); "
    "f.M(np.zeros(arm.n)); print(time.perf_counter() - t)"
)


def per_call(function: object, number: int) -> float:
    return min(timeit.repeat(function, number=number, repeat=5)) / number * 1e6  # type: ignore[arg-type]


def calls(arm: rd.Manipulator, fast: rd.Compiled) -> dict[str, tuple[object, object, int]]:
    """name -> (the arm's call, the compiled call, rows per call)."""
    q = np.full(arm.n, 0.2)
    Q = np.tile(q, (1000, 1))
    return {
        "M": (lambda: arm.M(q), lambda: fast.M(q), 1),
        "FD": (lambda: arm.forward_dynamics(q, q, q), lambda: fast.forward_dynamics(q, q, q), 1),
        "FD, 1000 rows (per row)": (
            lambda: arm.forward_dynamics(Q, Q, Q),
            lambda: fast.forward_dynamics(Q, Q, Q),
            1000,
        ),
    }


def main() -> None:
    warnings.simplefilter("ignore", rd.RobodynWarning)
    with tempfile.TemporaryDirectory() as cache:
        os.environ["ROBODYN_CACHE"] = cache
        print("| robot | compile [s] | 2nd process: import, load, compile from cache, M [s] |")
        print("|---|---:|---:|")
        for name in ("ur5", "panda"):
            arm = rd.load(name)
            start = time.perf_counter()
            rd.compile(arm)
            first = time.perf_counter() - start
            code = SECOND.format(name=name)
            out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
            print(f"| {name} | {first:.2f} | {float(out.stdout.strip()):.2f} |")
        print()
        print("| robot | call | arm [us] | compiled [us] | compiled / arm |")
        print("|---|---|---:|---:|---:|")
        for name in ("ur5", "panda"):
            arm = rd.load(name)
            fast = rd.compile(arm)
            for call, (mine, theirs, rows) in calls(arm, fast).items():
                number = 2000 if rows == 1 else 20
                a, b = per_call(mine, number) / rows, per_call(theirs, number) / rows
                print(f"| {name} | {call} | {a:.2f} | {b:.2f} | {b / a:.2f} |")


if __name__ == "__main__":
    main()
