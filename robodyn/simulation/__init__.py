"""Simulation: the system protocol, its integrators, :func:`simulate` and :class:`Trajectory`."""

from robodyn.simulation.record import Trajectory
from robodyn.simulation.simulate import simulate
from robodyn.simulation.system import ArmSystem, System

__all__ = ["ArmSystem", "System", "Trajectory", "simulate"]
