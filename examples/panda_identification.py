"""Identify the Panda's base parameters from noisy simulated torques; predict fresh ones."""

import numpy as np

import robodyn as rd

arm = rd.load("panda")
rng = np.random.default_rng(0)
lower, upper = arm.position_limits


def samples(count):
    q = rng.uniform(lower, upper, (count, arm.n))
    qd = rng.uniform(-2, 2, (count, arm.n))
    qdd = rng.uniform(-5, 5, (count, arm.n))
    tau = np.array([arm.inverse_dynamics(*s) for s in zip(q, qd, qdd)])
    return q, qd, qdd, tau


q, qd, qdd, tau = samples(400)
result = rd.identify(arm, q, qd, qdd, tau + 0.02 * rng.standard_normal(tau.shape))
print(
    f"{result.rank} identifiable combinations of {len(result.parameters)} parameters, "
    f"condition number {result.condition_number:.3g}, residual {result.residual_rms:.4f} N m"
)
fresh = samples(100)
errors = [arm.regressor(*s) @ result.parameters - t for *s, t in zip(*fresh)]
print(f"RMS torque error on fresh samples: {np.sqrt(np.mean(np.square(errors))):.4f} N m")
