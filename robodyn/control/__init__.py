"""Controllers: any callable ``controller(t, q, qd) -> tau``, or a :class:`Controller` with
memory. Joint space (:mod:`~robodyn.control.joint`, :mod:`~robodyn.control.pid`), task space
(:mod:`~robodyn.control.task`), the Slotine-Li family (:mod:`~robodyn.control.passivity`,
:mod:`~robodyn.control.adaptive`, :mod:`~robodyn.control.robust` on
:mod:`~robodyn.control.sliding`) and actuator inputs on plants (:mod:`~robodyn.control.voltage`)."""

from robodyn.control.adaptive import SlotineLi
from robodyn.control.base import Controller
from robodyn.control.demo import CONTROLLERS, demo_controller
from robodyn.control.joint import PD, ComputedTorque, PDGravity
from robodyn.control.passivity import PassivityBased
from robodyn.control.pid import PID
from robodyn.control.robust import Robust
from robodyn.control.task import TaskSpaceComputedTorque, TaskSpacePD
from robodyn.control.voltage import CurrentLoop, Voltage

__all__ = [
    "CONTROLLERS",
    "ComputedTorque",
    "Controller",
    "CurrentLoop",
    "PD",
    "PDGravity",
    "PID",
    "PassivityBased",
    "Robust",
    "SlotineLi",
    "TaskSpaceComputedTorque",
    "TaskSpacePD",
    "Voltage",
    "demo_controller",
]
