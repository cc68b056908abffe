"""Inverse kinematics where users wait: ``arm.inverse_kinematics`` against the plain
Levenberg-Marquardt loop of Pinocchio's IK example (full Gauss-Newton steps, damping 1e-12, the
same tolerance 1e-10 and iteration budget) on the same random ur5 targets and seeds, in one run.

Cases: seeds 0.05 rad from the answer; seeds at q = 0; panda (redundant) and position-only
targets (success rates); a stacked trajectory of targets (one call, each row seeded by the
previous answer) against a loop of single calls. Issue 19's targets: near seeds, median within
1.5x the plain loop's; from q = 0, >= 99 of 100 solved, median within 1.5x and 95th percentile
within 10x the plain loop's median.

Run: python benchmarks/bench_ik.py [--poses 100]
"""

import argparse
import time
import warnings

import numpy as np
import pinocchio as pin

import robodyn as rd
from robodyn.bench import environment

warnings.simplefilter("ignore", rd.RobodynWarning)
TOLERANCE = 1e-10
BUDGET = 500


def plain_loop(arm: rd.Manipulator, fid: int, target: pin.SE3, q: np.ndarray) -> np.ndarray | None:
    """Pinocchio's IK example (examples/inverse-kinematics.py) with full steps: q or None."""
    model, data = arm.model, arm.create_data()
    q = arm.joints.to_config(q)
    for _ in range(BUDGET):
        pin.framesForwardKinematics(model, data, q)
        error_pose = target.actInv(data.oMf[fid])
        err = pin.log6(error_pose).vector
        if np.linalg.norm(err) < TOLERANCE:
            return arm.joints.from_config(q)
        J = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL)
        J = pin.Jlog6(error_pose) @ J
        v = -J.T @ np.linalg.solve(J @ J.T + 1e-12 * np.eye(6), err)
        q = pin.integrate(model, q, v)
    return None


def timed(function) -> tuple[float, object]:
    start = time.perf_counter()
    try:
        out = function()
    except rd.InverseKinematicsError:
        out = None
    return (time.perf_counter() - start) * 1e3, out


def percentiles(times: list[float]) -> str:
    a = np.array(times)
    return f"{np.median(a):.3f} | {np.percentile(a, 95):.3f} | {a.max():.2f}"


def compare(arm, fid, frame, targets, seeds, label: str) -> None:
    robodyn_ms, plain_ms, solved_r, solved_p = [], [], 0, 0
    for T, seed in zip(targets, seeds):  # interleaved per target
        ms, q = timed(lambda T=T, seed=seed: arm.inverse_kinematics(T, seed, frame))
        robodyn_ms.append(ms)
        if q is not None and np.abs(arm.frame_pose(q, frame) - T).max() < 1e-8:
            solved_r += 1
        ms, q = timed(lambda T=T, seed=seed: plain_loop(arm, fid, pin.SE3(T), seed))
        if q is not None:
            solved_p += 1
            plain_ms.append(ms)
    ratio = np.median(robodyn_ms) / np.median(plain_ms)
    tail = np.percentile(robodyn_ms, 95) / np.median(plain_ms)
    print(
        f"| {arm.name} {label} | {solved_r}/{len(targets)} | {percentiles(robodyn_ms)} | "
        f"{solved_p}/{len(targets)} | {percentiles(plain_ms)} | {ratio:.2f} | {tail:.1f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=100)
    args = parser.parse_args()
    print(environment())
    print()
    print(
        "| case | robodyn solved | median [ms] | 95th | max | plain loop solved | median | 95th "
        "| max | median ratio | 95th / plain median |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    arm = rd.load("ur5")
    frame = arm.frames[-1]  # the tool
    fid = arm.frame_index(frame)
    rng = np.random.default_rng(1)
    lower, upper = arm.position_limits
    answers = rng.uniform(np.maximum(lower, -np.pi), np.minimum(upper, np.pi), (args.poses, arm.n))
    targets = [arm.frame_pose(q, frame) for q in answers]
    near = answers + rng.uniform(-0.05, 0.05, answers.shape)
    compare(arm, fid, frame, targets, near, "seed 0.05 rad away")
    compare(arm, fid, frame, targets, np.zeros_like(answers), "from q = 0")
    print()
    print("| case | solved | median [ms] | 95th | max |")
    print("|---|---:|---:|---:|---:|")
    for name, position_only in (("panda", False), ("ur5", True), ("panda", True)):
        robot = rd.load(name)
        tool = robot.frames[-1]
        low, high = robot.position_limits
        qs = rng.uniform(np.maximum(low, -np.pi), np.minimum(high, np.pi), (args.poses, robot.n))
        times, solved = [], 0
        for q in qs:
            T = robot.frame_pose(q, tool)
            goal = T[:3, 3] if position_only else T
            ms, out = timed(
                lambda robot=robot, goal=goal, tool=tool: robot.inverse_kinematics(goal, None, tool)
            )
            times.append(ms)
            solved += out is not None
        kind = "position only" if position_only else "pose"
        print(f"| {name} {kind}, default seed | {solved}/{args.poses} | {percentiles(times)} |")
    print()
    seed = np.full(arm.n, 0.3)  # away from q = 0, where ur5's wrist is singular
    path = rd.trajectory.quintic(seed, np.full(arm.n, 0.9), 1.0)
    poses = np.array([arm.frame_pose(path(t)[0], frame) for t in np.linspace(0, 1, 200)])
    start = time.perf_counter()
    q, loop = seed, []
    for T in poses:
        q = arm.inverse_kinematics(T, q)
        loop.append(q)
    single = (time.perf_counter() - start) * 1e3
    start = time.perf_counter()
    stacked = arm.inverse_kinematics(poses, seed, follow=True)
    together = (time.perf_counter() - start) * 1e3
    same = np.abs(stacked - np.array(loop)).max()
    print("| 200 poses along a path (ur5) | loop of single calls [ms] | one stacked call [ms] |")
    print("|---|---:|---:|")
    print(f"| each seeded by the previous (max |dq| {same:.1e}) | {single:.1f} | {together:.1f} |")


if __name__ == "__main__":
    main()
