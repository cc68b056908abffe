"""Per-call cost of frame_pose, jacobian and task_space against the raw Pinocchio (+ NumPy)
computation of the same quantities (ur5, panda), interleaved in one run.

Run: python benchmarks/bench_taskspace.py [--robots ur5 panda] [--rounds 15] [--number 5000]
Targets: frame_pose and jacobian within 1.5x of raw; task_space within 1.5x of the raw
Pinocchio + NumPy computation (J, Jdot qd, M^-1, M_y, Jbar, V_y, F_y, G_y).
"""

import argparse
import warnings

import numpy as np
import pinocchio as pin

import robodyn as rd
from robodyn.bench import environment, interleaved

RAW_POSE = "kinematics(model, data, q); placement(model, data, fid).homogeneous"
RAW_JACOBIAN = "jacobian(model, data, q, fid, world)"
RAW_TASK_SPACE = """
J = jacobian(model, data, q, fid, world)
kinematics(model, data, q, qd, zero)
a = classical(model, data, fid, world)
Jd = np.concatenate([a.linear, a.angular])
Minv = minverse(model, data, q)
X = Minv @ J.T
My = np.linalg.inv(J @ X)
Jbar = X @ My
Vy = Jbar.T @ nle(model0, data, q, qd) - My @ Jd
Fy = Jbar.T @ (damping * qd + coulomb * np.sign(qd))
Gy = Jbar.T @ gravity(model, data, q)
"""
CALLS = {
    "frame_pose": ("arm.frame_pose(q)", RAW_POSE),
    "jacobian": ("arm.jacobian(q)", RAW_JACOBIAN),
    "task_space": ("arm.task_space(q, qd)", RAW_TASK_SPACE),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["ur5", "panda"])
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--number", type=int, default=5000)
    args = parser.parse_args()
    print(environment())
    print(f"{args.rounds} interleaved rounds of {args.number} calls; medians; all six axes\n")
    print("| robot | call | robodyn [us] | raw [us] | ratio |")
    print("|---|---|---:|---:|---:|")
    for robot in args.robots:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", rd.RobodynWarning)
            arm = rd.load(robot)
        rng = np.random.default_rng(0)
        lower, upper = arm.position_limits
        q = rng.uniform(np.maximum(lower, -np.pi), np.minimum(upper, np.pi))
        qd = rng.standard_normal(arm.n)
        model = pin.Model(arm.model)
        model0 = pin.Model(model)
        model0.gravity = pin.Motion.Zero()
        namespace = dict(
            arm=arm,
            np=np,
            q=q,
            qd=qd,
            zero=np.zeros(arm.n),
            model=model,
            model0=model0,
            data=model.createData(),
            fid=model.nframes - 1,
            world=pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
            kinematics=pin.forwardKinematics,
            placement=pin.updateFramePlacement,
            jacobian=pin.computeFrameJacobian,
            classical=pin.getFrameClassicalAcceleration,
            minverse=pin.computeMinverse,
            nle=pin.nonLinearEffects,
            gravity=pin.computeGeneralizedGravity,
            damping=arm.damping,
            coulomb=arm.friction,
        )
        for call, (ours, raw) in CALLS.items():
            mine, theirs = interleaved([ours, raw], namespace, args.rounds, args.number)
            print(f"| {robot} | {call} | {mine:.2f} | {theirs:.2f} | {mine / theirs:.2f} |")


if __name__ == "__main__":
    main()
