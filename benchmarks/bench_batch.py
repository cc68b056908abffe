"""Many states, many runs: stacked dynamics against a Python loop of raw Pinocchio calls and the
direct ModelPool calls; simulate_batch against mujoco.rollout; a Dask sweep against a loop.

Run: python benchmarks/bench_batch.py [--quick]   (needs the bench and distributed extras)
Targets (64 distinct payloads: <= 2.5x one model per run-step): stacked ID/FD within 1.2x of rneaInParallel/abaInParallel and >= 2x faster than the
raw loop for ID at N >= 10^4; simulate_batch faster than mujoco.rollout for B >= 256; a sweep
of 256 one-second simulations on Dask <= 1.2x the plain loop (cluster start-up excluded).
"""

import argparse
import os
import time
import warnings

import numpy as np
import pinocchio as pin

import robodyn as rd
from robodyn.bench import environment
from robodyn.sweep import robustness

warnings.simplefilter("ignore", rd.RobodynWarning)


def best(call, repeat: int = 5) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return min(times)


def stacked_table(sizes) -> None:
    arm = rd.load("ur5")
    model, data = pin.Model(arm.model), None
    data = model.createData()
    pool = pin.ModelPool(model, 1)
    print(
        "| call | N | robodyn stacked [us/state] | direct parallel call [us/state] | raw loop [us/state] | vs direct | raw / robodyn |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    for N in sizes:
        rng = np.random.default_rng(0)
        Q, QD, QDD = (rng.uniform(-1, 1, (N, 6)) for _ in range(3))
        out = np.empty((N, 6))
        TAU = arm.inverse_dynamics(Q, QD, QDD)
        cases = {
            "ID": (
                lambda: arm.inverse_dynamics(Q, QD, QDD),
                lambda: pin.rneaInParallel(1, pool, Q.T, QD.T, QDD.T, out.T),
                lambda: [pin.rnea(model, data, q, v, a) for q, v, a in zip(Q, QD, QDD)],
            ),
            "FD": (
                lambda: arm.forward_dynamics(Q, QD, TAU),
                lambda: pin.abaInParallel(1, pool, Q.T, QD.T, TAU.T, out.T),
                lambda: [pin.aba(model, data, q, v, t) for q, v, t in zip(Q, QD, TAU)],
            ),
            "M": (
                lambda: arm.M(Q),
                None,
                lambda: [pin.crba(model, data, q) for q in Q],
            ),
        }
        for name, (ours, direct, raw) in cases.items():
            repeat = 5 if N <= 10_000 else 2
            t_ours = best(ours, repeat) / N * 1e6
            t_raw = best(raw, repeat) / N * 1e6
            if direct is not None:
                t_direct = best(direct, repeat) / N * 1e6
                print(
                    f"| {name} | {N} | {t_ours:.2f} | {t_direct:.2f} | {t_raw:.2f} | {t_ours / t_direct:.2f} | {t_raw / t_ours:.2f} |"
                )
            else:
                print(
                    f"| {name} | {N} | {t_ours:.2f} | - | {t_raw:.2f} | - | {t_raw / t_ours:.2f} |"
                )


def rollout_table(batches, seconds: float) -> None:
    import mujoco
    from bench_simulate import mujoco_model
    from mujoco import rollout

    arm = rd.load("ur5")
    model = mujoco_model(arm)
    steps = round(seconds / 1e-3)
    print()
    print(
        "| B | simulate_batch [us per run-step] | mujoco.rollout [us per run-step] | rollout / robodyn |"
    )
    print("|---:|---:|---:|---:|")
    for B in batches:
        rng = np.random.default_rng(1)
        Q0 = 0.3 * rng.standard_normal((B, 6))
        QD0 = np.zeros((B, 6))
        datas = [mujoco.MjData(model)]
        state = np.zeros((B, mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)))
        probe = mujoco.MjData(model)
        for b in range(B):
            probe.qpos[:], probe.qvel[:] = Q0[b], 0.0
            mujoco.mj_getState(model, probe, state[b], mujoco.mjtState.mjSTATE_FULLPHYSICS)
        control = np.zeros((B, steps, model.nu))
        t_ours = best(lambda: rd.simulate_batch(arm, Q0, QD0, seconds), 3) / (B * steps) * 1e6
        t_mj = (
            best(lambda: rollout.rollout(model, datas, state, control, nstep=steps), 3)
            / (B * steps)
            * 1e6
        )
        print(f"| {B} | {t_ours:.2f} | {t_mj:.2f} | {t_mj / t_ours:.2f} |")


