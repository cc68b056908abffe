"""Simulation: the system protocol, its integrators, :func:`simulate` and :class:`Trajectory`."""

from robodyn.simulation.batch import BatchTrajectory, simulate_batch
from robodyn.simulation.record import Trajectory
from robodyn.simulation.simulate import simulate
from robodyn.simulation.system import ArmSystem, System

__all__ = ["ArmSystem", "BatchTrajectory", "System", "Trajectory", "simulate", "simulate_batch"]
