"""Seconds per simulated step: ur5 under computed torque at 1 kHz with RK4.

Run: python benchmarks/bench_simulate.py [--seconds 1.0] [--rounds 5]
Needs the benchmark extra: pip install ".[bench]" (MuJoCo).

Rows, interleaved in each round so that all see the same machine state:
- robodyn, control sampled once per step (control_dt = dt): the same law as MuJoCo's row;
- robodyn, control law evaluated at every RK4 stage (control_dt = None, the book's way);
- the raw Pinocchio calls the sampled step makes (one RNEA in the controller, four ABA), alone:
  the floor for any Python RK4 on Pinocchio;
- MuJoCo stepping the same URDF with its RK4 integrator from a Python loop, under the same
  computed-torque law (the same Python object) sampled once per step.
Target: robodyn's sampled step within 1.5x of MuJoCo's. The final states are compared.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np
import pinocchio as pin

import robodyn as rd


def mujoco_model(arm: rd.Manipulator):
    """MuJoCo's model of the arm's URDF: geometry dropped, inertias as given, RK4 at 1 kHz."""
    import mujoco
    from lxml import etree

    root = etree.fromstring(arm.urdf.encode())
    for tag in ("visual", "collision"):
        for element in list(root.iter(tag)):
            element.getparent().remove(element)
    extension = etree.SubElement(root, "mujoco")
    etree.SubElement(
        extension,
        "compiler",
        discardvisual="true",
        inertiafromgeom="false",
        balanceinertia="false",
        fusestatic="false",
    )
    model = mujoco.MjModel.from_xml_string(etree.tostring(root, encoding="unicode"))
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.timestep = 1e-3
    return model


def run_robodyn(arm, controller, seconds, control_dt):
    start = time.perf_counter()
    traj = rd.simulate(
        arm,
        np.zeros(arm.n),
        np.zeros(arm.n),
        seconds,
        dt=1e-3,
        controller=controller,
        control_dt=control_dt,
    )
    return time.perf_counter() - start, traj.q[-1]


def run_raw(arm, controller, seconds):
    """The Pinocchio calls of a sampled RK4 step, without the integrator's arithmetic."""
    model, data = pin.Model(arm.model), None
    data = model.createData()
    q, qd = np.zeros(arm.n), np.zeros(arm.n)
    steps = round(seconds / 1e-3)
    start = time.perf_counter()
    for _ in range(steps):
        tau = pin.rnea(model, data, q, qd, qd)
        for _ in range(4):
            pin.aba(model, data, q, qd, tau)
    return time.perf_counter() - start, None


