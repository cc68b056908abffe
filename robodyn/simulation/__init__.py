"""Simulation: the system protocol, its integrators, :func:`simulate` and :class:`Trajectory`."""

from robodyn.simulation.batch import simulate_batch
from robodyn.simulation.results import BatchTrajectory, Trajectory
from robodyn.simulation.simulate import simulate
from robodyn.simulation.system import ArmSystem, DrivenSystem, System

__all__ = [
    "ArmSystem",
    "BatchTrajectory",
    "DrivenSystem",
    "System",
    "Trajectory",
    "simulate",
    "simulate_batch",
]
