"""ur5 under computed torque as the real arm would run it: the URDF's torque and position limits
and a 14-bit encoder (velocity from encoder differences) at 1 kHz, against the ideal run; and
how the tracking error grows as the encoder coarsens."""

import sys

import numpy as np

import robodyn as rd

arm = rd.load("ur5")
q0, q1 = np.zeros(6), np.array([1.2, -1.5, 1.8, 0.8, 0.6, 0.4])  # rad
fast = rd.trajectory.quintic(q0, q1, 0.45)  # asks up to ~147 N m of the 150 the shoulder has
law = rd.control.ComputedTorque(arm, fast, Kp=100.0, Kv=20.0)
limits = rd.Limits.from_arm(arm)
encoder = rd.Sensor(resolution=2 * np.pi / 2**14)

ideal = rd.simulate(arm, q0, q0, 1.0, controller=law, control_dt=1e-3)
real = rd.simulate(arm, q0, q0, 1.0, controller=law, control_dt=1e-3, limits=limits, sensor=encoder)


def error(traj: rd.Trajectory, reference) -> np.ndarray:
    """Largest |q_d - q| over the joints at every sample, [rad]."""
    return np.abs(np.array([reference(t)[0] for t in traj.t]) - traj.q).max(axis=1)


saturated = (real.tau != real.tau_command).any(axis=1)
print(f"ideal run, largest tracking error: {error(ideal, fast).max():.2e} rad")
print(f"limits and 14-bit encoder, largest tracking error: {error(real, fast).max():.2e} rad")
print(f"saturated samples: {100 * saturated.mean():.1f} % of the run")
print(f"largest applied |tau| / effort: {(np.abs(real.tau) / limits.effort).max():.3f}")
print(f"largest commanded |tau| / effort: {(np.abs(real.tau_command) / limits.effort).max():.3f}")

gentle = rd.trajectory.quintic(q0, q1, 1.0)
tracker = rd.control.ComputedTorque(arm, gentle, Kp=100.0, Kv=20.0)
print("\n| encoder bits | resolution [mrad] | largest error [mrad] | RMS torque ripple [N m] |")
print("|---:|---:|---:|---:|")
smooth = rd.simulate(arm, q0, q0, 1.5, controller=tracker, control_dt=1e-3, limits=limits)
for bits in (20, 18, 16, 14, 12):
    sensor = rd.Sensor(resolution=2 * np.pi / 2**bits)
    traj = rd.simulate(
        arm, q0, q0, 1.5, controller=tracker, control_dt=1e-3, limits=limits, sensor=sensor
    )
    ripple = np.sqrt(np.mean((traj.tau - smooth.tau) ** 2))
    print(
        f"| {bits} | {1e3 * 2 * np.pi / 2**bits:.3g} | {1e3 * error(traj, gentle).max():.3g} | "
        f"{ripple:.3g} |"
    )

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit("the plot needs matplotlib: pip install 'robodyn[viz]'")
fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
axes[0].semilogy(ideal.t, error(ideal, fast), label="ideal")
axes[0].semilogy(real.t, error(real, fast), label="URDF limits, 14-bit encoder")
axes[0].set_ylabel("largest |q_d - q| [rad]")
axes[0].legend()
shoulder = arm.joint_names.index("shoulder_lift_joint")
axes[1].plot(real.t, real.tau_command[:, shoulder], ":", label="commanded")
axes[1].plot(real.t, real.tau[:, shoulder], label="applied")
axes[1].plot(ideal.t, ideal.tau[:, shoulder], "--", label="ideal run")
for sign in (-1, 1):
    axes[1].axhline(sign * limits.effort[shoulder], color="red", linewidth=0.8)
axes[1].set_ylabel("shoulder lift torque [N m]")
axes[1].set_xlabel("t [s]")
axes[1].legend(fontsize="small")
fig.suptitle("ur5, computed torque on a 0.45 s move: ideal against realistic")
fig.tight_layout()
fig.savefig("ur5_realistic.png", dpi=100)
print("wrote ur5_realistic.png")
