"""Cost of the symbolic derivation: derive, lambdify and check (5 samples against Pinocchio) for
elbow, cylindrical, 2- and 3-joint chains with unaligned axes, offsets and full inertias (one
with a prismatic joint, one with exact axes like (0, 0.6, 0.8), whose entries trigsimp works on)
under the default simplify=True, a 4-joint chain and ur5, and the per-call time of the
lambdified M against arm.M.

Run: python benchmarks/bench_symbolic.py [--calls 2000]
Targets: any arm of up to 3 joints under the default: derive < 5 s, derive + lambdify + check
< 15 s (a minute and more before the polynomial recursion, on a loaded 2-core machine).
"""

import argparse
import re
import time
import timeit

import numpy as np

import robodyn as rd
from robodyn.bench import environment
from robodyn.symbolic import derive

INERTIA = '<inertia ixx="0.01" ixy="0.001" ixz="0" iyy="0.012" iyz="0.0005" izz="0.009"/>'
LINKS = "".join(
    f'<link name="l{i}"><inertial><origin xyz="{0.1 * i} 0.01 0.1"/>'
    f'<mass value="{1 + 0.3 * i}"/>{INERTIA}</inertial></link>'
    for i in range(1, 5)
)
JOINTS = "".join(
    f'<joint name="j{i}" type="revolute"><parent link="{"base" if i == 1 else f"l{i - 1}"}"/>'
    f'<child link="l{i}"/><origin xyz="0 0.05 0.25" rpy="{0.5 * (i % 2)} 0 0"/>'
    f'<axis xyz="{"0 1 0" if i % 2 else "0 0 1"}"/>'
    '<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
    for i in range(1, 5)
)
FOUR = f'<robot name="four"><link name="base"/>{LINKS}{JOINTS}</robot>'


def unaligned(n: int) -> str:
    """A chain of n revolute joints about unaligned axes, each link with a full inertia and an
    offset, rotated center of mass: the worst case for simplification."""
    links = "".join(
        f'<link name="u{i}"><inertial><origin xyz="0.1 0.02 {0.2 + 0.05 * i}" rpy="0.2 -0.1 0.4"/>'
        f'<mass value="{1.5 + 0.2 * i}"/><inertia ixx="0.03" ixy="0.004" ixz="-0.002" '
        'iyy="0.05" iyz="0.001" izz="0.04"/></inertial></link>'
        for i in range(1, n + 1)
    )
    joints = "".join(
        f'<joint name="k{i}" type="revolute"><parent link="{"base" if i == 1 else f"u{i - 1}"}"/>'
        f'<child link="u{i}"/><origin xyz="0.2 0.1 0.3" rpy="0.7 {0.1 * i} -0.2"/>'
        f'<axis xyz="{["0 0 1", "0 0.6 0.8", "1 1 0"][(i - 1) % 3]}"/>'
        '<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
        for i in range(1, n + 1)
    )
    return f'<robot name="unaligned{n}"><link name="base"/>{links}{joints}</robot>'


def exact(n: int) -> str:
    """unaligned(n) without the rotated placements and with axes of short decimals: exact
    coefficients, so the default trigsimps its small entries (the most simplify does)."""
    urdf = re.sub(r' rpy="[^"]*"', "", unaligned(n)).replace('name="unaligned', 'name="exact')
    return urdf.replace('axis xyz="1 1 0"', 'axis xyz="0.8 0 0.6"')


def prismatic(n: int) -> str:
    """unaligned(n) with its second joint prismatic."""
    urdf = unaligned(n).replace('name="unaligned', 'name="prismatic')
    return urdf.replace('<joint name="k2" type="revolute">', '<joint name="k2" type="prismatic">')


def per_call(call, calls: int) -> float:
    """Best of five: microseconds per call."""
    return min(timeit.repeat(call, number=calls, repeat=5)) / calls * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=2000)
    args = parser.parse_args()
    print(environment())
    print()
    print(
        "| arm | n | simplify | derive [s] | lambdify [s] | check [s] | total [s] "
        "| lambdified M [us] | arm.M [us] |"
    )
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|")
    cases = [
        ("elbow", rd.load("elbow"), True),
        ("cylindrical", rd.load("cylindrical"), True),
        ("2-joint unaligned", rd.from_urdf_string(unaligned(2)), True),
        ("3-joint unaligned", rd.from_urdf_string(unaligned(3)), True),
        ("3-joint unaligned RPR", rd.from_urdf_string(prismatic(3)), True),
        ("3-joint exact axes", rd.from_urdf_string(exact(3)), True),
        ("4-joint chain", rd.from_urdf_string(FOUR), True),
        ("ur5", rd.load("ur5"), True),
    ]
    for label, arm, simplify in cases:
        start = time.perf_counter()
        d = derive(arm, simplify=simplify)
        derived = time.perf_counter() - start
        f = d.lambdify()
        lambdified = time.perf_counter() - start - derived
        d.check(arm, samples=5)
        checked = time.perf_counter() - start - derived - lambdified
        q = np.random.default_rng(0).uniform(-1, 1, arm.n)
        ours = per_call(lambda f=f, q=q: f.M(q), args.calls)
        theirs = per_call(lambda arm=arm, q=q: arm.M(q), args.calls)
        print(
            f"| {label} | {arm.n} | {simplify} | {derived:.2f} | {lambdified:.2f} | {checked:.2f} "
            f"| {derived + lambdified + checked:.2f} | {ours:.1f} | {theirs:.2f} |"
        )


if __name__ == "__main__":
    main()
