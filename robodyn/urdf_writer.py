"""URDF text from a Pinocchio model: its kinematic tree (joint placements and axes), the
inertia each joint carries, its frames as fixed links, joint limits and dynamics, and visual
geometry, written so that Pinocchio's URDF parser builds the same model back (numbers in
shortest round-trip form, rotations as URDF roll-pitch-yaw).

:mod:`robodyn.mjcf` writes MuJoCo models this way, so that every arm, whatever file it came
from, is built from one URDF description.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin

from robodyn.urdf import ROBODYN_NAMESPACE

#: Pinocchio's 1-dof joints as (URDF kind, axis in the joint's frame) by short name (an
#: unaligned joint's axis is its own); robodyn.compiled reads them too.
ALIGNED = {
    "JointModelRX": ("revolute", (1.0, 0.0, 0.0)),
    "JointModelRY": ("revolute", (0.0, 1.0, 0.0)),
    "JointModelRZ": ("revolute", (0.0, 0.0, 1.0)),
    "JointModelPX": ("prismatic", (1.0, 0.0, 0.0)),
    "JointModelPY": ("prismatic", (0.0, 1.0, 0.0)),
    "JointModelPZ": ("prismatic", (0.0, 0.0, 1.0)),
    "JointModelRUBX": ("continuous", (1.0, 0.0, 0.0)),
    "JointModelRUBY": ("continuous", (0.0, 1.0, 0.0)),
    "JointModelRUBZ": ("continuous", (0.0, 0.0, 1.0)),
}
UNALIGNED = {
    "JointModelRevoluteUnaligned": "revolute",
    "JointModelPrismaticUnaligned": "prismatic",
    "JointModelRevoluteUnboundedUnaligned": "continuous",
}


@dataclass(frozen=True)
class JointLimits:
    """What a URDF says of one joint besides its place and axis.

    Attributes:
        name: the joint's name.
        lower, upper: position limits, [rad] or [m]; None for a joint without (a revolute one
            is then written ``continuous``).
        effort: largest |torque| or |force|, [N m] or [N]; 0 for none.
        velocity: largest |speed|, [rad/s] or [m/s]; 0 for none.
        damping: viscous friction, [N m s/rad] or [N s/m].
        friction: Coulomb friction, [N m] or [N].
    """

    name: str
    lower: float | None = None
    upper: float | None = None
    effort: float = 0.0
    velocity: float = 0.0
    damping: float = 0.0
    friction: float = 0.0


@dataclass(frozen=True)
class Visual:
    """One visual shape of a link, for the URDF's ``<visual>``.

    Attributes:
        joint: index of the Pinocchio joint whose frame the shape is fixed in (0: the world).
        placement: the shape's pose in that frame.
        geometry: the URDF geometry element, e.g. ``<box size="0.1 0.2 0.3"/>``.
        rgba: its color.
    """

    joint: int
    placement: pin.SE3
    geometry: str
    rgba: tuple[float, float, float, float] = (0.8, 0.8, 0.8, 1.0)


def number(x: float) -> str:
    """``x`` as the shortest text that reads back as the same float."""
    return repr(float(x))


def numbers(values: Sequence[float] | np.ndarray) -> str:
    """Floats separated by spaces, each in shortest round-trip form."""
    return " ".join(number(v) for v in values)


def origin(placement: pin.SE3) -> str:
    """The ``<origin xyz rpy>`` of a pose (URDF's rpy: R = Rz(yaw) Ry(pitch) Rx(roll))."""
    rpy = pin.rpy.matrixToRpy(placement.rotation)
    return f'<origin xyz="{numbers(placement.translation)}" rpy="{numbers(rpy)}"/>'


def model_urdf(
    model: pin.Model,
    name: str,
    joints: Sequence[Sequence[JointLimits]],
    *,
    root: str = "world",
    visuals: Sequence[Visual] = (),
    tool: int | None = None,
) -> str:
    """The URDF of ``model``, a fixed-base tree of 1-dof joints (a composite joint, as
    Pinocchio's MJCF parser makes of a body with several joints, is written as a chain of
    1-dof joints with massless links between them).

    Args:
        model: the Pinocchio model.
        name: the robot's name.
        joints: for each of the model's joints after the universe, the limits of each of its
            1-dof joints (one entry; a composite joint one per part).
        root: the root link's name (the world).
        visuals: shapes to draw, in their joints' frames.
        tool: the index of the model's frame declared the tool (``<robodyn:tool>``); None:
            none declared (the tool is then the built model's last frame).

    Raises:
        ValueError: a joint that is not a 1-dof revolute or prismatic joint, or a composite of
            them; ``joints`` of the wrong length.
    """
    if len(joints) != model.njoints - 1:
        raise ValueError(f"{len(joints)} joint entries for {model.njoints - 1} joints")
    links = _Names()
    links.take(root)
    for entries in joints:  # the joints keep their names: fixed joints get others
        for limits in entries:
            links.take(limits.name, joints=True)
    # joint i's own link: a body frame of joint i at its origin gives its name
    link_of = {0: root}
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint not in link_of:
            if frame.placement.isIdentity(1e-14) and links.free(frame.name):
                link_of[frame.parentJoint] = links.take(frame.name)
    for j in range(1, model.njoints):
        if j not in link_of:
            link_of[j] = links.take(f"{model.names[j]}_link")
    # each link's children, keyed by their frame's index in the model (the order the model's
    # frames and joints come in): (key, child joint's XML for a parent link, the rest)
    children: dict[str, list[tuple[int, Any, str]]] = {}
    first_frame = {f.parentJoint: i for i, f in reversed(list(enumerate(model.frames)))}
    for j in range(1, model.njoints):
        parts = _parts(model.joints[j])
        entries = joints[j - 1]
        if len(entries) != len(parts):
            raise ValueError(
                f"joint {model.names[j]}: {len(entries)} entries for {len(parts)} parts"
            )
        placement, chain, head, previous = model.jointPlacements[j], [], None, None
        for k, ((kind, axis, inner), limits) in enumerate(zip(parts, entries, strict=True)):
            last = k == len(parts) - 1
            child = link_of[j] if last else links.take(f"{limits.name}_link")
            mine = [v for v in visuals if v.joint == j] if last else []
            inertia = model.inertias[j] if last else None
            joint = functools.partial(
                _joint, limits, kind, axis, child=child, placement=placement * inner
            )
            if previous is None:
                head = joint
            else:
                chain.append(joint(previous))
            chain.append(_link(child, inertia, mine))
            previous, placement = child, pin.SE3.Identity()
        children.setdefault(link_of[model.parents[j]], []).append(
            (first_frame.get(j, 0), head, "".join(chain))
        )
    written = set(link_of.values())  # links carrying a frame's own name
    for index, frame in enumerate(model.frames):  # the other frames: fixed links
        if frame.type not in (pin.FrameType.BODY, pin.FrameType.OP_FRAME):
            continue
        j = frame.parentJoint
        if link_of[j] == frame.name or not links.free(frame.name):
            continue
        child = links.take(frame.name)
        written.add(child)
        fixed = functools.partial(
            _fixed, links.take(f"{frame.name}_fixed", joints=True), child, frame.placement
        )
        children.setdefault(link_of[j], []).append(
            (index, fixed, f"  <link name={quoteattr(child)}/>\n")
        )
    parts_of_text = [_link(root, None, [v for v in visuals if v.joint == 0])]
    for parent, kids in children.items():
        kids.sort(key=lambda kid: kid[0])
        for k, (_, joint, rest) in enumerate(kids):
            if len(kids) == 1:
                parts_of_text += [joint(parent), rest]
                continue
            # siblings: Pinocchio's URDF parser takes a link's children in their joints' name
            # order; a fixed branch link per child, named in the model's order, keeps it
            branch = links.take(f"{parent}_branch{k:03d}")
            branch_joint = links.take(f"{parent}_branch{k:03d}_joint", joints=True)
            parts_of_text += [
                _fixed(branch_joint, branch, pin.SE3.Identity(), parent),
                f"  <link name={quoteattr(branch)}/>\n",
                joint(branch),
                rest,
            ]
    text = "".join(parts_of_text)
    if tool is not None:
        frame = model.frames[tool]
        link = frame.name if frame.name in written else link_of[frame.parentJoint]
        text += f"  <robodyn:tool link={quoteattr(link)}/>\n"
    robot = f"<robot name={quoteattr(name)} xmlns:robodyn={quoteattr(ROBODYN_NAMESPACE)}>"
    return f'<?xml version="1.0"?>\n{robot}\n{text}</robot>\n'


def _parts(joint: pin.JointModel) -> list[tuple[str, np.ndarray, pin.SE3]]:
    """(URDF kind, axis, placement before it) of each 1-dof part of ``joint``."""
    short = joint.shortname()
    if short == "JointModelComposite":
        composite = joint.extract()
        parts = []
        for inner, placement in zip(composite.joints, composite.jointPlacements, strict=True):
            ((kind, axis, _),) = _parts(inner)
            parts.append((kind, axis, placement))
        return parts
    if short in ALIGNED:
        kind, aligned = ALIGNED[short]
        return [(kind, np.array(aligned), pin.SE3.Identity())]
    if short in UNALIGNED:
        return [(UNALIGNED[short], np.array(joint.extract().axis, dtype=float), pin.SE3.Identity())]
    raise ValueError(
        f"a {short.removeprefix('JointModel')} joint, not a 1-dof revolute or prismatic one"
    )


def _joint(
    limits: JointLimits,
    kind: str,
    axis: np.ndarray,
    parent: str,
    *,
    child: str,
    placement: pin.SE3,
) -> str:
    bounded = kind != "continuous" and limits.lower is not None and limits.upper is not None
    urdf_kind = "continuous" if kind in ("revolute", "continuous") and not bounded else kind
    limit = f'effort="{number(limits.effort)}" velocity="{number(limits.velocity)}"'
    if bounded:
        limit = f'lower="{number(limits.lower)}" upper="{number(limits.upper)}" ' + limit  # type: ignore[arg-type]
    return (
        f"  <joint name={quoteattr(limits.name)} type={quoteattr(urdf_kind)}>\n"
        f"    <parent link={quoteattr(parent)}/>\n    <child link={quoteattr(child)}/>\n"
        f'    {origin(placement)}\n    <axis xyz="{numbers(axis)}"/>\n'
        f"    <limit {limit}/>\n"
        f'    <dynamics damping="{number(limits.damping)}" friction="{number(limits.friction)}"/>\n'
        "  </joint>\n"
    )


def _fixed(name: str, child: str, placement: pin.SE3, parent: str) -> str:
    return (
        f'  <joint name={quoteattr(name)} type="fixed">\n'
        f"    <parent link={quoteattr(parent)}/>\n    <child link={quoteattr(child)}/>\n"
        f"    {origin(placement)}\n  </joint>\n"
    )


def _link(name: str, inertia: pin.Inertia | None, visuals: Sequence[Visual]) -> str:
    lines = [f"  <link name={quoteattr(name)}>\n"]
    if inertia is not None and inertia.mass > 0.0:
        inertia_c = inertia.inertia  # about the center of mass, in the link's axes
        lines.append(
            "    <inertial>\n"
            f'      <origin xyz="{numbers(inertia.lever)}" rpy="0 0 0"/>\n'
            f'      <mass value="{number(inertia.mass)}"/>\n'
            f'      <inertia ixx="{number(inertia_c[0, 0])}" ixy="{number(inertia_c[0, 1])}" '
            f'ixz="{number(inertia_c[0, 2])}" iyy="{number(inertia_c[1, 1])}" '
            f'iyz="{number(inertia_c[1, 2])}" izz="{number(inertia_c[2, 2])}"/>\n'
            "    </inertial>\n"
        )
    for k, visual in enumerate(visuals):
        lines.append(
            f"    <visual>\n      {origin(visual.placement)}\n"
            f"      <geometry>{visual.geometry}</geometry>\n"
            f"      <material name={quoteattr(f'{name}_{k}')}>"
            f'<color rgba="{numbers(visual.rgba)}"/></material>\n'
            "    </visual>\n"
        )
    lines.append("  </link>\n")
    return "".join(lines)


class _Names:
    """Distinct names for links (and, apart, for joints)."""

    def __init__(self) -> None:
        self._taken: set[str] = set()
        self._joints: set[str] = set()

    def free(self, name: str) -> bool:
        return name not in self._taken

    def take(self, name: str, joints: bool = False) -> str:
        taken = self._joints if joints else self._taken
        candidate, k = name, 1
        while candidate in taken:
            candidate, k = f"{name}_{k}", k + 1
        taken.add(candidate)
        return candidate
