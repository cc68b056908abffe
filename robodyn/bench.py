"""Timing robodyn's dynamics against the raw Pinocchio calls (``robodyn bench``).

Each robodyn call and its raw Pinocchio counterpart are timed in alternation, over the same
inputs and an identical model, so both see the same machine state. robodyn's calls validate
their inputs (dtype, shape, finiteness) and return fresh arrays; the raw calls do neither.
"""

from __future__ import annotations

import platform
import statistics
import subprocess
import sys
import time
import timeit
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

#: call -> (robodyn statement, raw Pinocchio statement); ``config`` is q as Pinocchio stores it
CALLS = {
    "M": ("arm.M(q)", "crba(model, data, config)"),
    "V": ("arm.V(q, qd)", "nle(model, data, config, qd)"),
    "C": ("arm.C(q, qd)", "coriolis(model, data, config, qd)"),
    "G": ("arm.G(q)", "gravity(model, data, config)"),
    "ID": ("arm.inverse_dynamics(q, qd, qdd)", "rnea(model, data, config, qd, qdd)"),
    "FD": ("arm.forward_dynamics(q, qd, tau)", "aba(model, data, config, qd, tau)"),
}


#: the raw calls plus friction computed with NumPy, for arms whose URDF has friction
WITH_FRICTION = {
    "ID": "rnea(model, data, config, qd, qdd) + damping * qd + coulomb * sign(qd)",
    "FD": "aba(model, data, config, qd, tau - damping * qd - coulomb * sign(qd))",
}


@dataclass(frozen=True)
class Timing:
    """Median per-call times over interleaved rounds, [us]; ``raw_friction_us`` is the raw
    call plus friction in NumPy (None where the arm has none or the call involves none)."""

    robot: str
    call: str
    robodyn_us: float
    raw_us: float
    raw_friction_us: float | None = None

    @property
    def ratio(self) -> float:
        return self.robodyn_us / self.raw_us


def time_calls(robot: str, rounds: int = 15, number: int = 20000, seed: int = 0) -> list[Timing]:
    """Time every call of ``CALLS`` on ``robot`` (a name or path ``rd.load`` takes)."""
    from robodyn.loading import load

    arm = load(robot)
    rng = np.random.default_rng(seed)
    lower, upper = arm.position_limits
    q = rng.uniform(np.maximum(lower, -np.pi), np.minimum(upper, np.pi))
    qd, qdd = rng.standard_normal(arm.n), rng.standard_normal(arm.n)
    tau = arm.inverse_dynamics(q, qd, qdd)
    model = pin.Model(arm.model)
    namespace = dict(
        arm=arm,
        q=q,
        config=arm.to_pinocchio(q),
        qd=qd,
        qdd=qdd,
        tau=tau,
        model=model,
        data=model.createData(),
        crba=pin.crba,
        nle=pin.nonLinearEffects,
        coriolis=pin.computeCoriolisMatrix,
        gravity=pin.computeGeneralizedGravity,
        rnea=pin.rnea,
        aba=pin.aba,
        damping=arm.damping,
        coulomb=arm.friction,
        sign=np.sign,
    )
    has_friction = bool(arm.damping.any() or arm.friction.any())
    timings = []
    for call, (ours, raw) in CALLS.items():
        statements = [ours, raw]
        if has_friction and call in WITH_FRICTION:
            statements.append(WITH_FRICTION[call])
        timings.append(Timing(arm.name, call, *interleaved(statements, namespace, rounds, number)))
    return timings


def interleaved(
    statements: list[str], namespace: dict[str, object], rounds: int, number: int
) -> list[float]:
    """Median time per call [us] of each statement, timed in alternation: each round runs
    every statement ``number`` times, so all see the same machine state."""
    timers = [timeit.Timer(s, globals=namespace) for s in statements]
    samples: list[list[float]] = [[] for _ in timers]
    for _ in range(rounds):
        for k, timer in enumerate(timers):
            samples[k].append(timer.timeit(number) / number * 1e6)
    return [statistics.median(s) for s in samples]


def time_startup(command: str, repeats: int = 7) -> float:
    """Median wall time [s] of a fresh ``python -c command``."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", command], check=True)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def environment() -> str:
    """Library versions and the machine, for the top of a benchmark table."""
    from robodyn import __version__

    return (
        f"robodyn {__version__}, pinocchio {pin.__version__}, numpy {np.__version__}, "
        f"Python {platform.python_version()}, {platform.machine()}, "
        f"{platform.system()} {platform.release()}"
    )


def report(
    robots: list[str], rounds: int, number: int, startup: bool = True, progress: bool = False
) -> str:
    """The benchmark as Markdown tables; ``progress`` says on stderr what is being timed."""
    lines = [environment(), f"{rounds} interleaved rounds of {number} calls; medians", ""]
    lines += [
        "| robot | call | robodyn [us] | raw Pinocchio [us] | ratio | raw + friction [us] "
        "| ratio |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    worst = None
    for robot in robots:
        if progress:
            print(f"timing {robot}: {len(CALLS)} calls x {rounds} rounds ...", file=sys.stderr)
        for t in time_calls(robot, rounds, number):
            worst = t if worst is None or t.ratio > worst.ratio else worst
            friction = (
                f"{t.raw_friction_us:.3f} | {t.robodyn_us / t.raw_friction_us:.2f}"
                if t.raw_friction_us
                else "- | -"
            )
            lines.append(
                f"| {t.robot} | {t.call} | {t.robodyn_us:.3f} | {t.raw_us:.3f} | {t.ratio:.2f} "
                f"| {friction} |"
            )
    if worst is not None:
        lines += ["", f"worst ratio: {worst.ratio:.2f} ({worst.robot} {worst.call})"]
    if startup:
        if progress:
            print("timing start-up in fresh processes ...", file=sys.stderr)
        t_pin = time_startup("import pinocchio")
        t_rd = time_startup("import robodyn as rd; rd.load('ur5')")
        lines += [
            "",
            "| fresh process | wall [s] |",
            "|---|---:|",
            f'| python -c "import pinocchio" | {t_pin:.3f} |',
            f"| python -c \"import robodyn as rd; rd.load('ur5')\" | {t_rd:.3f} |",
        ]
    return "\n".join(lines)