def run_mujoco(model, controller, seconds):
    import mujoco

    data = mujoco.MjData(model)
    steps = round(seconds / model.opt.timestep)
    start = time.perf_counter()
    for _ in range(steps):
        data.qfrc_applied[:] = controller(data.time, data.qpos.copy(), data.qvel.copy())
        mujoco.mj_step(model, data)
    return time.perf_counter() - start, data.qpos.copy()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="simulated time per run")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    import mujoco

    arm = rd.load("ur5")
    goal = np.array([0.6, -0.5, 0.8, -0.4, 0.5, 0.3])
    reference = rd.trajectory.quintic(np.zeros(6), goal, args.seconds)
    controller = rd.control.ComputedTorque(arm, reference, Kp=100.0, Kv=20.0)
    model = mujoco_model(arm)
    probe = mujoco.MjData(model)
    probe.qpos[:] = goal
    mujoco.mj_forward(model, probe)
    M_mujoco = np.zeros((6, 6))
    mujoco.mj_fullM(model, probe, M_mujoco)  # MuJoCo 4 signature: (model, data, dst)
    steps = round(args.seconds / 1e-3)
    runs = {
        "robodyn, control sampled per step": lambda: run_robodyn(
            arm, controller, args.seconds, 1e-3
        ),
        "robodyn, control at every RK4 stage": lambda: run_robodyn(
            arm, controller, args.seconds, None
        ),
        "raw Pinocchio calls of a step (1 RNEA + 4 ABA)": lambda: run_raw(
            arm, controller, args.seconds
        ),
        "MuJoCo mj_step RK4, control sampled per step": lambda: run_mujoco(
            model, controller, args.seconds
        ),
    }
    times: dict[str, list[float]] = {name: [] for name in runs}
    finals: dict[str, np.ndarray] = {}
    for _ in range(args.rounds):
        for name, run in runs.items():
            seconds, final = run()
            times[name].append(seconds / steps * 1e6)
            if final is not None:
                finals[name] = final
    print(
        f"robodyn {rd.__version__}, pinocchio {pin.__version__}, mujoco {mujoco.__version__}, "
        f"numpy {np.__version__}, Python {platform.python_version()}, {platform.machine()}"
    )
    print(
        f"ur5, computed torque (Kp = 100, Kv = 20) along a {args.seconds:g} s quintic, dt = 1 ms, "
        f"{steps} steps, {args.rounds} interleaved rounds; medians"
    )
    print(f"M(q) agrees with MuJoCo's to {np.abs(M_mujoco - arm.M(goal)).max():.1e}")
    print()
    baseline = statistics.median(times["MuJoCo mj_step RK4, control sampled per step"])
    print("| run | us per step | vs MuJoCo |")
    print("|---|---:|---:|")
    for name, samples in times.items():
        median = statistics.median(samples)
        print(f"| {name} | {median:.1f} | {median / baseline:.2f} |")
    print()
    ours = finals["robodyn, control sampled per step"]
    theirs = finals["MuJoCo mj_step RK4, control sampled per step"]
    print(f"final q, robodyn (sampled): {np.array2string(ours, precision=6)}")
    print(f"final q, MuJoCo:            {np.array2string(theirs, precision=6)}")
    print(
        f"largest difference {np.abs(ours - theirs).max():.2e} rad; goal error robodyn "
        f"{np.abs(ours - goal).max():.2e}, MuJoCo {np.abs(theirs - goal).max():.2e} rad"
    )


def plant_case(rounds: int, seconds: float) -> None:
    """The elbow on two motors with inductance against the same arm with ideal torques: RK4
    at 1 kHz, computed torque (in volts through a current loop on the plant), interleaved."""
    from robodyn.actuators import DCMotor

    arm = rd.arms.elbow()
    motor = DCMotor(Km=0.05, Kb=0.05, R=1.0, L=2e-3, Jm=1e-4, Bm=1e-5, gear=50)
    plant = rd.actuated(arm, [motor, motor])
    reference = rd.trajectory.quintic([0.0, 0.0], [1.0, -0.75], seconds)
    bare_law = rd.control.ComputedTorque(arm, reference, 100.0, 20.0)
    plant_law = rd.control.Voltage(plant, rd.control.ComputedTorque(plant, reference, 100.0, 20.0))
    z0 = plant.holding([0.0, 0.0])[0]
    runs = {
        "elbow, ideal torques": lambda: rd.simulate(
            arm, [0, 0], [0, 0], seconds, 1e-3, bare_law, 1e-3
        ),
        "elbow on two motors with L (x = [q; qd; i])": lambda: rd.simulate(
            plant, [0, 0], [0, 0], seconds, 1e-3, plant_law, 1e-3, actuator_state0=z0
        ),
    }
    times: dict[str, list[float]] = {name: [] for name in runs}
    steps = round(seconds / 1e-3)
    for _ in range(rounds):
        for name, run in runs.items():
            start = time.perf_counter()
            run()
            times[name].append((time.perf_counter() - start) / steps * 1e6)
    baseline = statistics.median(times["elbow, ideal torques"])
    print()
    print(f"plant case: {seconds:g} s at dt = 1 ms, RK4, control sampled per step; medians")
    print()
    print("| run | us per step | vs ideal torques |")
    print("|---|---:|---:|")
    for name, samples in times.items():
        median = statistics.median(samples)
        print(f"| {name} | {median:.1f} | {median / baseline:.2f} |")


if __name__ == "__main__":
    main()
    plant_case(5, 1.0)
