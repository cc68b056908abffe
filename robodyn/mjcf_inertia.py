"""The compiler's and the bodies' mass options of an MJCF model, as MuJoCo applies them.

Applied exactly: ``inertiagrouprange`` (geoms of other groups give no mass: written with
``mass="0" contype="0" conaffinity="0"``, which Pinocchio weighs as nothing, meshes included)
and ``settotalmass`` (every mass and inertia scaled by one factor: :func:`total_mass_scale`).
Warned, left out: ``boundmass``, ``boundinertia`` (floors on each body's mass and inertia) and
a body's ``gravcomp`` (a force that cancels gravity).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import pinocchio as pin
from lxml import etree

from robodyn.errors import RobodynWarning, URDFError, user_stacklevel
from robodyn.mjcf_document import bodies

Attribute = Callable[[etree._Element, str, "str | None"], "str | None"]


def _number(text: str | None, what: str, source: str, count: int = 1) -> list[float]:
    try:
        values = [float(v) for v in str(text).split()]
    except ValueError:
        values = []
    if len(values) != count:
        raise URDFError(f"{source}: {what}={text!r} is not {count} number(s)", element=what)
    return values


def mass_options(root: etree._Element, attribute: Attribute, source: str) -> float | None:
    """Apply ``inertiagrouprange`` to the document, warn of what robodyn leaves out; the
    ``settotalmass`` (None: not set).

    Raises:
        URDFError: an option that is not a number.
    """
    compilers = root.findall("compiler")

    def last(attr: str) -> str | None:
        values = [c.get(attr) for c in compilers if c.get(attr) is not None]
        return values[-1] if values else None

    groups = last("inertiagrouprange")
    if groups is not None:
        low, high = _number(groups, "<compiler inertiagrouprange>", source, 2)
        worldbody = root.find("worldbody")
        for body, childclass in bodies(worldbody, None) if worldbody is not None else ():
            for geom in body.findall("geom"):
                group = _number(attribute(geom, "group", childclass) or "0", "group", source)[0]
                if not low <= group <= high:  # what Pinocchio's parser weighs as nothing
                    for key in ("mass", "contype", "conaffinity"):
                        geom.set(key, "0")
    for attr in ("boundmass", "boundinertia"):
        text = last(attr)
        if text is not None and _number(text, f"<compiler {attr}>", source)[0] > 0.0:
            warnings.warn(
                f'{source}: <compiler {attr}="{text}">: robodyn leaves it out (MuJoCo raises '
                "each body's smaller mass or inertia to it; robodyn keeps the body's own)",
                RobodynWarning,
                stacklevel=user_stacklevel(),
            )
    for body in root.iter("body"):
        text = body.get("gravcomp")
        if text is not None and _number(text, "gravcomp", source)[0] != 0.0:
            warnings.warn(
                f"{source}: body {body.get('name')!r} has gravcomp={text}: robodyn leaves out "
                "the force that cancels its gravity (G is the full gravity)",
                RobodynWarning,
                stacklevel=user_stacklevel(),
            )
    total = last("settotalmass")
    if total is None:
        return None
    value = _number(total, "<compiler settotalmass>", source)[0]
    return value if value > 0.0 else None


def total_mass_scale(model: pin.Model, total: float | None) -> float:
    """The factor MuJoCo's ``settotalmass`` scales every mass and inertia of ``model`` by (the
    bodies fixed to the world included: Pinocchio puts them on its universe joint)."""
    if total is None:
        return 1.0
    mass = sum(float(model.inertias[i].mass) for i in range(model.njoints))
    return total / mass if mass > 0.0 else 1.0
