"""The mass and inertia of URDF links: physical or refused (positive semi-definite inertia,
principal moments obeying the triangle inequality, masses >= 0; point masses with zero inertia
are fine), every bad link named in one error."""

from __future__ import annotations

import numpy as np
from lxml import etree

from robodyn.errors import InertiaError, URDFError
from robodyn.urdf_numbers import MAX_MAGNITUDE, NUMBER, check_origin, number

#: Tolerances of the inertia checks: relative (URDFs print inertias to a few digits) and
#: absolute, in [kg m^2] (moments below it are rounding noise).
INERTIA_RTOL = 1e-6
INERTIA_ATOL = 1e-9
#: How an InertiaError that only ``validate_inertia`` raises ends.
ESCAPE = "; pass validate_inertia=False to load it anyway"
#: A link's fault: (link, reason, value, escapable by validate_inertia=False).
Fault = tuple[str, str, object, bool]


def inertia_errors(faults: list[Fault], source: str) -> InertiaError:
    """One InertiaError naming every bad link (link, reason, value, escapable)."""
    escapable = all(fault[3] for fault in faults)
    reasons = "; ".join(f"link '{link}': {reason}" for link, reason, _, _ in faults)
    count = f"{len(faults)} links have" if len(faults) > 1 else "a link has"
    error = InertiaError(
        f"{source}: {count} non-physical mass or inertia: {reasons}{ESCAPE if escapable else ''}",
        faults[0][0],
        faults[0][2],
    )
    error.links = [fault[0] for fault in faults]
    error.escapable = escapable
    return error


def check_inertial(inertial: etree._Element, link: str, physical: bool) -> Fault | None:
    """Check one link's <inertial>; returns (link, reason, value, escapable) when its mass or
    inertia is not physical (the caller names every such link at once)."""
    where = f"link '{link}'"
    check_origin(inertial, where)
    mass_el = inertial.find("mass")
    if mass_el is None:
        raise URDFError(f"{where}: <inertial> has no <mass value=...>", element=where)
    raw = mass_el.get("value")
    if raw is None or not NUMBER.match(raw):
        return (
            link,
            f"<mass value={raw!r}> is not a number as URDF parsers read it; expected a "
            "decimal number such as 1.5 or 2e-3, with no trailing space or other text (a "
            "parser would read it as 0)",
            raw,
            False,
        )
    mass = float(raw)
    if not 0.0 <= mass <= MAX_MAGNITUDE:
        return (
            link,
            f"mass {raw!r} is not physical; expected a mass >= 0 [kg] (at most {MAX_MAGNITUDE:g})",
            raw,
            False,
        )
    inertia_el = inertial.find("inertia")
    if inertia_el is None:
        raise URDFError(f"{where}: <inertial> has no <inertia ixx=... izz=...>", element=where)
    ixx, ixy, ixz, iyy, iyz, izz = (
        number(inertia_el, attr, where) for attr in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    )
    if physical:
        inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        try:
            check_inertia(inertia, link)
        except InertiaError as err:
            return link, str(err).removeprefix(f"{where}: ").removesuffix(ESCAPE), inertia, True
    return None


def check_inertia(inertia: np.ndarray, link: str) -> None:
    """Check that a 3x3 rotational inertia [kg m^2] is physical.

    Raises:
        InertiaError: not positive semi-definite, or principal moments breaking the triangle
            inequality (I1 + I2 >= I3), beyond a relative tolerance of ``INERTIA_RTOL``.
    """
    moments = np.linalg.eigvalsh(inertia)  # ascending
    tol = max(INERTIA_RTOL * float(np.abs(moments).max()), INERTIA_ATOL)
    where = f"link '{link}'"
    if moments[0] < -tol:
        raise InertiaError(
            f"{where}: inertia is not positive semi-definite (principal moments "
            f"{_fmt(moments)} kg m^2); expected all >= 0{ESCAPE}",
            link,
            inertia,
        )
    if moments[0] + moments[1] < moments[2] - tol:
        raise InertiaError(
            f"{where}: inertia breaks the triangle inequality (principal moments "
            f"{_fmt(moments)} kg m^2, {moments[0]:.6g} + {moments[1]:.6g} < {moments[2]:.6g}); "
            f"no rigid body has it{ESCAPE}",
            link,
            inertia,
        )


def _fmt(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in values) + "]"
