"""The effort limits of an MJCF model's joint actuators, read as MuJoCo compiles them.

MuJoCo keeps one actuator default per class, whichever element (``<general>``, ``<motor>``,
``<position>``...) sets it, the last one in the file winning; each shortcut sets the gain,
bias and activation dynamics it stands for. An actuator's force is ``gain * act + bias``
(``act`` the control, or its filtered or integrated state), clamped to ``forcerange`` when
force-limited, and acts on its joint times ``gear``. The bound of a joint's torque is the sum
over its actuators; an actuator whose force the file does not bound (a position servo or a
velocity servo without ``forcerange``: its bias grows with the joint's position or velocity)
leaves its joint without a limit (0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from lxml import etree

from robodyn.errors import URDFError

#: MuJoCo's actuator elements.
ACTUATORS = (
    "general",
    "motor",
    "position",
    "velocity",
    "intvelocity",
    "damper",
    "cylinder",
    "muscle",
    "adhesion",
)

Interval = tuple[float, float]


@dataclass(frozen=True)
class _Spec:
    """An actuator's parameters (mjsActuator's fields robodyn needs), MuJoCo's defaults."""

    gaintype: str = "fixed"
    biastype: str = "none"
    dyntype: str = "none"
    gainprm: tuple[float, ...] = (1.0,) + (0.0,) * 9
    biasprm: tuple[float, ...] = (0.0,) * 10
    gear: tuple[float, ...] = (1.0,) + (0.0,) * 5
    ranges: dict[str, tuple[float, ...]] = field(default_factory=dict)
    limited: dict[str, str] = field(default_factory=dict)


def limited(value: str | None, autolimits: bool, given: list[float] | None, what: str) -> bool:
    """MuJoCo's rule for a range's ``limited`` flag (``what``: e.g. "joint 'j1' range").

    Raises:
        URDFError: "auto" with a range and ``autolimits`` off (MuJoCo refuses it).
    """
    value = value or "auto"
    has_range = given is not None and any(v != 0.0 for v in given)
    if value == "auto" and has_range and not autolimits:
        raise URDFError(
            f"{what} is given without its limited flag, and <compiler autolimits> is false: "
            'MuJoCo refuses this; expected limited="true" or "false" (or autolimits="true")',
            element=what,
        )
    return value == "true" or (value == "auto" and has_range)


def numbers_of(
    element: etree._Element, attr: str, source: str, text: str | None = None
) -> list[float] | None:
    """The numbers of ``element``'s attribute (or of ``text``, its value found elsewhere, a
    default class say); None when there is none.

    Raises:
        URDFError: a value that is not a list of numbers.
    """
    text = element.get(attr) if text is None else text
    if text is None:
        return None
    try:
        return [float(x) for x in text.split()]
    except ValueError:
        raise URDFError(
            f"{source}: <{element.tag} {attr}={text!r}> is not a list of numbers",
            element=element.tag,
        ) from None


def _patch(values: tuple[float, ...], given: list[float] | None) -> tuple[float, ...]:
    if given is None:
        return values
    return tuple(given[: len(values)]) + values[len(given) :]


def _apply(spec: _Spec, element: etree._Element, source: str) -> _Spec:
    """``spec`` after MuJoCo reads ``element`` (an actuator or a default class's element)."""
    get = element.get
    ranges, flags = dict(spec.ranges), dict(spec.limited)
    for key in ("ctrl", "force", "act"):
        values = numbers_of(element, f"{key}range", source)
        if values is not None:
            ranges[key] = tuple(values)
        if get(f"{key}limited") is not None:
            flags[key] = str(get(f"{key}limited"))
    spec = replace(
        spec,
        ranges=ranges,
        limited=flags,
        gear=_patch(spec.gear, numbers_of(element, "gear", source)),
    )
    gain, bias = list(spec.gainprm), list(spec.biasprm)

    def number(attr: str, default: float) -> float:
        values = numbers_of(element, attr, source)
        return values[0] if values else default

    tag = element.tag
    if tag == "general":
        return replace(
            spec,
            gaintype=get("gaintype", spec.gaintype),
            biastype=get("biastype", spec.biastype),
            dyntype=get("dyntype", spec.dyntype),
            gainprm=_patch(spec.gainprm, numbers_of(element, "gainprm", source)),
            biasprm=_patch(spec.biasprm, numbers_of(element, "biasprm", source)),
        )
    if tag == "motor":
        gain[0] = 1.0
        return replace(spec, gaintype="fixed", biastype="none", dyntype="none", gainprm=tuple(gain))
    if tag in ("position", "intvelocity"):
        kp = number("kp", gain[0])
        gain[0], bias[0], bias[1] = kp, 0.0, -kp
        if get("kv") is not None:
            bias[2] = -number("kv", 0.0)
        if get("dampratio") is not None:
            bias[2] = number("dampratio", 0.0)
        dyntype = spec.dyntype if tag == "position" else "integrator"
        if tag == "position" and get("timeconst") is not None:
            dyntype = "filterexact" if number("timeconst", 0.0) > 0 else "none"
        return replace(
            spec,
            gaintype="fixed",
            biastype="affine",
            dyntype=dyntype,
            gainprm=tuple(gain),
            biasprm=tuple(bias),
        )
    if tag == "velocity":
        kv = number("kv", gain[0])
        gain[0], bias[0], bias[1], bias[2] = kv, 0.0, 0.0, -kv
        return replace(
            spec,
            gaintype="fixed",
            biastype="affine",
            dyntype="none",
            gainprm=tuple(gain),
            biasprm=tuple(bias),
        )
    if tag == "damper":
        gain[0], gain[1], gain[2] = 0.0, 0.0, -number("kv", 0.0)
        return replace(
            spec, gaintype="affine", biastype="none", dyntype="none", gainprm=tuple(gain)
        )
    if tag == "cylinder":
        area = number("area", gain[0])
        if get("diameter") is not None:
            area = math.pi / 4.0 * number("diameter", 0.0) ** 2
        gain[0] = area
        return replace(
            spec,
            gaintype="fixed",
            biastype="affine",
            dyntype="filter",
            gainprm=tuple(gain),
            biasprm=_patch(spec.biasprm, numbers_of(element, "bias", source)),
        )
    return replace(spec, gaintype="muscle", biastype="muscle", dyntype="muscle")


