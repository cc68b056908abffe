"""Compiled runs (issue 25, a first slice): the RK4 step loop of ``rd.simulate(...,
compiled=True)`` as generated code, between the one core's front (argument checks) and its
recorder, for what compiles so far: a bare arm, no controller or rd.control.PD, PDGravity or
ComputedTorque holding a set point, continuous control, no limits, sensor or disturbance.

The step (the law at every RK4 stage, the articulated-body dynamics) is one CasADi function of
the state and the law's parameters (gains and set point: inputs, not constants, so one compile
serves every gain), accumulated over :data:`CHUNK` steps per call and compiled once
(:mod:`robodyn.compiled.cache`). It returns what the Python loop records: the states at the
samples, the input and the state derivative at each sample.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from robodyn.compiled.cache import compiled
from robodyn.compiled.expressions import aba, rnea, tree
from robodyn.errors import RobodynError
from robodyn.optional import require
from robodyn.simulation.integrators import rk4_step

Array = NDArray[np.float64]

#: Steps per call of the generated loop (the duration is no input of the code).
CHUNK = 256
#: What compiles so far, for the refusal's message.
COMPILES = (
    "a bare arm (rd.load, rd.arms) under no controller or rd.control.PD, PDGravity or "
    "ComputedTorque holding a set point, continuous control (no control_dt), no limits, "
    "sensor or disturbance, method='rk4', one run"
)


def law_kind(arm: Any, controller: Any) -> str:
    """The name of ``controller``'s generated law ("none", "pd", "pd-gravity",
    "computed-torque").

    Raises:
        RobodynError: a law (or a reference) that does not compile yet, naming what does.
    """
    from robodyn.control import PD, ComputedTorque, PDGravity
    from robodyn.trajectory import Hold

    if controller is None:
        return "none"
    kinds = ((PDGravity, "pd-gravity"), (PD, "pd"), (ComputedTorque, "computed-torque"))
    for cls, name in kinds:
        if type(controller) is cls:
            if not isinstance(controller.reference, Hold):
                raise refusal(f"a {cls.__name__} tracking a reference (only a held set point)")
            if getattr(controller, "arm", arm) is not arm:
                raise refusal(f"a {cls.__name__} built on another arm than the one simulated")
            return name
    raise refusal(f"the controller {type(controller).__name__}")


def refusal(what: str) -> RobodynError:
    return RobodynError(
        f"compiled=True does not take {what} yet; what compiles: {COMPILES}; run it without "
        "compiled=True"
    )


class CompiledLoop:
    """The generated RK4 loop of one arm and law kind (see the module)."""

    def __init__(self, arm: Any, kind: str, dt: float) -> None:
        ca = require("casadi", "compiled=True")
        self.arm, self.kind, self.n = arm, kind, arm.n
        n = arm.n
        joints = tree(arm.model)
        gravity = np.asarray(arm.gravity, dtype=float)
        armature = np.asarray(arm.armature, dtype=float)
        damping = ca.DM(np.asarray(arm.description.damping, dtype=float))
        coulomb = ca.DM(np.asarray(arm.description.friction, dtype=float))
        x = ca.SX.sym("x", 2 * n)
        p = ca.SX.sym("p", 3 * n)  # Kp, Kv, q_d
        Kp, Kv, q_d = p[:n], p[n : 2 * n], p[2 * n :]

        def friction(qd: Any) -> Any:
            return damping * qd + coulomb * ca.sign(qd)

        def law(state: Any) -> Any:
            q, qd = state[:n], state[n:]
            if kind == "none":
                return ca.SX.zeros(n)
            pd = Kp * (q_d - q) + Kv * (-qd)
            if kind == "pd":
                return pd
            zero = ca.SX.zeros(n)
            if kind == "pd-gravity":
                return pd + rnea(ca, joints, q, zero, zero, gravity)
            command = Kv * (-qd) + Kp * (q_d - q)
            return (
                rnea(ca, joints, q, qd, command, gravity) + ca.DM(armature) * command + friction(qd)
            )

        def rate(state: Any, u: Any) -> Any:
            q, qd = state[:n], state[n:]
            return ca.vertcat(qd, aba(ca, joints, q, qd, u - friction(qd), gravity, armature))

        h = float(dt)
        u1 = law(x)
        k1 = rate(x, u1)
        # the law at every stage, as the one core's RK4 takes it
        after = rk4_step(lambda state: rate(state, law(state)), x, h, k1)
        step = ca.Function("step", [x, p], [after, p, u1, k1])
        sample = ca.Function("sample", [x, p], [u1, k1])
        chunk = step.mapaccum("chunk", CHUNK, 2)
        label = f"{arm.name}_{kind}_loop_{h!r}".replace(".", "p")
        functions, self.shared_object = compiled(
            ca, {"step": step, "chunk": chunk, "sample": sample}, label
        )
        self._step, self._chunk, self._sample = (
            functions["step"],
            functions["chunk"],
            functions["sample"],
        )

    def run(self, controller: Any, x0: Array, steps: int) -> tuple[Array, Array, Array]:
        """(X (steps+1, 2n), U (steps+1, n), XD (steps+1, 2n)) from x0."""
        n = self.n
        p = np.zeros(3 * n)
        if controller is not None:
            p[:n], p[n : 2 * n] = controller.Kp, controller.Kv
            p[2 * n :] = controller.reference.q
        X = np.empty((steps + 1, 2 * n))
        U = np.empty((steps + 1, n))
        XD = np.empty((steps + 1, 2 * n))
        X[0] = x0
        x, k = np.array(x0, dtype=float), 0
        while steps - k >= CHUNK:
            states, _, inputs, rates = self._chunk(x, p)
            X[k + 1 : k + 1 + CHUNK] = np.array(states).T
            U[k : k + CHUNK] = np.array(inputs).T
            XD[k : k + CHUNK] = np.array(rates).T
            k += CHUNK
            x = X[k]
        while k < steps:
            after, _, u, rate = self._step(x, p)
            X[k + 1], U[k], XD[k] = (
                np.array(after).ravel(),
                np.array(u).ravel(),
                np.array(rate).ravel(),
            )
            k += 1
            x = X[k]
        u, rate = self._sample(x, p)
        U[steps], XD[steps] = np.array(u).ravel(), np.array(rate).ravel()
        return X, U, XD


_LOOPS: Any = None


def compiled_run(
    model: Any, controller: Any, x0: Array, steps: int, dt: float, system: Any
) -> tuple[Array, Array, Array, Array]:
    """(t, X, U, XD) of the generated loop (what robodyn's RK4 returns), the loop generated
    once per arm, law kind and step in this process.

    Raises:
        RobodynError: what does not compile (see :func:`law_kind`).
        SimulationError: the state diverged or left the model (as the Python loop says).
    """
    import weakref

    from robodyn.checks import MAX_INPUT
    from robodyn.simulation.integrators import halt

    global _LOOPS
    if _LOOPS is None:
        _LOOPS = weakref.WeakKeyDictionary()
    kind = law_kind(model, controller)
    loops = _LOOPS.setdefault(model, {})
    loop = loops.get((kind, dt))
    if loop is None:
        loop = loops[(kind, dt)] = CompiledLoop(model, kind, dt)
    X, U, XD = loop.run(controller, x0, steps)
    t = np.arange(steps + 1, dtype=np.float64) * dt
    good = np.isfinite(X).all(axis=1) & (np.linalg.norm(X, axis=1) <= MAX_INPUT)
    stop = getattr(system, "stop_reason", None)
    if stop is not None and getattr(system, "may_stop", False):
        for k in range(1, steps + 1):  # a radius reaching 0 ends the model
            if good[k] and stop(t[k], X[k]) is not None:
                good[k] = False
                break
    if not good.all():
        k = int(np.argmin(good))
        halt(system, t[k - 1], X[k - 1], X[k])
    return t, X, U, XD
