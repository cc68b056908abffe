"""Drive the elbow with two DC motors: computed torque in volts tracks as on the bare arm."""

import numpy as np

import robodyn as rd
from robodyn.actuators import DCMotor

arm = rd.load("elbow")
motor = DCMotor(Km=0.05, Kb=0.05, R=1.0, Jm=1e-4, Bm=1e-5, gear=50)  # SI units, L = 0
plant = rd.actuated(arm, [motor, motor])
reference = rd.trajectory.quintic([0.0, 0.0], [1.0, -0.75], 1.5)

bare = rd.simulate(
    arm, [0, 0], [0, 0], 2.0, controller=rd.control.ComputedTorque(arm, reference, 100, 20)
)
law = rd.control.Voltage(plant, rd.control.ComputedTorque(plant, reference, 100, 20))
driven = rd.simulate(plant, [0, 0], [0, 0], 2.0, controller=law)


def tracking_error(traj):
    return max(np.abs(q - reference(t)[0]).max() for t, q in zip(traj.t, traj.q))


names, currents = plant.motor_currents(driven.qd, driven.actuator_state, driven.u)
print(f"tracking error, bare arm:        {tracking_error(bare):.2e} rad")
print(f"tracking error, motors in volts: {tracking_error(driven):.2e} rad")
print(f"peak voltage {np.abs(driven.u).max():.2f} V, peak currents", end=" ")
print(", ".join(f"{n} {np.abs(c).max():.2f} A" for n, c in zip(names, currents.T)))
print(f"reflected inertia gear^2 Jm = {motor.reflected_inertia:.3f} kg m^2 per joint")
driven.plot("elbow_motors.png", reference, currents=(names, currents))  # a Figure, written
print("wrote elbow_motors.png")
