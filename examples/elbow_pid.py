"""Hold the elbow against gravity: PD sags by the static error G / Kp, PID's integral removes it."""

import sys

import numpy as np
from scipy.optimize import fsolve

import robodyn as rd

arm = rd.load("elbow")
goal = np.array([0.4, -0.3])  # rad; gravity pulls both links down
Kp, Ki, Kv = 200.0, 400.0, 40.0  # N m/rad, N m/(rad s), N m s/rad

pd = rd.simulate(arm, goal, [0, 0], 4.0, controller=rd.control.PD(Kp, Kv, goal))
pid_law = rd.control.PID(arm, goal, Kp, Ki, Kv, integral_limit=1.0)
pid = rd.simulate(arm, goal, [0, 0], 4.0, controller=pid_law)
digital = rd.simulate(
    arm, goal, [0, 0], 4.0, controller=rd.control.PID(arm, goal, Kp, Ki, Kv, period=0.005)
)

rest = fsolve(lambda q: Kp * (goal - q) - arm.G(q), goal)  # where PD comes to rest
print(f"PD final error            {np.array2string(goal - pd.q[-1], precision=5)} rad")
print(f"  static balance predicts {np.array2string(goal - rest, precision=5)} rad")
print(f"PID final error           {np.array2string(goal - pid.q[-1], precision=1)} rad")
print(f"  Ki z = {np.array2string(Ki * pid.controller_state[-1], precision=4)} N m")
print(f"  G(goal) = {np.array2string(arm.G(goal), precision=4)} N m")
print(f"PID sampled at 200 Hz     {np.array2string(goal - digital.q[-1], precision=1)} rad")
print(f"PD against the static balance: {np.abs(pd.q[-1] - rest).max():.1e} rad")
print(f"PID largest final error: {np.abs(goal - pid.q[-1]).max():.1e} rad")
print(f"sampled PID largest final error: {np.abs(goal - digital.q[-1]).max():.1e} rad")
print(f"Ki z - G(goal): {np.abs(Ki * pid.controller_state[-1] - arm.G(goal)).max():.1e} N m")

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit("the plot needs matplotlib: pip install 'robodyn[viz]'")
fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
for traj, label, style in ((pd, "PD", "--"), (pid, "PID", "-"), (digital, "PID, 200 Hz", ":")):
    for j, name in enumerate(arm.joint_names):
        axes[0].plot(traj.t, 1e3 * (goal[j] - traj.q[:, j]), style, label=f"{label}, {name}")
axes[0].set_ylabel("error q_ref - q [mrad]")
axes[0].legend(ncol=3, fontsize=7)
for j, name in enumerate(arm.joint_names):
    axes[1].plot(pid.t, pid.controller_state[:, j], label=f"z, {name}")
axes[1].set_ylabel("PID integral z [rad s]")
axes[1].set_xlabel("t [s]")
axes[1].legend(fontsize=7)
fig.suptitle("The elbow holding against gravity")
fig.tight_layout()
fig.savefig("elbow_pid.png", dpi=100)
print("wrote elbow_pid.png")
