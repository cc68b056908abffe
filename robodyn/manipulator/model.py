"""Pinocchio's model of an arm description: the URDF built by Pinocchio, its parser's errors
in our words, then gravity, joint dynamics and payloads set from the
:class:`~robodyn.description.ArmDescription` (the one place a model is changed, before
anything computes on it)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import pinocchio as pin

from robodyn.checks import check_path, refused
from robodyn.description import ArmDescription
from robodyn.errors import URDFError
from robodyn.frames import find_frame
from robodyn.urdf import ParsedURDF, captured_stderr, parse_urdf, parser_reason


def parsed(urdf: str | bytes | ParsedURDF, source: str, validate_inertia: bool) -> ParsedURDF:
    """The validated URDF of ``urdf`` (text, or already a ParsedURDF)."""
    if isinstance(urdf, ParsedURDF):
        return urdf
    return parse_urdf(urdf, source, validate_inertia=validate_inertia)


def build_model(parsed: ParsedURDF, source: str) -> pin.Model:
    """Pinocchio's fixed-base model of a validated URDF, its parser's errors in our words.

    urdfdom reports some faults (a number it cannot read) on stderr and builds the model
    anyway, with that value zero: any error it prints refuses the model, except about visual
    or collision geometry, which dynamics never use (the viewer reports those).

    Raises:
        URDFError: Pinocchio cannot build it.
    """
    failure: Exception | None = None
    with captured_stderr() as stderr:
        try:
            model = pin.buildModelFromXML(parsed.xml)
        except (RuntimeError, ValueError) as err:
            failure = err
    complaint = parser_reason(stderr.getvalue())
    if failure is None and (not complaint or _geometry_only(complaint)):
        return model
    reason = complaint or "its URDF parser rejected the model"
    message = f"{source}: Pinocchio cannot build robot {parsed.name!r}: {reason}"
    raise URDFError(message, source=source, reason=reason) from failure


def reduce(model: pin.Model, description: ArmDescription) -> pin.Model:
    """``model`` without the description's locked joints, each fixed at its value
    (``pin.buildReducedModel``: the locked joints become fixed frames, their bodies merged into
    the remaining ones; the joints left keep their limits); ``model`` itself when none is.

    Raises:
        InputError: a value outside its joint's position limits.
    """
    if not description.locked:
        return model
    reference = pin.neutral(model)
    ids = []
    for name, value in description.locked:  # names are the description's own check
        jid = model.getJointId(name)
        joint = model.joints[jid]
        i = joint.idx_q
        if joint.nq == 2:  # a continuous joint: its angle as (cos, sin)
            reference[i : i + 2] = np.cos(value), np.sin(value)
        else:
            low, high = float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i])
            if low < high and not low <= value <= high:  # low >= high: no limits (URDF)
                expected = f"within {name!r}'s limits [{low:g}, {high:g}]"
                message = f"locked: {name} = {value:g} is outside its limits [{low:g}, {high:g}]"
                raise refused("locked", expected, f"{value:g}", message)
            reference[i] = value
        ids.append(jid)
    return pin.buildReducedModel(model, sorted(ids), reference)


def check_payload_frames(description: ArmDescription, model: pin.Model) -> None:
    """Refuse a payload whose frame the model lacks or that is welded to the world.

    Raises:
        InputError: such a payload (the message lists the model's frames).
    """
    for payload in description.payloads:  # the fields are the description's own check
        frame = payload.frame
        if frame is not None and find_frame(model, frame) is None:
            message = (
                f"a payload's frame: {description.name} has no frame {frame!r}; valid: "
                f"{', '.join(f.name for f in model.frames)}"
            )
            raise refused("payloads", "frames of the model", repr(frame), message)
        fid = tool_index(model, description) if frame is None else find_frame(model, frame)
        if model.frames[fid].parentJoint == 0:
            got = f"{frame!r} (welded to the world)"
            message = (
                f"a payload's frame {frame!r} is welded to the world: it adds nothing to "
                "the dynamics; expected a frame that moves"
            )
            raise refused("payloads", "a frame that moves", got, message)


def tool_index(model: pin.Model, description: ArmDescription) -> int:
    """The index of the tool frame: the URDF's ``<robodyn:tool link=...>`` (a link of a
    reduced model stays a frame), else the model's last frame."""
    tool = description.urdf.tool
    if tool is not None and model.existFrame(tool, pin.FrameType.BODY):
        return int(model.getFrameId(tool, pin.FrameType.BODY))
    return int(model.nframes - 1)


def configure(model: pin.Model, description: ArmDescription) -> None:
    """Set ``model``'s name, gravity (along the world's -z), armature (on M's diagonal),
    damping, friction and payload inertias from ``description``."""
    model.name = description.name
    model.gravity = pin.Motion(np.array([0.0, 0.0, -description.gravity]), np.zeros(3))
    model.armature = np.array(description.armature, dtype=np.float64)
    model.damping = np.array(description.damping, dtype=np.float64)
    model.friction = np.array(description.friction, dtype=np.float64)
    tool = tool_index(model, description)
    for payload in description.payloads:
        # the tool (None): tool_index; a name is checked by check_payload_frames
        fid = tool if payload.frame is None else find_frame(model, payload.frame)
        frame = model.frames[fid]
        # the point mass, in its joint's axes (frame.placement: frame in its joint's axes)
        com = frame.placement.act(np.array(payload.com, dtype=np.float64))
        inertia = pin.Inertia(payload.mass, com, np.zeros((3, 3)))
        model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + inertia


def _geometry_only(complaint: str) -> bool:
    """True when each of urdfdom's complaints ends in a visual or collision element."""
    ends = [part for part in complaint.split("; ") if part.startswith("Could not parse")]
    return bool(ends) and all(" visual element" in e or " collision element" in e for e in ends)


def package_dirs(value: Any) -> tuple[os.PathLike[str], ...]:
    """The folders ``package://`` URIs resolve against: a sequence of paths, or one path (a
    str or pathlib.Path: one folder, as Pinocchio takes it), each an existing folder (``~``
    expanded, as :mod:`robodyn.packages` reads them; kept as given).

    Raises:
        InputError: anything else, or a path that is no folder (a typo would otherwise show
            only when the viewer looks for a mesh).
    """
    if isinstance(value, (str, os.PathLike)):
        value = (value,)
    if not isinstance(value, (list, tuple)):
        raise refused(
            "package_dirs",
            "a list or tuple of str or pathlib.Path",
            type(value).__name__,
            f"package_dirs must be a list of folders, got {type(value).__name__}",
        )
    folders = tuple(check_path(d, "package_dirs entry") for d in value)
    for folder in folders:
        if not folder.expanduser().is_dir():
            there = "a file" if folder.expanduser().exists() else "nothing"
            message = (
                f"package_dirs: {str(folder)!r} is no folder ({there} there, resolved: "
                f"{folder.expanduser().absolute()}); expected a folder holding ROS packages or "
                "a package's own folder"
            )
            raise refused("package_dirs", "existing folders", repr(str(folder)), message)
    return folders