def _hull(a: Interval, b: Interval) -> Interval:
    return min(a[0], b[0]), max(a[1], b[1])


def _clamp(a: Interval, b: Interval) -> Interval:
    return min(max(a[0], b[0]), b[1]), max(min(a[1], b[1]), b[0])


def _torque(spec: _Spec, autolimits: bool, where: str) -> Interval:
    """The interval of the generalized force an actuator of ``spec`` applies to its joint."""
    unbounded = (-math.inf, math.inf)

    def bounds(key: str) -> Interval | None:
        values = spec.ranges.get(key)
        given = list(values) if values is not None else None
        if not limited(spec.limited.get(key), autolimits, given, f"{where} {key}range"):
            return None
        assert values is not None and len(values) >= 2  # limited() needs a range
        return float(values[0]), float(values[1])

    ctrl, act_range, force_range = bounds("ctrl"), bounds("act"), bounds("force")
    act: Interval = ctrl or unbounded
    if spec.dyntype in ("filter", "filterexact"):
        act = _hull(act, (0.0, 0.0))  # the activation starts at 0 and follows the control
    elif spec.dyntype != "none":
        act = unbounded
    if spec.dyntype != "none" and act_range is not None:
        act = _clamp(act, act_range)
    force = unbounded
    gain_fixed = spec.gaintype == "fixed" or (
        spec.gaintype == "affine" and spec.gainprm[1] == spec.gainprm[2] == 0.0
    )
    bias_fixed = spec.biastype == "none" or (
        spec.biastype == "affine" and spec.biasprm[1] == spec.biasprm[2] == 0.0
    )
    if gain_fixed and bias_fixed:
        g, b = spec.gainprm[0], spec.biasprm[0] if spec.biastype == "affine" else 0.0
        ends = [b if g == 0.0 else g * a + b for a in act]
        force = (min(ends), max(ends))
    if force_range is not None:
        force = _clamp(force, force_range)
    ends = [spec.gear[0] * f for f in force]
    return min(ends), max(ends)


def joint_efforts(
    root: etree._Element,
    defaults: dict[str, etree._Element],
    parents: dict[str, str | None],
    autolimits: bool,
    source: str,
) -> dict[str, Interval]:
    """The interval of the actuators' generalized force on each joint they drive (joint and
    ``jointinparent`` transmissions), infinite where the file does not bound it.

    Raises:
        URDFError: a range given without its limited flag while autolimits is off.
    """
    cache: dict[str, _Spec] = {}

    def of_class(name: str) -> _Spec:
        if name not in cache:
            parent = parents.get(name)
            spec = of_class(parent) if parent is not None else _Spec()
            default = defaults.get(name)
            for element in default if default is not None else ():
                if element.tag in ACTUATORS:
                    spec = _apply(spec, element, source)
            cache[name] = spec
        return cache[name]

    found: dict[str, Interval] = {}
    for block in root.findall("actuator"):
        for actuator in block:
            joint = actuator.get("joint") or actuator.get("jointinparent")
            if actuator.tag not in ACTUATORS or joint is None:
                continue
            spec = _apply(of_class(actuator.get("class") or "main"), actuator, source)
            name = actuator.get("name")
            where = (
                f"{source}: actuator {name!r}" if name else f"{source}: the actuator of {joint!r}"
            )
            lo, hi = _torque(spec, autolimits, where)
            before = found.get(joint, (0.0, 0.0))
            found[joint] = (before[0] + lo, before[1] + hi)
    return found
