"""Pinocchio's algorithms that an arm's methods call, typed (its bindings are not): each
returns a fresh float64 array or Pinocchio object."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

crba: Callable[..., Matrix] = pin.crba
non_linear_effects: Callable[..., Vector] = pin.nonLinearEffects
generalized_gravity: Callable[..., Vector] = pin.computeGeneralizedGravity
coriolis_matrix: Callable[..., Matrix] = pin.computeCoriolisMatrix
rnea: Callable[..., Vector] = pin.rnea
aba: Callable[..., Vector] = pin.aba
forward_kinematics: Callable[..., None] = pin.forwardKinematics
frame_placement: Callable[..., Any] = pin.updateFramePlacement
frame_jacobian: Callable[..., Matrix] = pin.computeFrameJacobian
classical_acceleration: Callable[..., Any] = pin.getFrameClassicalAcceleration
#: Jacobians and accelerations in world-aligned axes at the frame's origin
WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
