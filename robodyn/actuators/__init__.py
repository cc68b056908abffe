"""Actuators (the book's section 2.6): the :class:`Actuator` protocol, DC motors with their
electrics, hydraulic cylinders, and the plant of an arm driven by any of them."""

from robodyn.actuators.base import Actuator, Inversion
from robodyn.actuators.dc_motor import DCMotor
from robodyn.actuators.hydraulic import Hydraulic
from robodyn.actuators.plant import Plant, actuated

__all__ = ["Actuator", "DCMotor", "Hydraulic", "Inversion", "Plant", "actuated"]
