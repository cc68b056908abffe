"""The gain flags of ``robodyn simulate`` (--Kp --Ki --Kv --Lambda --Kd --gamma --rho
--boundary-layer) and the law they build: the demonstration law of ``--controller`` with the
given gains in place of its own, and PID (``--controller pid``, which the demo laws lack). The
demo gains that scale with inertia are scaled by diag M(q0), each joint's inertia at the start,
where the run begins and the sampled-gain check (robodyn.control.stability) looks."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from robodyn.checks import refused
from robodyn.control import CONTROLLERS as DEMO_CONTROLLERS
from robodyn.control import (
    PD,
    PID,
    ComputedTorque,
    PassivityBased,
    PDGravity,
    Robust,
    SlotineLi,
    TaskSpaceComputedTorque,
    demo_controller,
)
from robodyn.trajectory import Reference, quintic

#: ``--controller`` choices: the demo laws and PID.
CONTROLLERS = (*DEMO_CONTROLLERS[:3], "pid", *DEMO_CONTROLLERS[3:])

#: Each law's gain flags (their dests).
USES = {
    "computed-torque": ("Kp", "Kv"),
    "task-space": ("Kp", "Kv"),
    "pd": ("Kp", "Kv"),
    "pd-gravity": ("Kp", "Kv"),
    "pid": ("Kp", "Ki", "Kv"),
    "passivity": ("Lambda", "Kd"),
    "slotine-li": ("Lambda", "Kd", "gamma"),
    "robust": ("Lambda", "Kd", "rho", "boundary_layer"),
    "none": (),
}
#: The laws whose demo gains are scaled by each joint's inertia at q0 (built here, not by
#: robodyn.control.demo_controller, which scales them at the goal).
SCALED = ("pd", "pd-gravity", "pid", "passivity", "slotine-li", "robust")
#: How the summary names the passivity family.
NAMES = {
    "passivity": "passivity-based control",
    "slotine-li": "Slotine-Li adaptive control",
    "robust": "robust control",
}
HELP = (
    "Given gains are used as they are (no scaling); a gain not given keeps the demo's: "
    "computed-torque and task-space Kp = 100 1/s^2, Kv = 20 1/s (acceleration gains: "
    "critically damped at 10 rad/s); pd, pd-gravity and pid Kp = 100 diag M(q0), "
    "Ki = 100 diag M(q0), Kv = 20 diag M(q0) (scaled by each joint's inertia at the start "
    "q0, where the run begins and the sampled-gain check looks, so every joint gets the same "
    "bandwidth; N m/rad, N m/(rad s), N m s/rad); passivity, slotine-li and robust "
    "Lambda = 10 1/s, Kd = 20 diag M(q0), gamma = 10, rho = ||G(q1)||, boundary layer "
    "0.1 rad/s. Each gain: one value for every joint or one per joint. A flag the chosen "
    "controller does not use is refused."
)


def add_gain_flags(parser: argparse.ArgumentParser) -> None:
    """The gain flags, in a group whose description says the demo's gains."""
    group = parser.add_argument_group("gains", HELP)

    def gain(flag: str, text: str) -> None:
        group.add_argument(flag, type=float, nargs="+", metavar="K", help=text)

    gain("--Kp", "proportional gain(s) (default: the demo's, see above)")
    gain("--Ki", "with --controller pid: integral gain(s) (default: 100 diag M(q0))")
    gain("--Kv", "derivative gain(s) (default: the demo's, see above)")
    gain("--Lambda", "passivity family: the sliding surface's Lambda [1/s] (default 10)")
    gain("--Kd", "passivity family: the gain on s (default: 20 diag M(q0))")
    gain("--gamma", "slotine-li: the adaptation gain Gamma (default 10)")
    gain("--rho", "robust: the model error bound rho [N m] (default: ||G(q1)||)")
    gain("--boundary-layer", "robust: the boundary layer [rad/s] (default 0.1)")


def given(args: argparse.Namespace) -> dict[str, Any]:
    """The gain flags given: dest -> a scalar (one value) or an array (several)."""
    names = {name for uses in USES.values() for name in uses}
    found = {}
    for name in sorted(names):
        value = getattr(args, name, None)
        if value is not None:
            found[name] = value[0] if len(value) == 1 else np.array(value)
    return found


def build_controller(
    arm: Any, args: argparse.Namespace, q0: Any, q1: Any, period: float | None
) -> tuple[Any, Reference | None, str]:
    """(controller, joint reference or None, description) of ``args.controller``: the demo's
    (robodyn.control.demo_controller) when no gain flag is given and the law's demo gains are
    not scaled by M (computed-torque, task-space, none), else the law built here with the
    given gains and, for those not given, the demo's, scaled by diag M(q0) (:data:`HELP`).

    Raises:
        InputError: a gain flag the controller does not use, or a bad gain (the law's check).
    """
    kind, gains = args.controller, given(args)
    unused = sorted(set(gains) - set(USES[kind]))
    if unused:
        flags = " ".join("--" + name.replace("_", "-") for name in unused)
        uses = " ".join("--" + name.replace("_", "-") for name in USES[kind]) or "no gains"
        raise refused(
            flags.split()[0],
            f"--controller {kind}: {uses}",
            flags,
            f"--controller {kind} does not use {flags}; it takes {uses}",
        )
    if not gains and kind not in SCALED:
        return demo_controller(arm, kind, q0, q1, args.duration, period=period)
    scale = np.diag(arm.M(q0))  # each joint's inertia where the run (and the gain check) starts
    duration = 0.75 * args.duration
    shown = ", ".join(f"{k} = {np.round(v, 6).tolist()}" for k, v in gains.items())
    shown = shown or "the demo gains, scaled by diag M(q0)"
    if kind in ("pd", "pd-gravity", "pid"):
        Kp, Kv = gains.get("Kp", 100.0 * scale), gains.get("Kv", 20.0 * scale)
        if kind == "pd":
            law: Any = PD(Kp, Kv, q1)
        elif kind == "pd-gravity":
            law = PDGravity(arm, Kp, Kv, q1)
        else:
            law = PID(arm, q1, Kp, gains.get("Ki", 100.0 * scale), Kv, period=period)
        return law, None, f"{kind} regulating to q1 ({shown})"
    if kind == "computed-torque":
        reference = quintic(q0, q1, duration)
        law = ComputedTorque(arm, reference, gains.get("Kp", 100.0), gains.get("Kv", 20.0))
        return (
            law,
            reference,
            f"computed torque tracking a quintic to q1 in {duration:g} s ({shown})",
        )
    if kind == "task-space":
        demo, _, what = demo_controller(arm, kind, q0, q1, args.duration, period=period)
        Kp, Kv = gains.get("Kp", 100.0), gains.get("Kv", 20.0)
        law = TaskSpaceComputedTorque(demo.arm, demo.target.reference, Kp, Kv)
        return law, None, f"{what} ({shown})"
    reference = quintic(q0, q1, duration)
    Lambda, Kd = gains.get("Lambda", 10.0), gains.get("Kd", 20.0 * scale)
    if kind == "passivity":
        law = PassivityBased(arm, reference, Lambda, Kd)
    elif kind == "slotine-li":
        law = SlotineLi(arm, reference, Lambda, Kd, gains.get("gamma", 10.0), period=period)
    else:
        rho = gains.get("rho", float(np.linalg.norm(arm.G(q1))))
        law = Robust(
            arm, reference, Lambda, Kd, rho, boundary_layer=gains.get("boundary_layer", 0.1)
        )
    what = NAMES[kind]
    return law, reference, f"{what} tracking a quintic to q1 in {duration:g} s ({shown})"
