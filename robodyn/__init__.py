"""robodyn: the dynamics of robot manipulators, textbook-faithful, on Pinocchio.

tau = M(q) qdd + V(q, qd) + F(qd) + G(q)
"""

from robodyn import actuators, arms, control, trajectory
from robodyn.actuators import actuated
from robodyn.compiled import Compiled, compile
from robodyn.errors import (
    InertiaError,
    InputError,
    InverseKinematicsError,
    MimicWarning,
    MissingDependencyError,
    PackageNotFoundError,
    RobodynError,
    RobodynWarning,
    SimulationError,
    SingularInertiaError,
    SingularJacobianError,
    UnknownRobotError,
    URDFError,
    VelocityLimitWarning,
)
from robodyn.identification import Identification, identify
from robodyn.limits import Limits
from robodyn.loading import available, from_urdf_string, load
from robodyn.manipulator import Manipulator
from robodyn.properties import PropertyCheck, PropertyReport, check_properties
from robodyn.sensor import Sensor
from robodyn.simulation import BatchTrajectory, Trajectory, simulate, simulate_batch
from robodyn.stacked import set_threads
from robodyn.sweep import module as sweep  # the module robodyn.sweep, callable as its sweep
from robodyn.taskspace import TaskSpace
from robodyn.viz.viewer import Viewer

__version__ = "0.1.0"


def __getattr__(name: str) -> object:
    """``rd.symbolic`` on first use: sympy stays off ``import robodyn``."""
    if name == "symbolic":
        import importlib

        return importlib.import_module("robodyn.symbolic")
    raise AttributeError(f"module 'robodyn' has no attribute {name!r}")


__all__ = [
    "BatchTrajectory",
    "Compiled",
    "Identification",
    "InertiaError",
    "InputError",
    "InverseKinematicsError",
    "Limits",
    "Manipulator",
    "MimicWarning",
    "MissingDependencyError",
    "PackageNotFoundError",
    "PropertyCheck",
    "PropertyReport",
    "RobodynError",
    "RobodynWarning",
    "Sensor",
    "SimulationError",
    "SingularInertiaError",
    "SingularJacobianError",
    "TaskSpace",
    "Trajectory",
    "URDFError",
    "UnknownRobotError",
    "VelocityLimitWarning",
    "Viewer",
    "__version__",
    "actuated",
    "actuators",
    "arms",
    "available",
    "check_properties",
    "compile",
    "control",
    "from_urdf_string",
    "identify",
    "load",
    "set_threads",
    "simulate",
    "simulate_batch",
    "sweep",
    "symbolic",
    "trajectory",
]
