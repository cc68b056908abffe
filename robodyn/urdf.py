"""Read and validate URDF text before Pinocchio sees it: the document and its tree.

The XML is parsed with lxml, with entities, DTDs and network access off. Validation checks what a
dynamics model needs: unique link and joint names, joints naming links that exist, one tree with
one root, supported joint types, finite numbers (:mod:`robodyn.urdf_numbers`), non-negative
masses and physical inertias (:mod:`robodyn.urdf_inertia`). Geometry is not loaded: dynamics
needs no meshes. The names this module once held beside the reading (the inertia check,
Pinocchio's C++ messages, example-robot-data's robots) are re-exported from here.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator
from dataclasses import dataclass

from lxml import etree

from robodyn.cpp_messages import captured_stderr as captured_stderr
from robodyn.cpp_messages import parser_reason as parser_reason
from robodyn.cpp_messages import without_source_paths as without_source_paths
from robodyn.errors import MimicWarning, URDFError, user_stacklevel
from robodyn.example_robots import example_robot_names as example_robot_names
from robodyn.example_robots import example_robot_path as example_robot_path
from robodyn.urdf_inertia import INERTIA_ATOL as INERTIA_ATOL
from robodyn.urdf_inertia import INERTIA_RTOL as INERTIA_RTOL
from robodyn.urdf_inertia import check_inertia as check_inertia
from robodyn.urdf_inertia import check_inertial, inertia_errors
from robodyn.urdf_numbers import MAX_MAGNITUDE as MAX_MAGNITUDE
from robodyn.urdf_numbers import check_origin, floats, number

#: Joint types robodyn models, each with its number of degrees of freedom.
SUPPORTED_JOINT_TYPES = {"revolute": 1, "continuous": 1, "prismatic": 1, "fixed": 0}
#: URDF joint types that exist but make no fixed-base manipulator.
UNSUPPORTED_JOINT_TYPES = ("floating", "planar")
#: Most links and most moving joints robodyn loads. Pinocchio's URDF parser recurses once per
#: link and overflows the C stack (a crash) near 4000 links in a chain; its Data holds a 6 x n
#: matrix per joint (``Data.Fcrb``, the CRBA's force sets), so memory grows with n^3 (measured:
#: 68 MB at n = 100, 0.5 GB at 200, 1.7 GB at 300). robodyn makes one Data per arm (V shares it
#: with the zero-gravity twin model), and one per simulation.
MAX_LINKS = 1000
MAX_JOINTS = 128
#: Namespace of robodyn's own URDF elements, e.g. ``<robodyn:radius joint="r"/>`` (a
#: prismatic joint that is a radius: the model ends where it reaches 0). Other readers ignore
#: them.
ROBODYN_NAMESPACE = "urn:robodyn"

_PARSER = etree.XMLParser(  # and huge_tree=False, lxml's default
    resolve_entities=False, no_network=True, load_dtd=False, remove_comments=True, remove_pis=True
)


@dataclass(frozen=True)
class JointSpec:
    """One URDF joint as robodyn reads it.

    Attributes:
        name: joint name.
        type: one of ``SUPPORTED_JOINT_TYPES``.
        parent, child: link names.
        damping: viscous friction coefficient, [N m s/rad] or [N s/m].
        friction: Coulomb friction torque or force, [N m] or [N].
    """

    name: str
    type: str
    parent: str
    child: str
    damping: float = 0.0
    friction: float = 0.0


@dataclass(frozen=True)
class ParsedURDF:
    """A validated URDF.

    Attributes:
        name: the robot's name (``<robot name=...>``).
        text: the URDF text as given.
        xml: the validated XML re-serialized without comments or DTD, for Pinocchio.
        links: link names in file order.
        joints: joints in file order.
        radius_joints: prismatic joints declared radii by ``<robodyn:radius joint=...>``.
        tool: the link declared the tool by ``<robodyn:tool link=...>`` (robodyn.mjcf writes
            one); None: the tool is the model's last frame.
    """

    name: str
    text: str
    xml: str
    links: tuple[str, ...]
    joints: tuple[JointSpec, ...]
    radius_joints: tuple[str, ...] = ()
    tool: str | None = None

    def joint(self, name: str) -> JointSpec:
        """The joint called ``name``."""
        for joint in self.joints:
            if joint.name == name:
                return joint
        raise URDFError(f"URDF {self.name!r} has no joint {name!r}", element=f"joint '{name}'")


def parse_urdf(
    text: str | bytes, source: str = "URDF text", validate_inertia: bool = True
) -> ParsedURDF:
    """Parse and validate URDF text.

    Args:
        text: the URDF document.
        source: how to name the document in messages, e.g. a file path.
        validate_inertia: check that every moving link's inertia is physical (positive
            semi-definite, triangle inequality). Links welded to the world are never checked:
            their inertia does not enter a fixed-base arm's dynamics. Masses are always checked.

    Raises:
        URDFError: the text is not well-formed XML, not a URDF, or an inconsistent model.
        InertiaError: a link's mass or inertia is not physical.
    """
    if isinstance(text, str):
        data = text.encode("utf-8")
    elif isinstance(text, bytes):
        data = text
        text = data.decode("utf-8", errors="replace")
    else:
        raise URDFError(f"{source}: expected URDF text (str or bytes), got {type(text).__name__}")
    if not data.strip():
        raise URDFError(f"{source} is empty: expected a URDF document (<robot name=...>...)")
    try:
        root = etree.fromstring(data, _PARSER)
    except etree.XMLSyntaxError as err:
        raise URDFError(f"{source} is not well-formed XML: {err}") from err
    docinfo = root.getroottree().docinfo
    if docinfo.internalDTD is not None or any(_entities(root)):
        raise URDFError(
            f"{source} declares or uses XML entities: robodyn reads URDF with entities "
            "disabled; expand them before loading"
        )
    tag = etree.QName(root).localname
    if tag != "robot":
        raise URDFError(f"{source} is not a URDF: expected a <robot> root element, got <{tag}>")
    if any(
        etree.QName(el).namespace and "xacro" in etree.QName(el).namespace for el in root.iter()
    ):
        raise URDFError(f"{source} is a xacro file, not a URDF: run xacro on it first")
    name = root.get("name")
    if not name:
        raise URDFError(f"{source}: <robot> has no name attribute; expected <robot name=...>")

    link_elements = _link_elements(root)
    links = list(link_elements)
    joint_elements = list(root.iterfind("joint"))
    moving = sum(el.get("type") != "fixed" for el in joint_elements)
    if len(links) > MAX_LINKS or moving > MAX_JOINTS:
        raise URDFError(
            f"{source}: robot {name!r} has {len(links)} links and {moving} moving joints; "
            f"robodyn loads at most {MAX_LINKS} links and {MAX_JOINTS} moving joints "
            "(beyond them Pinocchio's parser can crash and its memory grows with the cube "
            "of the joint count)"
        )
    joints = tuple(_read_joint(el, links) for el in joint_elements)
    root_link = _check_tree(links, joints)
    welded = _welded_to(root_link, joints)
    faults = []
    for link, el in link_elements.items():
        inertial = el.find("inertial")
        if inertial is not None:
            fault = check_inertial(inertial, link, physical=validate_inertia and link not in welded)
            if fault is not None:
                faults.append(fault)
    if faults:
        raise inertia_errors(faults, source)
    mimics = [el.get("name") for el in joint_elements if el.find("mimic") is not None]
    if mimics:
        message = (
            f"{source}: joint{'s' if len(mimics) > 1 else ''} {', '.join(map(str, mimics))} "
            f"{'carry' if len(mimics) > 1 else 'carries'} <mimic>, which robodyn ignores: "
            "each is an independent joint of q; fix them with arm.locked({joint: value}) or "
            "rd.load(..., locked=...) (docs/loading.md, Locking joints)"
        )
        mimicking = tuple(str(name) for name in mimics)
        warnings.warn(MimicWarning(message, mimicking), stacklevel=user_stacklevel())
    radius = _radius_joints(root, joints)
    tool = _tool(root, links)
    xml = etree.tostring(root, encoding="unicode")
    return ParsedURDF(
        name=name,
        text=text,
        xml=xml,
        links=tuple(links),
        joints=joints,
        radius_joints=radius,
        tool=tool,
    )


def _tool(root: etree._Element, links: list[str]) -> str | None:
    """The link named by ``<robodyn:tool link=...>``, if any; it must be a link."""
    tools = list(root.iterfind(f"{{{ROBODYN_NAMESPACE}}}tool"))
    if not tools:
        return None
    link = tools[-1].get("link")
    if len(tools) > 1 or link not in links:
        raise URDFError(
            f"<robodyn:tool link={link!r}> must appear once and name a link; links: "
            f"{', '.join(links)}",
            element="robodyn:tool",
        )
    return str(link)


def _radius_joints(root: etree._Element, joints: tuple[JointSpec, ...]) -> tuple[str, ...]:
    """Joints named by ``<robodyn:radius joint=...>``; each must be prismatic."""
    names = []
    kinds = {j.name: j.type for j in joints}
    for el in root.iterfind(f"{{{ROBODYN_NAMESPACE}}}radius"):
        joint = el.get("joint")
        if kinds.get(joint) != "prismatic":
            raise URDFError(
                f"<robodyn:radius joint={joint!r}> must name a prismatic joint; prismatic "
                f"joints: {', '.join(k for k, v in kinds.items() if v == 'prismatic') or 'none'}"
            )
        names.append(str(joint))
    return tuple(names)


def _entities(root: etree._Element) -> Iterator[object]:
    return (node for node in root.iter() if isinstance(node, etree._Entity))


def _link_elements(root: etree._Element) -> dict[str, etree._Element]:
    links: dict[str, etree._Element] = {}
    for el in root.iterfind("link"):
        name = el.get("name")
        if not name:
            raise URDFError("a <link> has no name attribute", element="link")
        if name in links:
            raise URDFError(f"link {name!r} is defined twice", element=f"link '{name}'")
        links[name] = el
    if not links:
        raise URDFError("the URDF defines no <link>: a robot needs at least one")
    return links


def _read_joint(el: etree._Element, links: list[str]) -> JointSpec:
    name = el.get("name")
    if not name:
        raise URDFError("a <joint> has no name attribute", element="joint")
    where = f"joint '{name}'"
    jtype = el.get("type")
    if jtype in UNSUPPORTED_JOINT_TYPES:
        raise URDFError(
            f"{where} is of type {jtype!r}: robodyn models fixed-base manipulators; "
            f"valid joint types are {', '.join(SUPPORTED_JOINT_TYPES)}",
            element=where,
        )
    if jtype not in SUPPORTED_JOINT_TYPES:
        raise URDFError(
            f"{where} has type {jtype!r}; valid joint types are {', '.join(SUPPORTED_JOINT_TYPES)}",
            element=where,
        )
    ends = {}
    for end in ("parent", "child"):
        end_el = el.find(end)
        link = end_el.get("link") if end_el is not None else None
        if not link:
            raise URDFError(f"{where} has no <{end} link=...>", element=where)
        if link not in links:
            raise URDFError(
                f"{where} names {end} link {link!r}, which the URDF does not define; "
                f"links: {', '.join(links)}",
                element=where,
            )
        ends[end] = link
    if ends["parent"] == ends["child"]:
        raise URDFError(f"{where} connects link {ends['child']!r} to itself", element=where)
    check_origin(el, where)
    if jtype != "fixed":
        axis_el = el.find("axis")
        if axis_el is not None:
            axis = floats(axis_el, "xyz", 3, where, "1 0 0")
            if math.hypot(*axis) < 1e-12:
                raise URDFError(f"{where}: axis {axis} has zero length", element=where)
    limit = el.find("limit")
    if jtype in ("revolute", "prismatic"):
        if limit is None:
            raise URDFError(
                f"{where} is {jtype} but has no <limit lower upper effort velocity>", element=where
            )
        lower = number(limit, "lower", where, "0")
        upper = number(limit, "upper", where, "0")
        if lower > upper:
            raise URDFError(
                f"{where}: limit lower={lower:g} is above upper={upper:g}", element=where
            )
    if limit is not None:
        for attr in ("effort", "velocity"):
            if number(limit, attr, where) < 0.0:
                raise URDFError(f"{where}: limit {attr} must be >= 0", element=where)
    damping = friction = 0.0
    dynamics = el.find("dynamics")
    if dynamics is not None:
        damping = number(dynamics, "damping", where, "0")
        friction = number(dynamics, "friction", where, "0")
        if damping < 0.0 or friction < 0.0:
            raise URDFError(
                f"{where}: <dynamics damping={damping:g} friction={friction:g}> must both be "
                ">= 0 (friction dissipates energy)",
                element=where,
            )
    return JointSpec(name, jtype, ends["parent"], ends["child"], damping, friction)


def _check_tree(links: list[str], joints: tuple[JointSpec, ...]) -> str:
    """One root link, every link reached from it exactly once; returns the root link."""
    names = [j.name for j in joints]
    for joint_name in names:
        if names.count(joint_name) > 1:
            raise URDFError(
                f"joint {joint_name!r} is defined twice", element=f"joint '{joint_name}'"
            )
    parent_of: dict[str, str] = {}
    for joint in joints:
        if joint.child in parent_of:
            raise URDFError(
                f"link {joint.child!r} is the child of two joints ({parent_of[joint.child]!r} "
                f"and {joint.name!r}); a URDF is a tree",
                element=f"joint '{joint.name}'",
            )
        parent_of[joint.child] = joint.name
    roots = [link for link in links if link not in parent_of]
    if len(roots) != 1:
        detail = ", ".join(roots) if roots else "none (the joints form a loop)"
        raise URDFError(f"a URDF needs exactly one root link; root links found: {detail}")
    children: dict[str, list[str]] = {}
    for joint in joints:
        children.setdefault(joint.parent, []).append(joint.child)
    seen, stack = set(), [roots[0]]
    while stack:
        link = stack.pop()
        seen.add(link)
        stack.extend(children.get(link, []))
    unreached = [link for link in links if link not in seen]
    if unreached:
        raise URDFError(
            f"links {', '.join(unreached)} are not connected to the root link {roots[0]!r} "
            "(the joints form a loop)"
        )
    return roots[0]


def _welded_to(root_link: str, joints: tuple[JointSpec, ...]) -> set[str]:
    """Links joined to ``root_link`` by fixed joints only (they never move)."""
    welded, grew = {root_link}, True
    while grew:
        grew = False
        for joint in joints:
            if joint.type == "fixed" and joint.parent in welded and joint.child not in welded:
                welded.add(joint.child)
                grew = True
    return welded