def plant_table(batches, seconds: float) -> None:
    """A batch of plants (the elbow on two inductive DC motors, volts from a PD) against a batch
    of the bare elbow (torques from the same PD), per run-step, interleaved rounds; and a PID
    (a controller with memory) on the bare batch."""
    arm = rd.load("elbow")
    motor = rd.actuators.DCMotor(Km=0.5, Kb=0.5, R=1.0, L=1e-3, Jm=1e-4, Bm=1e-4, gear=20.0)
    plant = rd.actuated(arm, [motor, motor])
    goal = np.array([0.4, -0.3])
    torque = rd.control.PD(200.0, 40.0, goal)
    volts = rd.control.PD(20.0, 4.0, goal)
    pid = rd.control.PID(arm, goal, 200.0, 100.0, 40.0)
    steps = round(seconds / 1e-3)
    print()
    print(
        "| B | bare arms, PD [us per run-step] | plants, PD in volts [us per run-step] | "
        "plants / bare | bare arms, PID [us per run-step] | PID / PD |"
    )
    print("|---:|---:|---:|---:|---:|---:|")
    for B in batches:
        rng = np.random.default_rng(2)
        Q0, QD0 = 0.3 * rng.standard_normal((B, 2)), np.zeros((B, 2))
        cases = {
            "bare": lambda: rd.simulate_batch(arm, Q0, QD0, seconds, controller=torque),
            "plant": lambda: rd.simulate_batch(plant, Q0, QD0, seconds, controller=volts),
            "pid": lambda: rd.simulate_batch(arm, Q0, QD0, seconds, controller=pid),
        }
        times = {name: [] for name in cases}
        for _ in range(3):
            for name, run in cases.items():
                times[name].append(best(run, 1) / (B * steps) * 1e6)
        bare, plants, memory = (min(times[k]) for k in ("bare", "plant", "pid"))
        print(
            f"| {B} | {bare:.2f} | {plants:.2f} | {plants / bare:.2f} | {memory:.2f} | "
            f"{memory / bare:.2f} |"
        )


def variants_table(B: int, seconds: float) -> None:
    """B distinct payloads (a batch of arms) against B rows of one model, ur5 under computed
    torque on the nominal model (target: <= 2.5x per run-step)."""
    arm = rd.load("ur5")
    arms = [arm.with_payload(m) for m in np.linspace(0.0, 3.0, B)]
    Q0 = np.random.default_rng(0).uniform(-0.3, 0.3, (B, arm.n))
    reference = rd.trajectory.quintic(np.zeros(arm.n), np.full(arm.n, 0.5), seconds)
    law = rd.control.ComputedTorque(arm, reference, 100.0, 20.0)
    steps = round(seconds / 1e-3) * B
    one = best(lambda: rd.simulate_batch(arm, Q0, 0 * Q0, seconds, controller=law), 3)
    each = best(lambda: rd.simulate_batch(arms, Q0, 0 * Q0, seconds, controller=law), 3)
    print("| B | one model [us per run-step] | B distinct payloads [us per run-step] | ratio |")
    print("|---:|---:|---:|---:|")
    print(f"| {B} | {one / steps * 1e6:.2f} | {each / steps * 1e6:.2f} | {each / one:.2f} |")
    print()


