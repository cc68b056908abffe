"""The frames of a loaded arm: their names and Pinocchio indices, and which of them move.

Frames are the Pinocchio model's frames (one per link and per joint of the URDF, by name);
``frame=None`` is the tool, ``arm.tool``: the URDF's ``<robodyn:tool>`` (MJCF models), else the
model's last frame (the textbook arms' ``tool``, ur5's ``tool0``). A name both a link and a
joint carry means the link's frame.
"""

from __future__ import annotations

import difflib
from typing import TYPE_CHECKING

import pinocchio as pin

from robodyn.checks import refused, shown

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator


def frame_name(arm: Manipulator, fid: int) -> str:
    """The name of the frame of index fid."""
    return str(arm.model.frames[fid].name)


def frame_names(arm: Manipulator) -> list[str]:
    """Names of the model's frames, in Pinocchio's order (``"universe"`` first)."""
    return [str(frame.name) for frame in arm.model.frames]


#: The kinds of frame a name is looked up in, in order: a link's frame before a joint's of the
#: same name (URDFs may name a joint and a link alike).
_KINDS = ("BODY", "OP_FRAME", "FIXED_JOINT", "JOINT", "SENSOR")


def find_frame(model: pin.Model, name: str) -> int | None:
    """The index of ``model``'s frame called ``name`` (a body's before a joint's of the same
    name), or None."""
    for kind in _KINDS:
        frame_type = getattr(pin.FrameType, kind)
        if model.existFrame(name, frame_type):
            return int(model.getFrameId(name, frame_type))
    return None


def frame_id(arm: Manipulator, frame: str | None) -> int:
    """Pinocchio's index of ``frame`` (None: the tool, ``arm.tool``).

    Raises:
        InputError: no frame of that name (the message lists close matches).
    """
    model = arm.model
    if frame is None:
        return arm.frame_index(None)
    found = find_frame(model, frame) if isinstance(frame, str) else None
    if found is not None:
        return found
    names = frame_names(arm)
    close = difflib.get_close_matches(str(frame), names, n=3, cutoff=0.5)
    hint = f"did you mean {', '.join(map(repr, close))}? " if close else ""
    raise refused(
        "frame",
        "a name of arm.frames, or None",
        shown(frame),
        f"{arm.name} has no frame {frame!r}: {hint}arm.frames lists its {len(names)} frames "
        f"(frame=None is the tool, {arm.tool!r})",
    )


def require_moving_frame(arm: Manipulator, fid: int, what: str) -> None:
    """Refuse, for ``what``, the frame of index fid when no joint moves it (it is fixed to the
    base: ``"universe"``, the base link).

    Raises:
        InputError: the frame's parent joint is the universe.
    """
    if arm.model.frames[fid].parentJoint == 0:
        name, tool = frame_name(arm, fid), arm.tool
        raise refused(
            "frame",
            "a frame moved by the joints",
            repr(name),
            f"frame {name!r} of {arm.name} moves with no joint (it is fixed to the base): {what} "
            f"needs a frame that the joints move, e.g. the tool {tool!r}",
        )
