"""Simulate the elbow arm under computed torque along a quintic; print the tracking error and
write the plot (elbow_computed_torque.png) and the browser page (elbow_computed_torque.html)."""

import numpy as np

import robodyn as rd

arm = rd.load("elbow")
reference = rd.trajectory.quintic(q0=[0.0, 0.0], q1=[1.2, -1.0], duration=1.5)
controller = rd.control.ComputedTorque(arm, reference, Kp=100.0, Kv=20.0)
traj = rd.simulate(arm, [0.0, 0.0], [0.0, 0.0], duration=2.0, controller=controller)

desired = np.array([reference(t)[0] for t in traj.t])
print(f"largest tracking error: {np.abs(traj.q - desired).max():.2e} rad")
traj.plot("elbow_computed_torque.png", reference)  # a matplotlib Figure, written there
print("wrote elbow_computed_torque.png")
print(f"wrote {rd.Viewer(arm, live=False).save_html('elbow_computed_torque.html', traj)}")
