"""The properties of arm dynamics (Lewis, Dawson & Abdallah, Table 2.3-1), checked and quantified.

:func:`check_properties` samples states (q inside the joint limits, qd and qdd in stated ranges)
and checks, through the arm's own public methods (so that a wrong method fails them):

- M(q) symmetric positive definite, m1 I <= M(q) <= m2 I (m1, m2 the extreme eigenvalues seen);
- C(q, qd) qd = V(q, qd);
- Mdot - 2C skew-symmetric (Mdot by central differences of M along qd);
  (derivatives by Richardson-extrapolated central differences, error O(h^4), with the step
  scaled down where the state moves fast: a well-conditioned check even for an arm whose M has
  a condition number of 1e7, such as pr2)
- V quadratic in qd, ||V(q, qd)|| <= v_b ||qd||^2;
- the Christoffel symmetry C(q, x) y = C(q, y) x (V_m(q, x) y = V_m(q, y) x in the book);
- G(q) = dP/dq, ||G(q)|| <= g_b;
- linearity in the parameters: M qdd + V + F + G = W(q, qd, qdd) phi;
- energy balance (passivity): dH/dt = qd^T (tau - F) with H = T + P, along qdd = FD(q, qd, tau);
- friction dissipative: qd^T F(qd) >= 0.

Each item carries its figure, the tolerance used and the worst sample.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from robodyn.checks import check_arm, check_bool, check_int, require_joints

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator

#: Sampling ranges: |qd_i| <= QD_MAX [rad/s] or [m/s], |qdd_i| <= QDD_MAX [rad/s^2] or [m/s^2].
QD_MAX, QDD_MAX = 2.0, 5.0
#: Central-difference step along a state direction, [s], before scaling to the state.
STEP = 1e-4


@dataclass(frozen=True)
class PropertyCheck:
    """One property: whether it held on every sample, and how well.

    Attributes:
        name: short name, e.g. ``"skew_symmetry"``.
        title: what is checked, in the book's notation.
        ok: the property held on every sample, to the tolerance.
        error: the worst (largest) relative error seen.
        tolerance: the largest relative error accepted.
        figures: the quantities the property bounds, e.g. ``{"m1": ..., "m2": ...}``.
        worst: the sample with the largest error, e.g. ``{"q": [...], "qd": [...]}``.
        note: what the figures depend on.
    """

    name: str
    title: str
    ok: bool
    error: float
    tolerance: float
    figures: dict[str, float] = field(default_factory=dict)
    worst: dict[str, list[float]] = field(default_factory=dict)
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return {
            "name": self.name,
            "title": self.title,
            "ok": self.ok,
            "error": _json_number(self.error),
            "tolerance": self.tolerance,
            "figures": {k: _json_number(v) for k, v in self.figures.items()},
            "worst": self.worst,
            "note": self.note,
        }


@dataclass(frozen=True)
class PropertyReport:
    """The result of :func:`check_properties`.

    Attributes:
        robot: the arm's name.
        samples: number of sampled states.
        seed: the random seed.
        ranges: the sampling ranges, e.g. ``{"qd_max": 2.0, ...}``.
        items: one :class:`PropertyCheck` per property.
    """

    robot: str
    samples: int
    seed: int
    ranges: dict[str, float]
    items: list[PropertyCheck]

    @property
    def ok(self) -> bool:
        """Every property held."""
        return all(item.ok for item in self.items)

    @property
    def failed(self) -> list[PropertyCheck]:
        """The properties that did not hold."""
        return [item for item in self.items if not item.ok]

    def __getitem__(self, name: str) -> PropertyCheck:
        for item in self.items:
            if item.name == name:
                return item
        raise KeyError(f"no property {name!r}; properties: {', '.join(self.names)}")

    @property
    def names(self) -> list[str]:
        return [item.name for item in self.items]

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return {
            "robot": self.robot,
            "ok": self.ok,
            "samples": self.samples,
            "seed": self.seed,
            "ranges": self.ranges,
            "items": [item.to_dict() for item in self.items],
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    def __str__(self) -> str:
        head = (
            f"{self.robot}: properties of the dynamics (Table 2.3-1), {self.samples} samples, "
            f"seed {self.seed}; q within the joint limits, |qd| <= {self.ranges['qd_max']:g}, "
            f"|qdd| <= {self.ranges['qdd_max']:g}"
        )
        width = max(len(item.title) for item in self.items)
        lines = [head, ""]
        lines.append(
            f"  {'property':<{width}}  result  {'worst error':>11}  {'tolerance':>9}  figures"
        )
        for item in self.items:
            figures = ", ".join(f"{k} = {v:.4g}" for k, v in item.figures.items())
            line = (
                f"  {item.title:<{width}}  {'ok' if item.ok else 'FAILED':<6}  "
                f"{item.error:>11.2e}  {item.tolerance:>9.0e}  {figures}"
            )
            lines.append(line.rstrip())
        notes = [f"  {item.name}: {item.note}" for item in self.items if item.note]
        if notes:
            lines += ["", "notes:", *notes]
        failed = self.failed
        lines += [
            "",
            "all properties hold"
            if not failed
            else f"FAILED: {', '.join(item.name for item in failed)}",
        ]
        for item in failed:
            sample = ", ".join(
                f"{k} = {np.array2string(np.array(v), precision=4)}" for k, v in item.worst.items()
            )
            lines.append(f"  {item.name}: worst at {sample}")
        return "\n".join(lines)


def check_properties(
    arm: Manipulator,
    samples: int = 500,
    seed: int = 0,
    progress: bool = False,
) -> PropertyReport:
    """Check the properties of Table 2.3-1 on ``samples`` random states of ``arm``.

    Args:
        arm: the arm; its public methods (M, C, V, G, F, ID, FD, energies, regressor) are the
            ones checked. For an actuated plant, its mechanical part (reflected inertias, the
            actuators' damping): with motors at L = 0 the book's arm-plus-motor form.
        samples: number of random states, >= 1.
        seed: seed of the random states.
        progress: show a progress bar (tqdm) on stderr.

    Raises:
        InputError: samples is not an integer >= 1, seed not an integer >= 0, or progress
            not a bool.
        RobodynError: the arm has no moving joints.
    """
    check_arm(arm, "check_properties", plants=True)
    progress = check_bool(progress, "progress")
    arm = getattr(arm, "equivalent", arm)  # a plant: its mechanical part, in joint torques
    samples = check_int(samples, "samples", minimum=1, maximum=10**7)
    seed = check_int(seed, "seed", minimum=0)
    require_joints(arm, "check_properties")
    rng = np.random.default_rng(seed)
    lower, upper = arm.position_limits
    lower = np.where(np.isfinite(lower), lower, -np.pi)
    upper = np.where(np.isfinite(upper), upper, np.pi)
    phi = arm.parameters()
    checks = [_Tracker(*spec) for spec in _SPECS]
    states: Iterable[int] = range(int(samples))
    if progress:
        from tqdm import tqdm

        # disable=None: a bar on a terminal, silence in logs and pipes
        states = tqdm(states, desc=f"check {arm.name}", unit="state", leave=False, disable=None)
    for _ in states:
        state = _State(
            q=rng.uniform(lower, upper),
            qd=rng.uniform(-QD_MAX, QD_MAX, arm.n),
            qdd=rng.uniform(-QDD_MAX, QDD_MAX, arm.n),
            x=rng.standard_normal(arm.n),
            y=rng.standard_normal(arm.n),
            u=rng.standard_normal(arm.n),
        )
        for check in checks:
            check.add(arm, state, phi)
    items = [check.result() for check in checks]
    items = [_with_note(item, arm) for item in items]
    ranges = {"qd_max": QD_MAX, "qdd_max": QDD_MAX, "step": STEP}
    return PropertyReport(arm.name, int(samples), seed, ranges, items)


# --- the checks --------------------------------------------------------------------------------


@dataclass
class _State:
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    x: np.ndarray  # random directions for the matrix identities
    y: np.ndarray
    u: np.ndarray  # a random torque on top of gravity, for the energy balance

    def sample(self) -> dict[str, list[float]]:
        return {"q": self.q.tolist(), "qd": self.qd.tolist(), "qdd": self.qdd.tolist()}


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| relative to the size of the terms (1 for small ones)."""
    size = max(np.abs(a).max(initial=0.0), np.abs(b).max(initial=0.0))
    return float(np.abs(a - b).max(initial=0.0) / (1.0 + size))


def _inertia(arm: Manipulator, s: _State, phi: np.ndarray) -> tuple[float, dict[str, float]]:
    M = arm.M(s.q)
    symmetry = _relative(M, M.T)
    eigenvalues = np.linalg.eigvalsh((M + M.T) / 2)
    # not positive definite counts as an error of at least 1 (a failure at any tolerance)
    definite = 0.0 if eigenvalues[0] > 0 else 1.0 + abs(eigenvalues[0])
    return max(symmetry, definite), {"m1": eigenvalues[0], "m2": eigenvalues[-1]}


def _coriolis_vector(
    arm: Manipulator, s: _State, phi: np.ndarray
) -> tuple[float, dict[str, float]]:
    return _relative(arm.C(s.q, s.qd) @ s.qd, arm.V(s.q, s.qd)), {}


def _derivative(f: Callable[[float], Any], rate: float) -> Any:
    """df/dt at t = 0 by Richardson-extrapolated central differences (error O(h^4)), with a
    step h = STEP / (1 + rate) for a function that changes at about ``rate`` per second."""
    h = STEP / (1.0 + rate)
    coarse = (f(h) - f(-h)) / (2 * h)
    fine = (f(h / 2) - f(-h / 2)) / h
    return (4.0 * fine - coarse) / 3.0


def _along(
    f: Callable[[np.ndarray], float], q: np.ndarray, e: np.ndarray
) -> Callable[[float], float]:
    """t -> f(q + t e)."""
    return lambda t: f(q + t * e)


def _skew(arm: Manipulator, s: _State, phi: np.ndarray) -> tuple[float, dict[str, float]]:
    Mdot = _derivative(lambda t: arm.M(s.q + t * s.qd), float(np.abs(s.qd).max()))
    S = Mdot - 2 * arm.C(s.q, s.qd)
    scale = 1.0 + np.abs(Mdot).max() + np.abs(S).max()
    return float(max(np.abs(S + S.T).max(), abs(s.x @ S @ s.x)) / scale), {}


def _v_bound(arm: Manipulator, s: _State, phi: np.ndarray) -> tuple[float, dict[str, float]]:
    V = arm.V(s.q, s.qd)
    quadratic = _relative(arm.V(s.q, 2.0 * s.qd), 4.0 * V)
    return quadratic, {"v_b": float(np.linalg.norm(V) / (s.qd @ s.qd))}


def _christoffel(arm: Manipulator, s: _State, phi: np.ndarray) -> tuple[float, dict[str, float]]:
    return _relative(arm.C(s.q, s.x) @ s.y, arm.C(s.q, s.y) @ s.x), {}


def _gravity(arm: Manipulator, s: _State, phi: np.ndarray) -> tuple[float, dict[str, float]]:
    G = arm.G(s.q)
    gradient = np.array(
        [_derivative(_along(arm.potential_energy, s.q, e), 1.0) for e in np.eye(arm.n)]
    )
    return _relative(G, gradient), {"g_b": float(np.linalg.norm(G))}


def _linearity(arm: Manipulator, s: _State, phi: np.ndarray) -> tuple[float, dict[str, float]]:
    lhs = arm.M(s.q) @ s.qdd + arm.V(s.q, s.qd) + arm.F(s.qd) + arm.G(s.q)
    return _relative(lhs, arm.regressor(s.q, s.qd, s.qdd) @ phi), {}


def _energy(arm: Manipulator, s: _State, phi: np.ndarray) -> tuple[float, dict[str, float]]:
    tau = arm.G(s.q) + s.u * (1.0 + np.abs(arm.G(s.q)).max())
    qdd = arm.forward_dynamics(s.q, s.qd, tau)

    def H(t: float) -> float:
        q, qd = s.q + t * s.qd, s.qd + t * qdd
        return float(arm.kinetic_energy(q, qd)) + float(arm.potential_energy(q))

    dH = _derivative(H, float(np.abs(s.qd).max() + np.sqrt(np.abs(qdd).max())))
    power = float(s.qd @ (tau - arm.F(s.qd)))
    return abs(dH - power) / (1.0 + abs(power) + abs(float(s.qd @ tau))), {}


def _dissipation(arm: Manipulator, s: _State, phi: np.ndarray) -> tuple[float, dict[str, float]]:
    power = float(s.qd @ arm.F(s.qd))
    scale = 1.0 + float(np.abs(arm.F(s.qd)).max() * np.abs(s.qd).max())
    return max(0.0, -power) / scale, {"min qd^T F": power}


_Measure = Callable[["Manipulator", _State, np.ndarray], tuple[float, dict[str, float]]]
#: name, title, measure, tolerance, how figures combine over samples
_SPECS: list[tuple[str, str, _Measure, float, dict[str, Callable[[float, float], float]]]] = [
    (
        "inertia",
        "M symmetric positive definite, m1 I <= M <= m2 I",
        _inertia,
        1e-12,
        {"m1": min, "m2": max},
    ),
    ("coriolis_vector", "C(q, qd) qd = V(q, qd)", _coriolis_vector, 1e-10, {}),
    ("skew_symmetry", "Mdot - 2C skew-symmetric", _skew, 1e-6, {}),
    ("v_bound", "V quadratic in qd, ||V|| <= v_b ||qd||^2", _v_bound, 1e-10, {"v_b": max}),
    ("christoffel", "C(q, x) y = C(q, y) x (Christoffel form)", _christoffel, 1e-10, {}),
    ("gravity", "G = dP/dq, ||G|| <= g_b", _gravity, 1e-6, {"g_b": max}),
    ("linearity", "M qdd + V + F + G = W(q, qd, qdd) phi", _linearity, 1e-10, {}),
    ("energy_balance", "dH/dt = qd^T (tau - F) (passivity)", _energy, 1e-6, {}),
    (
        "dissipation",
        "friction dissipates: qd^T F(qd) >= 0",
        _dissipation,
        1e-12,
        {"min qd^T F": min},
    ),
]


class _Tracker:
    """Runs one measure over the samples, keeping the worst error and the combined figures."""

    def __init__(
        self,
        name: str,
        title: str,
        measure: _Measure,
        tolerance: float,
        combine: dict[str, Callable[[float, float], float]],
    ) -> None:
        self.name, self.title, self.measure, self.tolerance = name, title, measure, tolerance
        self.combine = combine
        self.error = -math.inf
        self.worst: dict[str, list[float]] = {}
        self.figures: dict[str, float] = {}

    def add(self, arm: Manipulator, state: _State, phi: np.ndarray) -> None:
        error, figures = self.measure(arm, state, phi)
        if not math.isfinite(error):
            error = math.inf
        if error > self.error:
            self.error, self.worst = error, state.sample()
        for key, value in figures.items():
            old = self.figures.get(key)
            value = float(value)
            self.figures[key] = value if old is None else self.combine[key](old, value)

    def result(self) -> PropertyCheck:
        ok = self.error <= self.tolerance
        return PropertyCheck(
            self.name, self.title, ok, self.error, self.tolerance, dict(self.figures), self.worst
        )


def _with_note(item: PropertyCheck, arm: Manipulator) -> PropertyCheck:
    prismatic = [n for n, t in zip(arm.joint_names, arm.joint_types) if t == "prismatic"]
    lower, upper = arm.position_limits
    ranges = ", ".join(
        f"{n} in [{lower[i]:g}, {upper[i]:g}] m"
        for i, n in enumerate(arm.joint_names)
        if n in prismatic
    )
    notes = {
        "inertia": "bounds hold for every q (M depends on q through sines and cosines only)"
        if not prismatic
        else f"m2 grows with the prismatic joints' reach: bounds hold over {ranges}",
        "v_bound": "v_b bounds V over all q"
        if not prismatic
        else f"v_b depends on the prismatic joints' range ({ranges})",
        "gravity": "g_b bounds G over all q"
        if not prismatic
        else f"g_b depends on the prismatic joints' range ({ranges})",
        "dissipation": ""
        if (arm.damping.any() or arm.friction.any())
        else "the arm has no friction (F = 0)",
    }
    note = notes.get(item.name, "")
    return PropertyCheck(
        item.name, item.title, item.ok, item.error, item.tolerance, item.figures, item.worst, note
    )


def _json_number(x: float) -> float | str:
    return x if math.isfinite(x) else str(x)
