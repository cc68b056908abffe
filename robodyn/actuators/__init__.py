"""Actuators (the book's section 2.6): DC motors with their electrics, hydraulic cylinders, and
the plant of an arm driven by them."""

from robodyn.actuators.dc_motor import DCMotor
from robodyn.actuators.hydraulic import Hydraulic
from robodyn.actuators.plant import Plant, actuated

__all__ = ["DCMotor", "Hydraulic", "Plant", "actuated"]
