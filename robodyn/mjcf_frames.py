"""MJCF ``<frame>`` elements (MuJoCo 3; MuJoCo writes fused static bodies in them) flattened
for Pinocchio's MJCF parser, which skips what they hold: each child (body, geom, site, camera,
light, inner frame) moves up to the frame's parent, its pose composed with the frame's
(pos' = p_f + R_f p, R' = R_f R; a ``fromto``'s two points transformed) and written as ``pos``
and ``quat``, the frame's ``childclass`` passed on. Orientations are read as MuJoCo reads them:
``quat`` (w x y z), ``axisangle``, ``euler`` (the compiler's ``eulerseq``: lower case rotates
with the frame, upper case about the parent's axes), ``xyaxes``, ``zaxis``, with the
compiler's angle unit.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from lxml import etree
from numpy.typing import NDArray

from robodyn.errors import URDFError

Matrix = NDArray[np.float64]

#: The attributes that say an element's orientation, one at a time.
ORIENTATIONS = ("quat", "axisangle", "euler", "xyaxes", "zaxis")
#: Elements with a pose in their parent body, and whether default classes give them one.
POSED = {
    "body": False,
    "frame": False,
    "inertial": False,
    "geom": True,
    "site": True,
    "camera": True,
}

#: The default elements that apply to an element, most specific first (its class chain).
Chain = Callable[[etree._Element, "str | None"], list[etree._Element]]


def explicit_poses(
    root: etree._Element, chain: Chain, degrees: bool, eulerseq: str, source: str
) -> None:
    """Write every pose in ``<worldbody>`` as an explicit ``pos`` and unit ``quat`` (w x y z),
    read with MuJoCo's rules (the default classes' pos and orientation where the element gives
    none, the compiler's angle unit and ``eulerseq``), and drop the orientations of the default
    classes: Pinocchio's MJCF parser reads a non-unit ``axisangle``, an upper-case (extrinsic)
    ``eulerseq`` and a compiler given after the bodies otherwise than MuJoCo.

    Raises:
        URDFError: a pose that cannot be read (what was expected).
    """
    check_eulerseq(eulerseq, source)
    worldbody = root.find("worldbody")
    if worldbody is not None:
        _explicit(worldbody, None, chain, degrees, eulerseq, source)
    for default in root.iter("default"):
        for element in default:
            if element.tag in POSED:
                for key in ("pos", "fromto", *ORIENTATIONS):
                    element.attrib.pop(key, None)


def _explicit(
    parent: etree._Element,
    childclass: str | None,
    chain: Chain,
    degrees: bool,
    eulerseq: str,
    source: str,
) -> None:
    for element in parent:
        if not isinstance(element.tag, str) or element.tag not in POSED:
            continue
        merged = etree.Element(element.tag, dict(element.attrib))
        if POSED[element.tag]:
            for default in chain(element, childclass):
                for key in ("pos", "fromto"):
                    if key not in merged.attrib and key in default.attrib:
                        merged.set(key, str(default.get(key)))
                if not any(key in merged.attrib for key in ORIENTATIONS):
                    for key in ORIENTATIONS:
                        if key in default.attrib:
                            merged.set(key, str(default.get(key)))
        for key in ("pos", "fromto", *ORIENTATIONS):
            element.attrib.pop(key, None)
        if element.tag == "geom" and "fromto" in merged.attrib:
            element.set("fromto", str(merged.get("fromto")))  # its length too: kept
        else:
            if "fromto" in merged.attrib:  # a site: at the middle, z from "to" to "from"
                ends = _numbers(merged, "fromto", 6, source).reshape(2, 3)
                for key in ORIENTATIONS:
                    merged.attrib.pop(key, None)
                merged.set("pos", " ".join(repr(float(v)) for v in ends.mean(axis=0)))
                merged.set("zaxis", " ".join(repr(float(v)) for v in ends[0] - ends[1]))
            position, rotation = pose(merged, degrees, eulerseq, source)
            element.set("pos", " ".join(repr(float(v)) for v in position))
            element.set("quat", " ".join(repr(float(v)) for v in _matrix_quaternion(rotation)))
        if element.tag in ("body", "frame"):
            _explicit(
                element, element.get("childclass") or childclass, chain, degrees, eulerseq, source
            )


def check_eulerseq(eulerseq: str, source: str) -> None:
    """Refuse a ``<compiler eulerseq>`` MuJoCo refuses.

    Raises:
        URDFError: not three of x, y, z, X, Y, Z.
    """
    if len(eulerseq) != 3 or any(c not in "xyzXYZ" for c in eulerseq):
        raise URDFError(
            f"{source}: <compiler eulerseq={eulerseq!r}>: expected 3 of x, y, z, X, Y, Z",
            element="compiler",
        )


def flatten_frames(root: etree._Element, degrees: bool, eulerseq: str, source: str) -> bool:
    """Replace every ``<frame>`` of ``root`` by its children, their poses composed (innermost
    frames first); True when there was one.

    Raises:
        URDFError: a pose that cannot be read (what was expected).
    """
    check_eulerseq(eulerseq, source)
    frames = [f for f in root.iter("frame") if f.getparent() is not None]
    for frame in reversed(frames):  # document order reversed: inner frames first
        parent = frame.getparent()
        assert parent is not None
        position, rotation = pose(frame, degrees, eulerseq, source)
        index = parent.index(frame)
        for offset, child in enumerate(list(frame)):
            _compose(child, position, rotation, degrees, eulerseq, source)
            childclass = frame.get("childclass")
            key = "childclass" if child.tag in ("body", "frame") else "class"
            if childclass is not None and child.get(key) is None:
                child.set(key, childclass)
            parent.insert(index + offset, child)
        parent.remove(frame)
    return bool(frames)


def pose(
    element: etree._Element, degrees: bool, eulerseq: str, source: str
) -> tuple[Matrix, Matrix]:
    """(position (3,), rotation (3, 3)) of ``element`` in its parent's frame."""
    position = _numbers(element, "pos", 3, source, default=(0.0, 0.0, 0.0))
    given = [key for key in ORIENTATIONS if key in element.attrib]
    if len(given) > 1:
        raise URDFError(
            f"{source}: <{element.tag}> gives {' and '.join(given)}; MuJoCo takes one "
            "orientation per element",
            element=element.tag,
        )
    kind = given[0] if given else "quat"
    if kind == "quat":
        w, x, y, z = _numbers(element, "quat", 4, source, default=(1.0, 0.0, 0.0, 0.0))
        return position, _quaternion_matrix(np.array([w, x, y, z]), element, source)
    scale = math.pi / 180.0 if degrees else 1.0
    if kind == "axisangle":
        x, y, z, angle = _numbers(element, "axisangle", 4, source)
        return position, _axis_angle(np.array([x, y, z]), angle * scale, element, source)
    if kind == "euler":
        angles = _numbers(element, "euler", 3, source) * scale
        rotation = np.eye(3)
        for letter, angle in zip(eulerseq, angles, strict=True):
            turn = _axis_angle(np.eye(3)["xyz".index(letter.lower())], angle, element, source)
            rotation = rotation @ turn if letter.islower() else turn @ rotation
        return position, rotation
    if kind == "xyaxes":
        values = _numbers(element, "xyaxes", 6, source)
        x_axis = _unit(values[:3], element, source)
        y_axis = values[3:] - (values[3:] @ x_axis) * x_axis
        y_axis = _unit(y_axis, element, source)
        return position, np.column_stack([x_axis, y_axis, np.cross(x_axis, y_axis)])
    z_axis = _unit(_numbers(element, "zaxis", 3, source), element, source)
    axis = np.cross([0.0, 0.0, 1.0], z_axis)
    angle = math.atan2(float(np.linalg.norm(axis)), float(z_axis[2]))
    if np.linalg.norm(axis) < 1e-12:  # along +z or -z
        return position, np.eye(3) if z_axis[2] > 0 else np.diag([1.0, -1.0, -1.0])
    return position, _axis_angle(axis, angle, element, source)