def variants_stops_table(B: int, seconds: float) -> None:
    """B distinct payloads of ur5 against B rows of one model, both with joint stops on the
    shoulder and elbow (a PD drives them into the stops: impacts, then resting), per
    run-step, interleaved rounds (each row's impacts are solved with its own arm's M^-1)."""
    arm = rd.load("ur5")
    arms = [arm.with_payload(m) for m in np.linspace(0.0, 3.0, B)]
    Q0 = np.random.default_rng(0).uniform(-0.1, 0.1, (B, arm.n))
    lower = np.array([-np.inf, -0.16, -0.5, -np.inf, -np.inf, -np.inf])
    upper = np.array([np.inf, 0.3, 0.5, np.inf, np.inf, np.inf])
    limits = rd.Limits(lower=lower, upper=upper, restitution=0.3)
    kp = np.array([100.0, 100.0, 50.0, 2.5, 2.5, 2.5])
    law = rd.control.PD(kp, kp / 5, [0.5, -1.0, 1.2, 0.0, 0.0, 0.0])
    steps = round(seconds / 1e-3) * B
    cases = {
        "one": lambda: rd.simulate_batch(arm, Q0, 0 * Q0, seconds, controller=law, limits=limits),
        "each": lambda: rd.simulate_batch(arms, Q0, 0 * Q0, seconds, controller=law, limits=limits),
        "free": lambda: rd.simulate_batch(arms, Q0, 0 * Q0, seconds, controller=law),
    }
    times: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(3):
        for name, run in cases.items():
            times[name].append(best(run, 1) / steps * 1e6)
    one, each, free = (min(times[k]) for k in ("one", "each", "free"))
    print(
        "| B | one model, stops [us per run-step] | B distinct payloads, stops [us per run-step] "
        "| ratio | B payloads, no limits [us per run-step] |"
    )
    print("|---:|---:|---:|---:|---:|")
    print(f"| {B} | {one:.2f} | {each:.2f} | {each / one:.2f} | {free:.2f} |")
    print()


def sweep_table(points: int) -> None:
    import dask.distributed as distributed

    grid = [
        dict(
            robot="elbow",
            controller="computed-torque",
            Kp=25.0 * (1 + i % 8),
            Kv=10.0 + i % 4,
            payload=0.1 * (i % 5),
            duration=1.0,
        )
        for i in range(points)
    ]
    start = time.perf_counter()
    for point in grid:
        robustness(**point)
    loop = time.perf_counter() - start
    cluster = distributed.LocalCluster(
        n_workers=os.cpu_count() or 2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    with distributed.Client(cluster) as client:
        client.run(lambda: __import__("robodyn").load("elbow"))  # warm the workers' imports
        start = time.perf_counter()
        rd.sweep(robustness, grid, client=client, progress=False)
        dask = time.perf_counter() - start
    cluster.close()
    print()
    print(f"| sweep of {points} one-second simulations | wall [s] | vs loop |")
    print("|---|---:|---:|")
    print(f"| plain loop | {loop:.2f} | 1.00 |")
    print(
        f"| rd.sweep on a LocalCluster of {os.cpu_count()} processes | {dask:.2f} | {dask / loop:.2f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller sizes")
    args = parser.parse_args()
    print(environment(), f"{os.cpu_count()} cores, {rd.set_threads(1)} thread for ModelPool calls")
    print()
    stacked_table([100, 1000, 10_000] if args.quick else [100, 1000, 10_000, 100_000])
    rollout_table([1, 16, 256] if args.quick else [1, 16, 256, 1024], 0.2 if args.quick else 1.0)
    plant_table([1, 16, 256] if args.quick else [1, 16, 256, 1024], 0.2 if args.quick else 1.0)
    variants_table(64, 0.2 if args.quick else 1.0)
    variants_stops_table(16, 0.2 if args.quick else 1.0)
    sweep_table(32 if args.quick else 256)


if __name__ == "__main__":
    main()
