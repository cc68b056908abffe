"""robodyn sweep's robustness study over payloads: a Dask task per point against batches of
payload variants.

The grid is `robodyn sweep ur5 --controller computed-torque --Kp 100 --Kv 20 --payload <P
values in [0, 3] kg> --duration D` (one gain point, P payloads). Rows, all measured in this
run (best of --repeat):
- a plain loop of single runs (robustness per point, one process);
- the per-point Dask path that robodyn sweep took before: rd.sweep of a plain function (no
  rows) on a LocalCluster of one process per core, started before and warmed (and, apart, the
  same with the cluster's start-up, which the command paid on every call);
- the batched path robodyn sweep takes on one machine: rd.sweep(robustness, grid), no client,
  the payloads as one rd.simulate_batch of variants in this process;
- the batched chunks on the same LocalCluster (what --scheduler does): each worker one batch.
Every path's table is checked against the loop's (1e-10 relative) before it is timed; the
paths are timed in rounds (best of --repeat), so that a load that drifts hits them all.

Run: python benchmarks/bench_sweep.py [--payloads 32] [--duration 0.5] [--repeat 3]
(needs the distributed extra).
"""

import argparse
import os
import time
import warnings

import numpy as np

import robodyn as rd
from robodyn.bench import environment
from robodyn.sweep import robustness

warnings.simplefilter("ignore", rd.RobodynWarning)


def per_point(**point):
    """robustness without rows: rd.sweep sends it to Dask, a point per call."""
    return robustness(**point)


def study(payloads: int, duration: float) -> list[dict]:
    """The points of robodyn sweep's grid for one gain point and ``payloads`` payloads."""
    from robodyn.cli.sweep import grid

    args = argparse.Namespace(
        arm="ur5",
        controller=["computed-torque"],
        Kp=[100.0],
        Kv=[20.0],
        payload=np.linspace(0.0, 3.0, payloads).tolist(),
        duration=duration,
        gamma=[10.0],
        encoder_bits=None,
        delay=None,
        limits=False,
        q0=None,
        q1=None,
    )
    return grid(args)


def check(table, expected: list[dict], what: str) -> None:
    for name in ("rms_error", "peak_error", "peak_torque"):
        got = table[name].to_numpy(float)
        want = np.array([row[name] for row in expected])
        if not np.allclose(got, want, rtol=1e-10, atol=0.0):
            raise SystemExit(f"{what}: {name} differs from the single runs")


def main() -> None:
    import dask.distributed as distributed

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--payloads", type=int, default=32, help="payloads (default 32)")
    parser.add_argument("--duration", type=float, default=0.5, help="seconds per run (0.5)")
    parser.add_argument("--repeat", type=int, default=3, help="best of (default 3)")
    args = parser.parse_args()
    cores = os.cpu_count() or 2
    print(environment(), f"{cores} cores, {rd.set_threads(1)} thread for ModelPool calls")
    todo = study(args.payloads, args.duration)
    expected = [robustness(**point) for point in todo]  # warms the imports and caches too

    def started():
        cluster = distributed.LocalCluster(
            n_workers=cores, threads_per_worker=1, processes=True, dashboard_address=None
        )
        with distributed.Client(cluster) as client:
            table = rd.sweep(per_point, todo, client=client, progress=False)
        cluster.close()
        return table

    cluster = distributed.LocalCluster(
        n_workers=cores, threads_per_worker=1, processes=True, dashboard_address=None
    )
    client = distributed.Client(cluster)
    point = todo[0]
    client.run(lambda: robustness(**point))  # the workers' imports and caches, warm
    paths = {
        "loop": lambda: [robustness(**point) for point in todo],
        "dask": lambda: rd.sweep(per_point, todo, client=client, progress=False),
        "started": started,
        "here": lambda: rd.sweep(robustness, todo, progress=False),
        "chunks": lambda: rd.sweep(robustness, todo, client=client, progress=False),
    }
    for key, path in paths.items():  # every path's table is the single runs'
        if key != "loop":
            check(path(), expected, key)
    times = dict.fromkeys(paths, float("inf"))
    for _ in range(args.repeat):  # rounds of every path: a load that drifts hits them all
        for key, path in paths.items():
            start = time.perf_counter()
            path()
            times[key] = min(times[key], time.perf_counter() - start)
    client.close()
    cluster.close()
    base = times["dask"]
    rows = [
        ("plain loop of single runs (one process)", "loop"),
        (f"per point on Dask: LocalCluster of {cores} processes, warm (before)", "dask"),
        ("per point on Dask, the cluster started per sweep (robodyn sweep before)", "started"),
        ("batched here: rd.sweep(robustness, grid), one process (robodyn sweep now)", "here"),
        (f"batched chunks on the warm LocalCluster ({cores} workers, --scheduler)", "chunks"),
    ]
    print()
    print(
        f"| ur5, {len(todo)} payloads x 1 gain point, {args.duration:g} s each | wall [s] "
        "| vs per point on Dask |"
    )
    print("|---|---:|---:|")
    for label, key in rows:
        print(f"| {label} | {times[key]:.2f} | {times[key] / base:.2f} |")


if __name__ == "__main__":
    main()