def _compose(
    child: etree._Element,
    position: Matrix,
    rotation: Matrix,
    degrees: bool,
    eulerseq: str,
    source: str,
) -> None:
    """Write ``child``'s pose in the frame's parent (the frame's pose given)."""
    if not isinstance(child.tag, str):
        return
    if "fromto" in child.attrib:
        ends = _numbers(child, "fromto", 6, source).reshape(2, 3)
        moved = ends @ rotation.T + position
        child.set("fromto", " ".join(repr(float(v)) for v in moved.ravel()))
        return
    p, R = pose(child, degrees, eulerseq, source)
    for key in ORIENTATIONS:
        child.attrib.pop(key, None)
    child.set("pos", " ".join(repr(float(v)) for v in position + rotation @ p))
    child.set("quat", " ".join(repr(float(v)) for v in _matrix_quaternion(rotation @ R)))


def _numbers(
    element: etree._Element,
    attr: str,
    count: int,
    source: str,
    default: tuple[float, ...] | None = None,
) -> Matrix:
    text = element.get(attr)
    if text is None and default is not None:
        return np.array(default, dtype=float)
    try:
        values = np.array([float(v) for v in str(text).split()], dtype=float)
    except ValueError:
        values = np.array([])
    if values.shape != (count,) or not np.isfinite(values).all():
        raise URDFError(
            f"{source}: <{element.tag} {attr}={text!r}> is not {count} finite numbers",
            element=element.tag,
        )
    return values


def _unit(vector: Matrix, element: etree._Element, source: str) -> Matrix:
    norm = float(np.linalg.norm(vector))
    if norm < 1e-12:
        raise URDFError(
            f"{source}: <{element.tag}> has a zero-length axis in its orientation",
            element=element.tag,
        )
    return vector / norm


def _axis_angle(axis: Matrix, angle: float, element: etree._Element, source: str) -> Matrix:
    """Rodrigues' rotation by ``angle`` [rad] about ``axis``."""
    k = _unit(np.asarray(axis, dtype=float), element, source)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    rotation: Matrix = np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K
    return rotation


def _quaternion_matrix(q: Matrix, element: etree._Element, source: str) -> Matrix:
    w, x, y, z = _unit(q, element, source)
    matrix: Matrix = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    return matrix


def _matrix_quaternion(R: Matrix) -> Matrix:
    """(w, x, y, z) of a rotation matrix (Shepperd's method: the largest of the four first)."""
    trace = float(np.trace(R))
    candidates = [trace, R[0, 0], R[1, 1], R[2, 2]]
    i = int(np.argmax(candidates))
    if i == 0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif i == 1:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif i == 2:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    return np.array(q)
