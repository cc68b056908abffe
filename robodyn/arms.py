"""The textbook arms of Lewis, Dawson & Abdallah, ch. 2, as parametric URDFs.

Each function writes a URDF for the given parameters (point masses where the book puts them,
visual geometry sized from the parameters) and loads it as a :class:`Manipulator`. Gravity acts
along the world's -z; the planar arms move in the world's vertical x-z plane.

- ``polar(m, g)``: two-link planar RP arm, q = [theta (rad), r (m)]. A point mass m at radius r;
  theta from the horizontal. P = m g r sin(theta).
- ``elbow(m1, m2, a1, a2, g)``: two-link planar RR arm, q = [theta1, theta2] (rad). Point masses
  m1, m2 at the ends of links a1, a2; theta1 from the horizontal, theta2 relative to link 1.
  P = m1 g a1 sin(theta1) + m2 g (a1 sin(theta1) + a2 sin(theta1 + theta2)).
- ``cylindrical(J, m1, m2, g)``: three-link RPP arm, q = [theta (rad), h (m), r (m)]. A base
  of inertia J about the vertical axis (a uniform disk of radius 0.25 m: its mass 2 J / 0.25^2
  sits on the axis and never enters M, V or G); m1 rides on the vertical joint h; m2 at radius r
  on the radial joint. P = (m1 + m2) g h.

``models/<name>.urdf`` are these generators' output for the default parameters; regenerate them
with ``python -c "import robodyn; robodyn.arms.write_models('models')"``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from lxml import etree

from robodyn.checks import check_path, check_scalar, refused
from robodyn.errors import RobodynError
from robodyn.manipulator import Manipulator
from robodyn.urdf import MAX_MAGNITUDE, ROBODYN_NAMESPACE

#: The textbook arms, by the name ``rd.load`` knows them.
ARM_NAMES = ("cylindrical", "elbow", "polar")

_HALF_PI = repr(math.pi / 2)
_ALONG_X = f"0 {_HALF_PI} 0"  # turns a URDF cylinder (along z) to lie along x
_VERTICAL_PLANE = f"{_HALF_PI} 0 0"  # joint z axis along world -y: x rotates toward world z
_LINK_RADIUS = 0.02  # [m], drawn links
_DISK_RADIUS = 0.25  # [m], the cylindrical arm's base disk
_EFFORT, _VELOCITY = 1000.0, 10.0  # URDF limits; robodyn does not enforce them
_COLORS = {"link": "0.6 0.6 0.65 1", "mass": "0.85 0.3 0.2 1", "base": "0.25 0.25 0.3 1"}


def polar(
    m: float = 1.0,
    g: float = 9.81,
    *,
    damping: float | Sequence[float] = 0.0,
    friction: float | Sequence[float] = 0.0,
) -> Manipulator:
    """The two-link polar (RP) arm, q = [theta (rad), r (m)]; r stays in [0.1, 2] m.

    Args:
        m: the point mass at radius r, [kg], > 0.
        g: gravitational acceleration, [m/s^2], >= 0.
        damping: viscous friction per joint (or one for all), [N m s/rad], [N s/m], >= 0.
        friction: Coulomb friction per joint (or one for all), [N m], [N], >= 0.

    Raises:
        InputError: a parameter out of range.
    """
    return Manipulator(polar_urdf(m, damping=damping, friction=friction), name="polar", gravity=g)


def elbow(
    m1: float = 1.0,
    m2: float = 1.0,
    a1: float = 1.0,
    a2: float = 1.0,
    g: float = 9.81,
    *,
    damping: float | Sequence[float] = 0.0,
    friction: float | Sequence[float] = 0.0,
) -> Manipulator:
    """The two-link planar elbow (RR) arm, q = [theta1, theta2] (rad).

    Args:
        m1, m2: point masses at the ends of links 1 and 2, [kg], > 0.
        a1, a2: link lengths, [m], > 0.
        g: gravitational acceleration, [m/s^2], >= 0.
        damping, friction: viscous [N m s/rad] and Coulomb [N m] friction per joint, >= 0.

    Raises:
        InputError: a parameter out of range.
    """
    text = elbow_urdf(m1, m2, a1, a2, damping=damping, friction=friction)
    return Manipulator(text, name="elbow", gravity=g)


def cylindrical(
    J: float = 1.0,
    m1: float = 1.0,
    m2: float = 1.0,
    g: float = 9.81,
    *,
    damping: float | Sequence[float] = 0.0,
    friction: float | Sequence[float] = 0.0,
) -> Manipulator:
    """The three-link cylindrical (RPP) arm, q = [theta (rad), h (m), r (m)]; h in [0, 2] m,
    r in [0.1, 1.5] m.

    Args:
        J: inertia of the base about the vertical axis, [kg m^2], >= 0.
        m1: mass riding on the vertical joint, [kg], > 0.
        m2: mass at radius r on the radial joint, [kg], > 0.
        g: gravitational acceleration, [m/s^2], >= 0.
        damping, friction: viscous and Coulomb friction per joint, >= 0.

    Raises:
        InputError: a parameter out of range.
    """
    text = cylindrical_urdf(J, m1, m2, damping=damping, friction=friction)
    return Manipulator(text, name="cylindrical", gravity=g)


# --- URDF writers --------------------------------------------------------------------------


def polar_urdf(
    m: float = 1.0,
    *,
    damping: float | Sequence[float] = 0.0,
    friction: float | Sequence[float] = 0.0,
) -> str:
    """URDF text of the polar arm (see :func:`polar`)."""
    m = _parameter(m, "m")
    d, f = _per_joint(damping, "damping", 2), _per_joint(friction, "friction", 2)
    r_min, r_max = 0.1, 2.0
    robot = _robot("polar", f"robodyn.arms.polar(m={m!r})")
    _base(robot)
    arm = _link(robot, "sleeve")
    _visual(arm, "box", size=(0.12, 0.06, 0.06), color="link")
    _joint(
        robot,
        "theta",
        "revolute",
        "base",
        "sleeve",
        rpy=_VERTICAL_PLANE,
        axis="0 0 1",
        limit=(-math.pi, math.pi),
        damping=d[0],
        friction=f[0],
    )
    _radial_slider(robot, "sleeve", "slider", m, (r_min, r_max), d[1], f[1])
    return _text(robot)


def elbow_urdf(
    m1: float = 1.0,
    m2: float = 1.0,
    a1: float = 1.0,
    a2: float = 1.0,
    *,
    damping: float | Sequence[float] = 0.0,
    friction: float | Sequence[float] = 0.0,
) -> str:
    """URDF text of the elbow arm (see :func:`elbow`)."""
    m1, m2 = (_parameter(v, k) for k, v in (("m1", m1), ("m2", m2)))
    a1, a2 = (_parameter(v, k) for k, v in (("a1", a1), ("a2", a2)))
    d, f = _per_joint(damping, "damping", 2), _per_joint(friction, "friction", 2)
    call = f"robodyn.arms.elbow(m1={m1!r}, m2={m2!r}, a1={a1!r}, a2={a2!r})"
    robot = _robot("elbow", call)
    _base(robot)
    for i, (mass, length, parent, xyz, rpy) in enumerate(
        [
            (m1, a1, "base", (0.0, 0.0, 0.0), _VERTICAL_PLANE),
            (m2, a2, "link1", (a1, 0.0, 0.0), None),
        ],
        start=1,
    ):
        link = _link(robot, f"link{i}", mass=mass, com=(length, 0.0, 0.0))
        _visual(
            link,
            "cylinder",
            radius=_LINK_RADIUS,
            length=length,
            xyz=(length / 2, 0, 0),
            rpy=_ALONG_X,
            color="link",
        )
        _visual(link, "sphere", radius=_mass_radius(mass), xyz=(length, 0, 0), color="mass")
        _joint(
            robot,
            f"theta{i}",
            "revolute",
            parent,
            f"link{i}",
            xyz=xyz,
            rpy=rpy,
            axis="0 0 1",
            limit=(-math.pi, math.pi),
            damping=d[i - 1],
            friction=f[i - 1],
        )
    _tool(robot, "link2", (a2, 0.0, 0.0))
    return _text(robot)


def cylindrical_urdf(
    J: float = 1.0,
    m1: float = 1.0,
    m2: float = 1.0,
    *,
    damping: float | Sequence[float] = 0.0,
    friction: float | Sequence[float] = 0.0,
) -> str:
    """URDF text of the cylindrical arm (see :func:`cylindrical`)."""
    J = _parameter(J, "J", strict=False)
    m1, m2 = (_parameter(v, k) for k, v in (("m1", m1), ("m2", m2)))
    d, f = _per_joint(damping, "damping", 3), _per_joint(friction, "friction", 3)
    h_max, r_min, r_max = 2.0, 0.1, 1.5
    robot = _robot("cylindrical", f"robodyn.arms.cylindrical(J={J!r}, m1={m1!r}, m2={m2!r})")
    _base(robot)
    disk_mass = 2.0 * J / _DISK_RADIUS**2  # a uniform disk: J = mass radius^2 / 2
    column = _link(robot, "column", mass=disk_mass, inertia=(J / 2, J / 2, J))
    _visual(column, "cylinder", radius=_DISK_RADIUS, length=0.04, xyz=(0, 0, 0.02), color="base")
    _visual(
        column,
        "cylinder",
        radius=_LINK_RADIUS * 1.5,
        length=h_max,
        xyz=(0, 0, h_max / 2),
        color="link",
    )
    _joint(
        robot,
        "theta",
        "revolute",
        "base",
        "column",
        axis="0 0 1",
        limit=(-math.pi, math.pi),
        damping=d[0],
        friction=f[0],
    )
    carriage = _link(robot, "carriage", mass=m1)
    _visual(carriage, "box", size=(0.12, 0.12, 0.08), color="mass")
    _joint(
        robot,
        "h",
        "prismatic",
        "column",
        "carriage",
        axis="0 0 1",
        limit=(0.0, h_max),
        damping=d[1],
        friction=f[1],
    )
    _radial_slider(robot, "carriage", "arm", m2, (r_min, r_max), d[2], f[2])
    return _text(robot)


_WRITERS: dict[str, Callable[[], str]] = {
    "polar": polar_urdf,
    "elbow": elbow_urdf,
    "cylindrical": cylindrical_urdf,
}


def default_urdf(name: str) -> str:
    """URDF text of textbook arm ``name`` with default parameters (what models/ holds).

    Raises:
        InputError: name is not one of ARM_NAMES.
    """
    if not isinstance(name, str) or name not in _WRITERS:
        raise refused(
            "name",
            " | ".join(ARM_NAMES),
            repr(name)[:40],
            f"default_urdf needs the name of a textbook arm: {', '.join(ARM_NAMES[:-1])} or "
            f"{ARM_NAMES[-1]}, got {name!r:.40}",
        )
    return _WRITERS[name]()


def write_models(directory: str | Path) -> list[Path]:
    """Write ``<name>.urdf`` for every textbook arm with default parameters into ``directory``
    (made if missing); returns the paths written.

    Raises:
        InputError: directory is no path (str or pathlib.Path).
        RobodynError: the folder cannot be made or written.
    """
    directory = check_path(directory, "directory")
    paths = []
    try:
        directory.mkdir(parents=True, exist_ok=True)
        for name in ARM_NAMES:
            path = directory / f"{name}.urdf"
            path.write_text(default_urdf(name), encoding="utf-8")
            paths.append(path)
    except OSError as err:
        raise RobodynError(
            f"cannot write the textbook arms into {str(directory)!r}: {err.strerror or err}"
        ) from err
    return paths


# --- XML helpers ---------------------------------------------------------------------------


def _num(x: float) -> str:
    return repr(float(x))


def _vec(values: Sequence[float]) -> str:
    return " ".join(_num(v) for v in values)


def _per_joint(value: float | Sequence[float], name: str, n: int) -> list[float]:
    values = list(value) if isinstance(value, (list, tuple, np.ndarray)) else [value] * n
    if len(values) != n:
        raise refused(
            name,
            f"1 or {n} entries",
            f"{len(values)} entries",
            f"{name} has {len(values)} entries, expected 1 or {n} (one per joint)",
        )
    return [_parameter(v, f"{name}[{i}]", strict=False) for i, v in enumerate(values)]


def _parameter(value: object, name: str, strict: bool = True) -> float:
    """A parameter written into the URDF: a finite number > 0 (>= 0 unless strict), at most
    the URDF bound MAX_MAGNITUDE."""
    return check_scalar(value, name, minimum=0.0, strict=strict, maximum=MAX_MAGNITUDE)


def _mass_radius(mass: float) -> float:
    """Drawn sphere radius [m] for a point mass [kg]: 8 cm for 1 kg, growing as mass^(1/3)."""
    radius: float = round(0.08 * float(mass) ** (1.0 / 3.0), 4)
    return radius


def _robot(name: str, call: str) -> etree._Element:
    robot = etree.Element("robot", name=name, nsmap={"robodyn": ROBODYN_NAMESPACE})
    robot.append(etree.Comment(f" Generated by {call}; do not edit. "))
    for material, rgba in _COLORS.items():
        etree.SubElement(etree.SubElement(robot, "material", name=material), "color", rgba=rgba)
    return robot


def _base(robot: etree._Element) -> None:
    base = _link(robot, "base")
    _visual(base, "cylinder", radius=0.06, length=0.04, xyz=(0, 0, -0.02), color="base")


def _link(
    robot: etree._Element,
    name: str,
    mass: float | None = None,
    com: Sequence[float] = (0.0, 0.0, 0.0),
    inertia: Sequence[float] = (0.0, 0.0, 0.0),
) -> etree._Element:
    """A link; with a mass, a body of principal inertia (ixx, iyy, izz) about its center ``com``."""
    link = etree.SubElement(robot, "link", name=name)
    if mass is not None:
        inertial = etree.SubElement(link, "inertial")
        etree.SubElement(inertial, "origin", xyz=_vec(com), rpy="0 0 0")
        etree.SubElement(inertial, "mass", value=_num(mass))
        ixx, iyy, izz = inertia
        etree.SubElement(
            inertial,
            "inertia",
            ixx=_num(ixx),
            ixy="0",
            ixz="0",
            iyy=_num(iyy),
            iyz="0",
            izz=_num(izz),
        )
    return link


def _visual(
    link: etree._Element,
    shape: str,
    color: str,
    xyz: Sequence[float] = (0.0, 0.0, 0.0),
    rpy: str | None = None,
    **size: float | Sequence[float],
) -> None:
    visual = etree.SubElement(link, "visual")
    etree.SubElement(visual, "origin", xyz=_vec(xyz), rpy=rpy or "0 0 0")
    geometry = etree.SubElement(visual, "geometry")
    attrs = {k: _num(v) if isinstance(v, (int, float)) else _vec(v) for k, v in size.items()}
    etree.SubElement(geometry, shape, **attrs)
    etree.SubElement(visual, "material", name=color)


def _joint(
    robot: etree._Element,
    name: str,
    jtype: str,
    parent: str,
    child: str,
    axis: str,
    limit: tuple[float, float],
    damping: float,
    friction: float,
    xyz: Sequence[float] = (0.0, 0.0, 0.0),
    rpy: str | None = None,
) -> None:
    joint = etree.SubElement(robot, "joint", name=name, type=jtype)
    etree.SubElement(joint, "parent", link=parent)
    etree.SubElement(joint, "child", link=child)
    etree.SubElement(joint, "origin", xyz=_vec(xyz), rpy=rpy or "0 0 0")
    etree.SubElement(joint, "axis", xyz=axis)
    etree.SubElement(
        joint,
        "limit",
        lower=_num(limit[0]),
        upper=_num(limit[1]),
        effort=_num(_EFFORT),
        velocity=_num(_VELOCITY),
    )
    etree.SubElement(joint, "dynamics", damping=_num(damping), friction=_num(friction))


def _radial_slider(
    robot: etree._Element,
    parent: str,
    child: str,
    mass: float,
    r_range: tuple[float, float],
    damping: float,
    friction: float,
) -> None:
    """Joint ``r``: a point mass on a prismatic joint along the parent's x axis, drawn with a rod
    of length r_max that slides through the parent; the tool frame sits at the mass."""
    r_max = r_range[1]
    slider = _link(robot, child, mass=mass)
    _visual(
        slider,
        "cylinder",
        radius=_LINK_RADIUS,
        length=r_max,
        xyz=(-r_max / 2, 0, 0),
        rpy=_ALONG_X,
        color="link",
    )
    _visual(slider, "sphere", radius=_mass_radius(mass), color="mass")
    _joint(
        robot,
        "r",
        "prismatic",
        parent,
        child,
        axis="1 0 0",
        limit=r_range,
        damping=damping,
        friction=friction,
    )
    # the model ends at r = 0 (M singular): robodyn's simulations stop there
    etree.SubElement(robot, f"{{{ROBODYN_NAMESPACE}}}radius", joint="r")
    _tool(robot, child, (0.0, 0.0, 0.0))


def _tool(robot: etree._Element, parent: str, xyz: Sequence[float]) -> None:
    """A massless ``tool`` frame at the end effector."""
    _link(robot, "tool")
    joint = etree.SubElement(robot, "joint", name="tool_joint", type="fixed")
    etree.SubElement(joint, "parent", link=parent)
    etree.SubElement(joint, "child", link="tool")
    etree.SubElement(joint, "origin", xyz=_vec(xyz), rpy="0 0 0")


def _text(robot: etree._Element) -> str:
    text: bytes = etree.tostring(robot, pretty_print=True, xml_declaration=True, encoding="utf-8")
    return text.decode()
