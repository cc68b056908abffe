"""The one owner of an arm's Pinocchio model and data: the state every method of
:class:`~robodyn.manipulator.Manipulator` computes with (the dynamics, the energies and
state-variable forms, the kinematics), set once from the arm's description.

Threads: an arm computes in one ``pinocchio.Data`` of its own, so one arm must not be called
from two threads at once; :meth:`ArmCore.create_data` gives code that calls Pinocchio itself a
Data of its own. Stacked rows compute in the arm's :class:`~robodyn.stacked.Pools`, made on
first use, never in the arm's Data.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from robodyn.checks import ModelKind
from robodyn.description import ArmDescription
from robodyn.friction import friction_law
from robodyn.joints import JointSpace
from robodyn.manipulator.model import configure, tool_index
from robodyn.stacked import Pools

Vector = NDArray[np.float64]


Arm = TypeVar("Arm", bound="ArmCore")


class ArmCore(ModelKind):
    """An arm's description, model, data and joint space (see the module)."""

    name: str
    n: int
    joint_names: list[str]
    joints: JointSpace
    _description: ArmDescription
    _model: pin.Model
    _model_no_gravity: pin.Model
    _data: pin.Data
    _pools: Pools | None
    _damping: Vector
    _friction: Vector
    _armature: Vector
    _friction_law: Callable[[Vector], Vector] | None
    _tool_id: int
    _frame_ids: dict[str | None, int]

    @classmethod
    def _from_model(cls: type[Arm], description: ArmDescription, model: pin.Model) -> Arm:
        """A new arm of this class that owns ``model`` (Pinocchio's model of ``description``,
        already reduced and checked), set up as __init__ does (for the class's own constructors)."""
        instance = cls.__new__(cls)
        instance._own(description, model)  # its own set-up, as __init__ runs it
        return instance

    def _own(self, description: ArmDescription, model: pin.Model) -> None:
        """Set up this arm from ``description`` and Pinocchio's model of its URDF."""
        configure(model, description)
        self._description = description
        self._armature, self._damping, self._friction = (
            np.array(values, dtype=np.float64)
            for values in (description.armature, description.damping, description.friction)
        )
        for array in (self._armature, self._damping, self._friction):
            array.setflags(write=False)
        self._model = model
        self._data = model.createData()
        # V = nonLinearEffects without gravity: one pass on a zero-gravity twin of the model,
        # computing in the same Data (it fits any model of the same structure).
        self._model_no_gravity = pin.Model(model)
        self._model_no_gravity.gravity = pin.Motion.Zero()
        self._pools = None
        self.name = description.name
        self.n = model.nv
        parsed = description.urdf
        #: The joint coordinates: checks and the q <-> configuration map (robodyn.joints).
        self.joints = JointSpace(
            model, [parsed.joint(j).type for j in list(model.names)[1:]], self.name
        )
        self.joint_names = list(self.joints.names)
        self._friction_law = friction_law(self._damping, self._friction)
        # the checks, bound once (the fast paths read them as attributes)
        self._vector = self.joints.vector
        self._single = self.joints.single
        self._singles = self.joints.singles
        self._single_config = self.joints.single_config
        self._config = self.joints.config
        self._to_config = self.joints.to_config
        self._identity_map = self.joints.identity_map
        # frame=None: the tool, the URDF's <robodyn:tool> or else the model's last frame
        self._tool_id = tool_index(model, description)
        self._frame_ids = {None: self._tool_id}
        self._default_axes: dict[int, list[str]] = {}
        self._rows: dict[tuple[int, Any], tuple[int, ...]] = {}

    @property
    def tool(self) -> str:
        """The name of the tool frame (what ``frame=None`` means): the URDF's
        ``<robodyn:tool link=...>`` (MJCF models: the file's last body or site), else the
        model's last frame."""
        return str(self._model.frames[self._tool_id].name)

    @property
    def description(self) -> ArmDescription:
        """What this arm is built from: URDF, gravity, joint dynamics and payloads
        (immutable; ``Manipulator.from_description(arm.description)`` rebuilds the arm)."""
        return self._description

    @property
    def model(self) -> pin.Model:
        """The ``pinocchio.Model`` behind this arm (for power users; treat it as read-only:
        robodyn keeps a zero-gravity twin of it for V, and variants are built from
        :attr:`description`, never from the model)."""
        return self._model

    @property
    def data(self) -> pin.Data:
        """The arm's own ``pinocchio.Data``, which every method of the arm overwrites: for
        code computing on :attr:`model` in the arm's thread (robodyn's statespace and
        identification); elsewhere use :meth:`create_data`."""
        return self._data

    def create_data(self) -> pin.Data:
        """A new ``pinocchio.Data`` for :attr:`model`, for code that calls Pinocchio itself
        (one per thread; the arm's own methods use a Data of their own)."""
        return self._model.createData()

    @property
    def pools(self) -> Pools:
        """The arm's machinery for stacked rows (robodyn.stacked): ModelPools of its model and
        a Data of their own, made on first use."""
        if self._pools is None:
            self._pools = Pools(self._model)
        return self._pools
