"""Seconds per simulated step: ur5 under computed torque at 1 kHz with RK4, robodyn against the
loop a MuJoCo user writes.

Run: python benchmarks/bench_mujoco_loop.py [--seconds 1.0] [--rounds 7]
Needs the benchmark extra: pip install ".[bench]" (MuJoCo).

The baseline is MuJoCo's own way to run computed torque from Python: each step sets
``qacc = qdd_d + Kv (qd_d - qd) + Kp (q_d - q)`` (the quintic in NumPy), calls ``mj_inverse``
for the torque and ``mj_step`` with the RK4 integrator, the torque held over the step. Rows,
interleaved in each round so that all see the same machine state:
- that MuJoCo loop (the baseline), and the same with the reference sampled before the loop;
- robodyn's ``rd.simulate`` with ``rd.control.ComputedTorque``, the law sampled once per step
  (``control_dt = dt``: the same held torque as MuJoCo's loop);
- robodyn with the law at every RK4 stage (``control_dt = None``, the book's continuous law);
- MuJoCo's ``mj_step`` driven by robodyn's Python controller object (the comparison
  docs/speed.md once made: it charges MuJoCo robodyn's controller cost).
The final states of the sampled rows are compared (the same law on the same model).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np
from bench_simulate import mujoco_model

import robodyn as rd

KP, KV, DT = 100.0, 20.0, 1e-3


def quintic(q0: np.ndarray, q1: np.ndarray, T: float):
    """The rest-to-rest quintic a user writes: (q_d, qd_d, qdd_d) at t [s], shape (n,) each."""
    dq = q1 - q0

    def reference(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = min(max(t / T, 0.0), 1.0)
        shape = s**3 * (10 - 15 * s + 6 * s**2)
        rate = 30 * s**2 * (1 - s) ** 2 / T
        curvature = 60 * s * (1 - 3 * s + 2 * s**2) / T**2
        return q0 + dq * shape, dq * rate, dq * curvature

    return reference


def samples(reference, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The reference at every time (K,): three arrays (K, n)."""
    values = [reference(float(t)) for t in times]
    return tuple(np.array([v[i] for v in values]) for i in range(3))  # type: ignore[return-value]


def run_mujoco_loop(model, reference, seconds):
    """mj_inverse for the computed torque, then mj_step (RK4): a MuJoCo user's loop."""
    import mujoco

    data = mujoco.MjData(model)
    steps = round(seconds / model.opt.timestep)
    start = time.perf_counter()
    for _ in range(steps):
        q_d, qd_d, qdd_d = reference(data.time)
        data.qacc[:] = qdd_d + KV * (qd_d - data.qvel) + KP * (q_d - data.qpos)
        mujoco.mj_inverse(model, data)
        data.qfrc_applied[:] = data.qfrc_inverse
        mujoco.mj_step(model, data)
    return time.perf_counter() - start, data.qpos.copy()


def run_mujoco_table(model, reference, seconds):
    """The same loop over the reference's samples computed before it, not timed (the fastest a
    Python loop gets: only the PD, mj_inverse and mj_step per step)."""
    import mujoco

    data = mujoco.MjData(model)
    steps = round(seconds / model.opt.timestep)
    Q, Qd, Qdd = samples(reference, np.arange(steps) * model.opt.timestep)
    start = time.perf_counter()  # the table is not timed: the loop alone
    for k in range(steps):
        data.qacc[:] = Qdd[k] + KV * (Qd[k] - data.qvel) + KP * (Q[k] - data.qpos)
        mujoco.mj_inverse(model, data)
        data.qfrc_applied[:] = data.qfrc_inverse
        mujoco.mj_step(model, data)
    return time.perf_counter() - start, data.qpos.copy()


def run_mujoco_robodyn_law(model, controller, seconds):
    """mj_step (RK4) under robodyn's controller object, sampled once per step."""
    import mujoco

    data = mujoco.MjData(model)
    steps = round(seconds / model.opt.timestep)
    start = time.perf_counter()
    for _ in range(steps):
        data.qfrc_applied[:] = controller(data.time, data.qpos.copy(), data.qvel.copy())
        mujoco.mj_step(model, data)
    return time.perf_counter() - start, data.qpos.copy()


def run_robodyn(arm, controller, seconds, control_dt):
    start = time.perf_counter()
    traj = rd.simulate(
        arm,
        np.zeros(arm.n),
        np.zeros(arm.n),
        seconds,
        dt=DT,
        controller=controller,
        control_dt=control_dt,
    )
    return time.perf_counter() - start, traj.q[-1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="simulated time per run")
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args()
    import mujoco

    arm = rd.load("ur5")
    goal = np.array([0.6, -0.5, 0.8, -0.4, 0.5, 0.3])
    reference = rd.trajectory.quintic(np.zeros(6), goal, args.seconds)
    controller = rd.control.ComputedTorque(arm, reference, Kp=KP, Kv=KV)
    users = quintic(np.zeros(6), goal, args.seconds)
    for t in np.linspace(0.0, args.seconds, 7):  # the user's quintic is robodyn's
        assert all(np.allclose(a, b, atol=1e-12) for a, b in zip(users(t), reference(t)))
    model = mujoco_model(arm)
    steps = round(args.seconds / DT)
    baseline = "MuJoCo loop: mj_inverse + mj_step RK4"
    runs = {
        baseline: lambda: run_mujoco_loop(model, users, args.seconds),
        "MuJoCo loop, the reference sampled before it": lambda: run_mujoco_table(
            model, users, args.seconds
        ),
        "robodyn, control sampled per step": lambda: run_robodyn(arm, controller, args.seconds, DT),
        "robodyn, control at every RK4 stage": lambda: run_robodyn(
            arm, controller, args.seconds, None
        ),
        "MuJoCo mj_step under robodyn's Python controller": lambda: run_mujoco_robodyn_law(
            model, controller, args.seconds
        ),
    }
    times: dict[str, list[float]] = {name: [] for name in runs}
    finals: dict[str, np.ndarray] = {}
    for _ in range(args.rounds):
        for name, run in runs.items():
            seconds, final = run()
            times[name].append(seconds / steps * 1e6)
            finals[name] = final
    print(
        f"robodyn {rd.__version__}, mujoco {mujoco.__version__}, numpy {np.__version__}, "
        f"Python {platform.python_version()}, {platform.machine()}"
    )
    print(
        f"ur5, computed torque (Kp = {KP:g}, Kv = {KV:g}) along a {args.seconds:g} s quintic, "
        f"dt = 1 ms, {steps} steps, {args.rounds} interleaved rounds; medians and the fastest "
        "round (the machine's noise only slows)"
    )
    print()
    base = statistics.median(times[baseline])
    fastest = min(times[baseline])
    print("| run | us per step, median | vs the MuJoCo loop | fastest round | vs its fastest |")
    print("|---|---:|---:|---:|---:|")
    for name, samples in times.items():
        median, least = statistics.median(samples), min(samples)
        print(
            f"| {name} | {median:.1f} | {median / base:.2f} | {least:.1f} | {least / fastest:.2f} |"
        )
    print()
    ours, theirs = finals["robodyn, control sampled per step"], finals[baseline]
    table = finals["MuJoCo loop, the reference sampled before it"]
    assert np.abs(table - theirs).max() < 1e-12  # the same loop
    print(
        f"final q, robodyn sampled against the MuJoCo loop: largest difference "
        f"{np.abs(ours - theirs).max():.1e} rad; goal error robodyn "
        f"{np.abs(ours - goal).max():.1e}, MuJoCo {np.abs(theirs - goal).max():.1e} rad"
    )


if __name__ == "__main__":
    main()
