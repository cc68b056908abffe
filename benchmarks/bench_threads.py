"""Threads that never slow a batch: simulate_batch and stacked FD with rd.set_threads(1) and (2),
on a quiet machine and beside a busy process (a Python loop holding one core), against
mujoco.rollout with one and two threads on the same ur5 runs (RK4 at 1 ms, no control).
Interleaved rounds, fastest of each.

Run: python benchmarks/bench_threads.py [--seconds 0.5] [--rounds 3]
Targets (issue 19): 2 threads never slower than 1, quiet or busy; at B = 256 on a quiet
machine, 2 threads within 1.2x of mujoco.rollout with 2 threads.
"""

import argparse
import subprocess
import sys
import time
import warnings

import numpy as np

import robodyn as rd
from robodyn.bench import environment

warnings.simplefilter("ignore", rd.RobodynWarning)


def seconds_of(call) -> float:
    start = time.perf_counter()
    call()
    return time.perf_counter() - start


def cases(B: int, seconds: float) -> dict:
    import mujoco
    from bench_simulate import mujoco_model
    from mujoco import rollout

    arm = rd.load("ur5")
    model = mujoco_model(arm)
    steps = round(seconds / 1e-3)
    rng = np.random.default_rng(1)
    Q0, QD0 = 0.3 * rng.standard_normal((B, 6)), np.zeros((B, 6))
    size = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    state = np.zeros((B, size))
    probe = mujoco.MjData(model)
    for b in range(B):
        probe.qpos[:], probe.qvel[:] = Q0[b], 0.0
        mujoco.mj_getState(model, probe, state[b], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    control = np.zeros((B, steps, model.nu))
    datas = {k: [mujoco.MjData(model) for _ in range(k)] for k in (1, 2)}
    Q, TAU = rng.uniform(-1, 1, (B, 6)), rng.uniform(-1, 1, (B, 6))

    def ours(k):
        rd.set_threads(k)
        return rd.simulate_batch(arm, Q0, QD0, seconds)

    def stacked(k):
        rd.set_threads(k)
        for _ in range(steps):
            arm.forward_dynamics(Q, Q, TAU)

    return {
        "simulate_batch 1 thread": lambda: ours(1),
        "simulate_batch 2 threads": lambda: ours(2),
        "rollout 1 thread": lambda: rollout.rollout(model, datas[1], state, control, nstep=steps),
        "rollout 2 threads": lambda: rollout.rollout(model, datas[2], state, control, nstep=steps),
        "stacked FD 1 thread": lambda: stacked(1),
        "stacked FD 2 threads": lambda: stacked(2),
    }, B * steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=0.5)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--batches", type=int, nargs="+", default=[16, 256, 1024])
    args = parser.parse_args()
    print(environment())
    print()
    print(
        "| machine | B | simulate_batch 1 thread [us/run-step] | 2 threads | 2 / 1 | rollout 1 "
        "thread | rollout 2 threads | ours / rollout (2 threads) | stacked FD 1 thread | 2 "
        "threads | 2 / 1 |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for busy in (False, True):
        neighbour = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if busy else None
        try:
            for B in args.batches:
                calls, scale = cases(B, args.seconds)
                times = {key: [] for key in calls}
                for _ in range(args.rounds):
                    for key, call in calls.items():
                        times[key].append(seconds_of(call) / scale * 1e6)
                us = {key: min(value) for key, value in times.items()}
                a, b = us["simulate_batch 1 thread"], us["simulate_batch 2 threads"]
                r1, r2 = us["rollout 1 thread"], us["rollout 2 threads"]
                s1, s2 = us["stacked FD 1 thread"], us["stacked FD 2 threads"]
                print(
                    f"| {'beside a busy process' if busy else 'quiet'} | {B} | {a:.2f} | {b:.2f} "
                    f"| {b / a:.2f} | {r1:.2f} | {r2:.2f} | {b / r2:.2f} | {s1:.3f} | {s2:.3f} "
                    f"| {s2 / s1:.2f} |"
                )
        finally:
            if neighbour is not None:
                neighbour.kill()
    rd.set_threads(1)


if __name__ == "__main__":
    main()
