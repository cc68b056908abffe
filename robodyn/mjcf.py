"""MuJoCo models (MJCF files) as robodyn arms.

robodyn reads the document (:mod:`robodyn.mjcf_document`: includes, unnamed bodies and joints
named), writes every pose as MuJoCo reads it (:mod:`robodyn.mjcf_frames`: default classes,
``<frame>`` elements, every orientation kind, the compiler's angle unit and ``eulerseq``) and
gathers the root bodies in one body at the world's origin; Pinocchio's MJCF parser builds from
that rewritten file the kinematic tree and the inertias (given by ``<inertial>`` or computed
from the geoms, as MuJoCo does; :mod:`robodyn.mjcf_inertia` applies ``settotalmass`` and
``inertiagrouprange``), the joints' armature, damping and friction loss, and the visual geoms.
robodyn reads itself, with MuJoCo's rules (default classes, ``childclass``, ``autolimits``):
the joint ranges and whether they are limited, and the effort limits
(:mod:`robodyn.mjcf_actuators`: what the actuators can apply, times ``gear``, clamped by
``actuatorfrcrange``). The model is then written as URDF (:mod:`robodyn.urdf_writer`) and built
as any arm: an MJCF arm is a URDF arm whose :attr:`~robodyn.Manipulator.urdf` robodyn wrote.

Refused: free and ball joints, joints with a ``ref`` (robodyn's q = 0 is the model's pose), and
what MuJoCo refuses (an unknown default class, a range without its ``limited`` flag while
``autolimits`` is off). Warned: joint springs (``stiffness``), ``<equality>`` constraints and
``<tendon>`` elements, a body's ``gravcomp``, ``boundmass`` and ``boundinertia``, which robodyn
does not model, and a ``<option gravity>`` other than rd.load's.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin
from lxml import etree

from robodyn.cpp_messages import captured_stderr, without_source_paths
from robodyn.errors import RobodynWarning, URDFError, user_stacklevel
from robodyn.mjcf_actuators import joint_efforts, limited, numbers_of
from robodyn.mjcf_document import (
    bodies,
    document,
    for_pinocchio,
    name_bodies_and_joints,
    one_root_body,
)
from robodyn.mjcf_frames import explicit_poses, flatten_frames
from robodyn.mjcf_inertia import mass_options, total_mass_scale
from robodyn.urdf_writer import JointLimits, Visual, model_urdf, numbers


@dataclass(frozen=True)
class MJCFArm:
    """An MJCF model as robodyn builds it.

    Attributes:
        urdf: the URDF text written for it.
        joint_names: the joints in the file's (MuJoCo's qpos) order.
        armature: reflected rotor inertia of each of them (MJCF ``armature``), [kg m^2] or [kg].
    """

    urdf: str
    joint_names: tuple[str, ...]
    armature: tuple[float, ...]

    def armature_of(self, names: list[str]) -> tuple[float, ...]:
        """The armature of the joints ``names`` (the built arm's order)."""
        by_name = dict(zip(self.joint_names, self.armature, strict=True))
        return tuple(by_name[name] for name in names)


def is_mjcf(data: bytes) -> bool:
    """Whether ``data`` is an XML document whose root element is ``<mujoco>``."""
    start = data.lstrip()[:4096]
    if not start.startswith(b"<"):
        return False
    try:
        for _, element in etree.iterparse(_Head(start), events=("start",), resolve_entities=False):
            return bool(element.tag == "mujoco")
    except etree.XMLSyntaxError:
        return False
    return False


def read_mjcf(path: Path, data: bytes, gravity: float) -> MJCFArm:
    """The arm of the MJCF file at ``path`` (its bytes ``data``), as URDF.

    Raises:
        URDFError: the file is no MJCF model robodyn can take (saying why).
    """
    source = str(path)
    root = document(data, path, 0)
    xml = _Model(root, source)
    xml.check_classes()
    eulerseq = _last(root.findall("compiler"), "eulerseq", "xyz", lower=False)
    explicit_poses(root, xml.chain, xml.degrees, eulerseq, source)  # before frames go
    flatten_frames(root, xml.degrees, eulerseq, source)
    name_bodies_and_joints(root)
    total = mass_options(root, xml.attribute, source)
    one_root_body(root)
    with for_pinocchio(path, root) as readable:
        model = _pin_model(readable, source)
        visuals = _visuals(model, readable, source)
    scale = total_mass_scale(model, total)
    for i in range(model.njoints):
        inertia = model.inertias[i]
        model.inertias[i] = pin.Inertia(
            scale * inertia.mass, inertia.lever, scale * inertia.inertia
        )
    xml.warn_unmodeled(gravity)
    joints = xml.joints()
    parts = [_part_count(model.joints[j], model.names[j], source) for j in range(1, model.njoints)]
    if sum(parts) != len(joints):
        raise URDFError(
            f"{source}: Pinocchio's MJCF parser made {sum(parts)} joints of the "
            f"{len(joints)} the file declares; robodyn cannot match them",
            element="mujoco",
        )
    efforts = xml.efforts()
    entries: list[list[JointLimits]] = []
    k = 0
    for count in parts:
        entry = []
        for _ in range(count):
            joint = joints[k]
            lower, upper = joint.range if joint.range is not None else (None, None)
            entry.append(
                JointLimits(
                    joint.name,
                    lower,
                    upper,
                    effort=efforts.get(joint.name, 0.0),
                    damping=float(model.damping[k]),
                    friction=float(model.friction[k]),
                )
            )
            k += 1
        entries.append(entry)
    name = root.get("model") or path.stem
    urdf = model_urdf(model, name, entries, visuals=visuals, tool=model.nframes - 1)
    names = tuple(joint.name for joint in joints)
    return MJCFArm(urdf, names, tuple(float(a) for a in model.armature))


@dataclass(frozen=True)
class _Joint:
    name: str
    range: tuple[float, float] | None  # [rad] or [m]; None: unlimited


class _Model:
    """The MJCF document as MuJoCo reads what robodyn needs of it (default classes included)."""

    def __init__(self, root: etree._Element, source: str) -> None:
        self.root, self.source = root, source
        compilers = root.findall("compiler")
        self.degrees = _last(compilers, "angle", "degree") == "degree"
        self.autolimits = _last(compilers, "autolimits", "true") == "true"
        self._defaults: dict[str, etree._Element] = {}
        self._parents: dict[str, str | None] = {}
        if root.find("default") is None:
            root.insert(0, etree.Element("default"))
        for top in root.findall("default"):
            top.set("class", "main")  # Pinocchio's parser knows "main" only when it is named
            self._read_defaults(top, "main", None)

    def _read_defaults(self, element: etree._Element, name: str, parent: str | None) -> None:
        self._defaults[name], self._parents[name] = element, parent
        for child in element.findall("default"):
            self._read_defaults(child, child.get("class", ""), name)

    def check_classes(self) -> None:
        """Refuse, as MuJoCo does, an element of an undeclared default class.

        Raises:
            URDFError: the class, the element and the classes declared.
        """
        for element in self.root.iter():
            if not isinstance(element.tag, str) or element.tag == "default":
                continue
            for key in ("class", "childclass"):
                name = element.get(key)
                if name is not None and name not in self._defaults and name != "main":
                    known = ", ".join(sorted(self._defaults)) or "none"
                    raise URDFError(
                        f"{self.source}: <{element.tag} {key}={name!r}> names no default class "
                        f"(declared: {known}); MuJoCo refuses it too",
                        element=element.tag,
                    )

    def chain(self, element: etree._Element, childclass: str | None = None) -> list[etree._Element]:
        """The default elements of ``element``'s tag that apply to it, most specific first
        (its class, the body's childclass, then "main", each with the classes it nests in;
        an actuator's one default per class whichever shortcut gave it is read elsewhere)."""
        name: str | None = element.get("class") or childclass or "main"
        found = []
        while name is not None:
            default = self._defaults.get(name)
            if default is not None:
                found.extend(default.findall(element.tag))
            name = self._parents.get(name)
        return found

    def attribute(
        self, element: etree._Element, attr: str, childclass: str | None = None
    ) -> str | None:
        """``element``'s attribute, else its default class's (:meth:`chain`)."""
        if attr in element.attrib:
            return str(element.get(attr))
        for default in self.chain(element, childclass):
            if attr in default.attrib:
                return str(default.get(attr))
        return None

    def _floats(
        self, element: etree._Element, attr: str, childclass: str | None = None
    ) -> list[float] | None:
        text = self.attribute(element, attr, childclass)
        return None if text is None else numbers_of(element, attr, self.source, text)

    def joints(self) -> list[_Joint]:
        """The joints in MuJoCo's order (bodies depth first, a body's joints in order).

        Raises:
            URDFError: a free or ball joint, a joint with a ``ref``; warns of springs.
        """
        found: list[_Joint] = []
        worldbody = self.root.find("worldbody")
        if worldbody is None:
            raise URDFError(f"{self.source}: the MJCF model has no <worldbody>", element="mujoco")
        from_geoms = _last(self.root.findall("compiler"), "inertiafromgeom", "auto")
        for body, childclass in bodies(worldbody, None):
            if from_geoms == "true" or (from_geoms == "auto" and body.find("inertial") is None):
                self._check_mesh_inertia(body, childclass)
            joints = [e for e in body if e.tag in ("joint", "freejoint")]
            for k, element in enumerate(joints):
                found.append(self._joint(element, body, k, childclass))
        return found

    def _check_mesh_inertia(self, body: etree._Element, childclass: str | None) -> None:
        """Refuse a body whose inertia MuJoCo computes from geoms that Pinocchio's MJCF parser
        weighs otherwise: a mesh geom (Pinocchio gives it 1 kg, whatever its mass or density)
        or a geom with contype = conaffinity = 0 and a mass (Pinocchio leaves it out)."""
        for geom in body.findall("geom"):
            kind = self.attribute(geom, "type", childclass) or "sphere"
            masses = self._floats(geom, "mass", childclass)
            mass = masses[0] if masses else None
            density = (self._floats(geom, "density", childclass) or [1000.0])[0]
            massless = mass == 0.0 or (mass is None and density == 0.0)
            visual = all(
                (self._floats(geom, key, childclass) or [1.0])[0] == 0.0
                for key in ("contype", "conaffinity")
            )
            if visual and massless:
                continue
            if kind == "mesh" or visual:
                name = body.get("name") or "a body"
                what = (
                    "a mesh geom"
                    if kind == "mesh" and not visual
                    else "a geom with mass and contype = conaffinity = 0"
                )
                raise URDFError(
                    f"{self.source}: body {name!r} takes its inertia from {what} "
                    f"({geom.get('name') or geom.get('mesh') or kind!r}), which Pinocchio's MJCF "
                    "parser weighs otherwise than MuJoCo; expected an <inertial> in the body "
                    '(or, for a visual geom, contype="0" conaffinity="0" mass="0")',
                    element=f"body '{name}'",
                )

    def _joint(
        self, element: etree._Element, body: etree._Element, k: int, childclass: str | None
    ) -> _Joint:
        body_name = body.get("name") or "body"
        name = element.get("name") or f"{body_name}_joint{k}"
        kind = (
            "free"
            if element.tag == "freejoint"
            else self.attribute(element, "type", childclass) or "hinge"
        )
        where = f"joint '{name}'"
        if kind not in ("hinge", "slide"):
            raise URDFError(
                f"{self.source}: {where} is a {kind} joint: robodyn models fixed-base "
                "manipulators of hinge and slide joints",
                element=where,
            )
        ref = (self._floats(element, "ref", childclass) or [0.0])[0]
        if ref != 0.0:
            raise URDFError(
                f"{self.source}: {where} has ref={ref:g}: robodyn's q = 0 is the model's pose; "
                "expected no ref (move the body's pose instead)",
                element=where,
            )
        stiffness = (self._floats(element, "stiffness", childclass) or [0.0])[0]
        if stiffness != 0.0:
            warnings.warn(
                f"{self.source}: {where} has a spring (stiffness={stiffness:g}), which robodyn "
                "does not model: its torque is left out of the dynamics",
                RobodynWarning,
                stacklevel=user_stacklevel(),
            )
        values = self._floats(element, "range", childclass)
        flag = self.attribute(element, "limited", childclass)
        if (
            not limited(flag, self.autolimits, values, f"{self.source}: {where} range")
            or not values
        ):
            return _Joint(name, None)
        if len(values) != 2 or not values[0] < values[1]:
            raise URDFError(
                f"{self.source}: {where} has range {values}: expected two numbers, lower < upper",
                element=where,
            )
        scale = math.pi / 180.0 if kind == "hinge" and self.degrees else 1.0
        return _Joint(name, (values[0] * scale, values[1] * scale))

    def efforts(self) -> dict[str, float]:
        """Largest |generalized force| per joint from its actuators
        (:mod:`robodyn.mjcf_actuators`), clamped to the joint's ``actuatorfrcrange`` (a joint
        absent: none, or its actuators unbounded)."""
        found = joint_efforts(
            self.root, self._defaults, self._parents, self.autolimits, self.source
        )
        worldbody = self.root.find("worldbody")
        for body, childclass in bodies(worldbody, None) if worldbody is not None else ():
            for element in body.findall("joint"):
                name = element.get("name") or ""
                frc = self._floats(element, "actuatorfrcrange", childclass)
                flag = self.attribute(element, "actuatorfrclimited", childclass)
                if limited(
                    flag, self.autolimits, frc, f"{self.source}: joint {name!r} actuatorfrcrange"
                ):
                    assert frc is not None
                    lo, hi = found.get(name, (-math.inf, math.inf))
                    found[name] = (min(max(lo, frc[0]), frc[1]), max(min(hi, frc[1]), frc[0]))
        efforts = {name: max(abs(lo), abs(hi)) for name, (lo, hi) in found.items()}
        return {name: value for name, value in efforts.items() if math.isfinite(value)}

    def warn_unmodeled(self, gravity: float) -> None:
        """Warn of what robodyn leaves out: an ``<option gravity>`` other than rd.load's
        (0, 0, -gravity), ``<equality>`` and ``<tendon>`` elements."""
        for option in self.root.findall("option"):
            text = option.get("gravity")
            if text is None:
                continue
            try:
                given = np.array([float(x) for x in text.split()])
            except ValueError:
                given = np.array([])
            if given.shape != (3,) or not np.allclose(given, [0.0, 0.0, -gravity]):
                warnings.warn(
                    f'{self.source}: <option gravity="{text}"> differs from rd.load\'s '
                    f"gravity (0 0 {-gravity:g}), which robodyn uses (along the world's -z)",
                    RobodynWarning,
                    stacklevel=user_stacklevel(),
                )
        for tag in ("equality", "tendon"):
            element = self.root.find(tag)
            if element is not None and len(element):
                warnings.warn(
                    f"{self.source}: the model's <{tag}> elements are not modeled by robodyn: "
                    "the joints move free of them (lock joints with rd.load(..., locked=) "
                    "where a constraint holds them)",
                    RobodynWarning,
                    stacklevel=user_stacklevel(),
                )


def _last(elements: list[etree._Element], attr: str, default: str, lower: bool = True) -> str:
    values = [e.get(attr) for e in elements if e.get(attr) is not None]
    value = str(values[-1]) if values else default
    return value.lower() if lower else value


def _pin_model(path: Path, source: str) -> pin.Model:
    """Pinocchio's model of the MJCF file.

    Raises:
        URDFError: its parser refuses the file (its reason, without C++ source paths).
    """
    with captured_stderr():
        try:
            return pin.buildModelFromMJCF(str(path))
        except (RuntimeError, ValueError, IndexError) as err:
            reason = without_source_paths(str(err)) or "its MJCF parser rejected the model"
            raise URDFError(
                f"{source}: Pinocchio cannot build the MJCF model: {reason}", element="mujoco"
            ) from err


def _part_count(joint: pin.JointModel, name: str, source: str) -> int:
    short = joint.shortname()
    if short == "JointModelComposite":
        return len(joint.extract().joints)
    if joint.nv != 1:
        raise URDFError(
            f"{source}: joint {name!r} is a {short.removeprefix('JointModel')} joint: robodyn "
            "models fixed-base manipulators of hinge and slide joints",
            element=f"joint '{name}'",
        )
    return 1


def _visuals(model: pin.Model, path: Path, source: str) -> list[Visual]:
    """The visual geoms as URDF shapes (a capsule as a cylinder and two spheres, an ellipsoid
    as the sphere around it; planes left out); none, with a warning, when Pinocchio cannot read
    them (a mesh file missing, say)."""
    try:
        with captured_stderr():
            geometry = pin.buildGeomFromMJCF(model, str(path), pin.GeometryType.VISUAL)
    except (RuntimeError, ValueError, IndexError) as err:
        warnings.warn(
            f"{source}: the viewer will show no geometry: {without_source_paths(str(err))}",
            RobodynWarning,
            stacklevel=user_stacklevel(),
        )
        return []
    visuals = []
    for obj in geometry.geometryObjects:
        rgba = tuple(float(c) for c in obj.meshColor)
        for placement, shape in _shapes(obj):
            visuals.append(Visual(int(obj.parentJoint), obj.placement * placement, shape, rgba))  # type: ignore[arg-type]
    return visuals


def _shapes(obj: pin.GeometryObject) -> list[tuple[pin.SE3, str]]:
    shape = obj.geometry
    kind = type(shape).__name__
    here = pin.SE3.Identity()
    if kind == "Box":
        return [(here, f'<box size="{numbers(2.0 * np.asarray(shape.halfSide))}"/>')]
    if kind == "Sphere":
        return [(here, f'<sphere radius="{numbers([shape.radius])}"/>')]
    if kind == "Ellipsoid":
        return [(here, f'<sphere radius="{numbers([max(shape.radii)])}"/>')]
    if kind in ("Cylinder", "Capsule"):
        body = [
            (
                here,
                f'<cylinder radius="{numbers([shape.radius])}" '
                f'length="{numbers([2.0 * shape.halfLength])}"/>',
            )
        ]
        if kind == "Capsule":
            for end in (-1.0, 1.0):
                cap = pin.SE3(np.eye(3), np.array([0.0, 0.0, end * shape.halfLength]))
                body.append((cap, f'<sphere radius="{numbers([shape.radius])}"/>'))
        return body
    mesh = getattr(obj, "meshPath", "")
    if mesh and Path(mesh).is_file():
        scale = numbers(np.asarray(obj.meshScale, dtype=float))
        return [(here, f'<mesh filename={quoteattr(str(Path(mesh).resolve()))} scale="{scale}"/>')]
    return []  # planes, height fields


class _Head:
    """A file-like view of the start of a document, for lxml's iterparse."""

    def __init__(self, data: bytes) -> None:
        self._data = data

    def read(self, size: int = -1) -> bytes:
        data, self._data = (self._data, b"") if size < 0 else (self._data[:size], self._data[size:])
        return data
