"""The Lagrange-Euler dynamics of a fixed-base manipulator, on Pinocchio: :class:`Manipulator`.

    tau = M(q) qdd + V(q, qd) + F(qd) + G(q)

Conventions: ``q`` has one entry per joint degree of freedom (n of them), in Pinocchio's joint
order (``joint_names``): an angle in [rad] for revolute and continuous joints (Pinocchio stores
a continuous joint as (cos, sin); robodyn converts), a displacement in [m] for prismatic
joints. Gravity acts along the world's -z axis. Every input is checked (dtype, shape, finite,
norm <= 1e50, beyond which the dynamics would overflow); every output is a fresh array. Every
method taking joint vectors also takes stacked rows (N, n) (robodyn.stacked).

Threads: a Manipulator computes in one ``pinocchio.Data`` of its own, so one arm must not be
called from two threads at once. Loading is thread-safe, and so is one arm per thread (load it
in each, or share the model and call :meth:`Manipulator.create_data` for code that computes on
``arm.model`` directly).

Layout, one concept per file:

- ``arm.py``: :class:`Manipulator`: construction, the description, the variants.
- ``algorithms.py``: the Pinocchio algorithms the methods call, typed.
- ``core.py``: the one owner of the model, its Data, the joint space and the stacked pools.
- ``dynamics.py``: M, V, C, G, F, inverse and forward dynamics; the integrators' kernel.
- ``forms.py``: energies, state-variable and Hamiltonian forms, regressors.
- ``frames.py``: poses, Jacobians, manipulability, task space, inverse kinematics.
- ``model.py``: Pinocchio's model of a description (the URDF built, payloads added).
"""

from robodyn.manipulator.arm import Manipulator
from robodyn.manipulator.dynamics import acceleration_kernel

__all__ = ["Manipulator", "acceleration_kernel"]
