"""Numbers in a URDF as urdfdom reads them: finite, of bounded magnitude, in the classic C++
locale's form (no trailing text, no "inf"), so robodyn refuses what Pinocchio's parser would
misread (as 0) instead of loading a different robot."""

from __future__ import annotations

import re

from lxml import etree

from robodyn.errors import URDFError

#: Largest magnitude of a URDF number robodyn accepts ([m], [kg], [kg m^2], ...): beyond it,
#: products in the dynamics could overflow to infinity.
MAX_MAGNITUDE = 1e9
#: A number as urdfdom reads it (C++ istringstream in the classic locale): optional leading
#: white space, ASCII digits, nothing after. Python's float() also reads "1 ", "1_0", "inf" and
#: full-width digits, which urdfdom refuses (and then builds the link with mass 0).
NUMBER = re.compile(r"[ \t\n\v\f\r]*[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?\Z")


def floats(el: etree._Element, attr: str, count: int, where: str, default: str) -> list[float]:
    """Parse ``count`` finite floats of magnitude <= MAX_MAGNITUDE from attribute ``attr``."""
    raw = el.get(attr, default)
    # urdfdom splits vectors at spaces only; a scalar is one number
    tokens = [tok for tok in raw.split(" ") if tok] if count > 1 else [raw]
    values = [float(tok) for tok in tokens] if all(map(NUMBER.match, tokens)) else []
    if len(values) != count or not all(abs(v) <= MAX_MAGNITUDE for v in values):  # NaN fails
        raise URDFError(
            f"{where}: <{el.tag} {attr}={raw!r}> expected {count} finite number"
            f"{'s' if count > 1 else ''} of magnitude <= {MAX_MAGNITUDE:g}",
            element=where,
        )
    return values


def number(el: etree._Element, attr: str, where: str, default: str | None = None) -> float:
    """The one number of attribute ``attr`` (``default`` when absent; None: it is required)."""
    raw = el.get(attr, default)
    if raw is None:
        raise URDFError(f"{where}: <{el.tag}> has no {attr} attribute", element=where)
    return floats(el, attr, 1, where, raw)[0]


def check_origin(parent: etree._Element, where: str) -> None:
    """Check the numbers of ``parent``'s <origin xyz rpy>, if it has one."""
    origin = parent.find("origin")
    if origin is not None:
        floats(origin, "xyz", 3, where, "0 0 0")
        floats(origin, "rpy", 3, where, "0 0 0")
