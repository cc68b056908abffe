"""The robustness study of ``robodyn sweep``: tracking error and peak torque of one controller
on an arm carrying a payload it does not know, per point (:func:`robustness`) or for many
points at once (:func:`robustness_rows`: the payloads of a study as one ``rd.simulate_batch``
of payload variants, each point equal to its single run). ``robustness.rows`` is the batched
form, which :func:`robodyn.sweep.sweep` runs (``import robodyn.sweep as s; s.robustness`` is
this function).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robodyn.checks import check_bool, check_int, check_scalar, check_time, refused
from robodyn.errors import RobodynError
from robodyn.sensor import MAX_DELAY

#: Most values one batch of :func:`robustness_rows` records (1.6e8 bytes; a larger study is
#: run as several batches).
BATCH_VALUES = 20_000_000

#: The controllers of ``robodyn sweep --controller``.
CONTROLLERS = ("computed-torque", "pd-gravity", "pd", "passivity", "slotine-li", "robust")
#: The passivity family: tau = Y theta - Kd s, s = -(e_dot + Lambda e).
PASSIVITY = ("passivity", "slotine-li", "robust")
#: The robust law's boundary layer [rad/s] (as ``robodyn simulate --controller robust``).
BOUNDARY_LAYER = 0.1
#: The control sample [s] of a sweep point with a sensor (1 kHz, the simulation's step).
SAMPLE = 1e-3
#: Most bits of an encoder (a step of 2 pi / 2**32 rad is 1.5 nrad).
MAX_BITS = 32


def encoder_resolution(arm: Any, bits: Any) -> NDArray[np.float64]:
    """The step [rad or m] of a ``bits``-bit encoder on each joint of ``arm``, shape (n,):
    2 pi / 2**bits for an angle (revolute, continuous), the joint's travel
    (upper - lower) / 2**bits for a prismatic joint with finite URDF limits, else
    1 m / 2**bits.

    Raises:
        InputError: bits not an integer in [1, MAX_BITS].
    """
    from robodyn.limits import Limits

    counts = 2.0 ** check_int(bits, "encoder_bits", 1, MAX_BITS)
    stops = Limits.from_arm(arm)
    lower, upper, _ = stops.check(arm.n, plant=getattr(arm, "actuators", None) is not None)
    travel = np.where(np.isfinite(upper - lower), upper - lower, 1.0)
    prismatic = np.array([kind == "prismatic" for kind in arm.joints.types])
    return np.where(prismatic, travel, 2 * np.pi) / counts


def sample_period(duration: float) -> float:
    """The sensor's sample [s] in a run of ``duration`` [s]: the step rd.simulate takes for a
    dt of SAMPLE (shortened to divide the duration, 0.2505 / 251 s for 0.2505 s).

    Raises:
        InputError: a duration that is not a finite time > 0, or shorter than SAMPLE.
    """
    from robodyn.simulation.simulate import step_count

    duration = check_time(duration, "duration")
    return duration / step_count(duration, SAMPLE)


def check_delay(delay: Any, duration: float, sample: float, flag: str = "") -> int:
    """``delay`` (control samples of ``sample`` [s]) if an integer in [0, MAX_DELAY] shorter
    than the run of ``duration`` [s]; ``flag`` prefixes the name in messages.

    Raises:
        InputError: not such an integer, or delay * sample >= duration (the controller would
            see only the start, never the arm move).
    """
    count = check_int(delay, f"{flag}delay", 0, MAX_DELAY)
    most = max(math.ceil(duration / sample - 1e-9) - 1, 0)  # the largest delay * sample < duration
    if count > most:
        raise refused(
            f"{flag}delay",
            f"an integer in [0, {most}]",
            str(count),
            f"{flag}delay {count} samples of {sample:g} s is {count * sample:g} s, not shorter "
            f"than the run of {duration:g} s: the controller would never see the arm move; "
            f"give at most {most} samples or a longer run",
        )
    return count


def check_controller(controller: Any, Kp: float, Kv: float, gamma: float, flag: str = "") -> str:
    """``controller`` if one of CONTROLLERS whose gains it can use (see :func:`robustness`);
    ``flag`` prefixes the names in messages (``"--"`` for the command line).

    Raises:
        InputError: an unknown name; Kv = 0 for the passivity family (Lambda = Kp / Kv);
            Kp = 0 for robust (its ultimate bound needs Lambda > 0); gamma not > 0 and finite.
    """
    if not isinstance(controller, str) or controller not in CONTROLLERS:
        raise refused(
            f"{flag}controller",
            " | ".join(CONTROLLERS),
            repr(controller)[:40],
            f"{flag}controller {controller!r:.40} is unknown; valid: {', '.join(CONTROLLERS)}",
        )
    if controller in PASSIVITY and not Kv > 0:
        raise refused(
            f"{flag}Kv",
            f"> 0 for {controller}",
            f"{Kv:g}",
            f"{flag}Kv must be > 0 for {controller}: its sliding surface's slope is "
            f"Lambda = Kp / Kv (and Kd = Kv diag M(q0)), got Kv = {Kv:g}",
        )
    if controller == "robust" and not Kp > 0:
        raise refused(
            f"{flag}Kp",
            "> 0 for robust",
            f"{Kp:g}",
            f"{flag}Kp must be > 0 for robust: its ultimate bound needs Lambda = Kp / Kv > 0, "
            f"got Kp = {Kp:g}",
        )
    if controller == "slotine-li":
        check_scalar(gamma, f"{flag}gamma", minimum=0.0, strict=True, what="adaptation gain")
    return controller


def robustness(
    robot: str,
    controller: str,
    Kp: float,
    Kv: float,
    payload: float,
    duration: float = 2.0,
    gamma: float = 10.0,
    encoder_bits: int | None = None,
    delay: int | None = None,
    limits: bool = False,
    q0: Any = None,
    q1: Any = None,
) -> dict[str, float]:
    """Tracking of a controller designed on the nominal ``robot`` while the simulated arm
    carries ``payload`` [kg] at its tool: RMS and peak joint error [rad or m] of the true q
    along the demonstration quintic (arriving at 3/4 of ``duration`` [s]), and peak applied
    torque [N m or N].

    ``encoder_bits`` (an int in [1, 32], see :func:`encoder_resolution`) or ``delay`` (control
    samples, >= 0, shorter than the run; 0 too, sampled as the delays it is compared with)
    put an ``rd.Sensor`` between the arm and the controller, sampled every SAMPLE [s];
    ``limits`` runs under ``rd.Limits.from_arm(nominal)`` (its stops and efforts) and adds
    ``saturated``, the share of samples whose command was clipped.

    ``q0``, ``q1`` (shape (n,)): the quintic's start and goal (default: ``default_goal``).

    ``controller`` is one of CONTROLLERS. Kp [1/s^2] and Kv [1/s] are computed torque's
    acceleration gains (PD and PD plus gravity take them as they are); the passivity family
    gets the same PD on the tracking error, -Kd s = Kd (e_dot + Lambda e) with
    Kd = Kv diag(M_nominal(q0)) and Lambda = Kp / Kv [1/s]. Slotine-Li adapts with
    Gamma = ``gamma`` (> 0) and adds ``estimated_payload`` [kg], the tool mass its final
    estimate added; robust control bounds the model error by rho = ||G_nominal(q1)|| [N m]
    with a boundary layer of BOUNDARY_LAYER (as ``robodyn simulate``).

    ``robustness.rows`` (:func:`robustness_rows`) evaluates a list of points at once, the
    payloads of each study as one batch of variants; :func:`sweep` uses it.

    Raises:
        InputError: see :func:`check_controller` and :func:`check_delay`.
    """
    import robodyn as rd

    check_controller(controller, Kp, Kv, gamma)
    nominal = rd.load(robot)
    actual = nominal.with_payload(payload)
    study = Study.of(
        nominal, controller, Kp, Kv, duration, gamma, encoder_bits, delay, limits, q0, q1
    )
    traj = rd.simulate(actual, study.q0, np.zeros(nominal.n), duration, **study.run)
    return study.metrics(traj.t, traj.q, traj.tau, traj.tau_command, traj.controller_state)


class Study:
    """One robustness study but its payload: the nominal arm, the motion, the controller built
    on the nominal arm, and how a run of it goes (``run``: rd.simulate's controller,
    control_dt, limits and sensor), shared by every payload; :meth:`metrics` of a run."""

    def __init__(
        self,
        nominal: Any,
        controller: str,
        q0: NDArray[np.float64],
        reference: Any,
        law: Any,
        run: dict[str, Any],
    ) -> None:
        self.nominal, self.controller, self.q0 = nominal, controller, q0
        self.reference, self.law, self.run = reference, law, run
        self._desired: dict[bytes, NDArray[np.float64]] = {}  # the reference's q at times t

    @classmethod
    def of(
        cls,
        nominal: Any,
        controller: str,
        Kp: float,
        Kv: float,
        duration: float,
        gamma: float,
        encoder_bits: int | None,
        delay: int | None,
        limits: bool,
        q0: Any,
        q1: Any,
    ) -> Study:
        """The study of :func:`robustness`'s arguments (payload aside) on ``nominal``.

        Raises:
            InputError: see :func:`check_controller` and :func:`check_delay`; bad q0, q1,
                duration, encoder bits or limits.
        """
        import robodyn as rd
        from robodyn.trajectory import default_goal

        check_controller(controller, Kp, Kv, gamma)
        start, goal = default_goal(nominal)
        q0 = nominal.joints.vector(start if q0 is None else q0, "q0")
        q1 = nominal.joints.vector(goal if q1 is None else q1, "q1")
        reference = rd.trajectory.quintic(q0, q1, 0.75 * duration)
        sampled = encoder_bits is not None or delay is not None
        period = sample_period(duration) if sampled else None  # a law with memory steps by it
        law: Any
        if controller == "computed-torque":
            law = rd.control.ComputedTorque(nominal, reference, Kp, Kv)
        elif controller == "pd-gravity":
            law = rd.control.PDGravity(nominal, Kp, Kv, reference)
        elif controller == "pd":
            law = rd.control.PD(Kp, Kv, reference)
        else:
            Lambda, Kd = Kp / Kv, Kv * np.diag(nominal.M(q0))
            if controller == "passivity":
                law = rd.control.PassivityBased(nominal, reference, Lambda, Kd)
            elif controller == "slotine-li":
                law = rd.control.SlotineLi(nominal, reference, Lambda, Kd, gamma, period=period)
            else:
                rho = float(np.linalg.norm(nominal.G(q1)))
                law = rd.control.Robust(
                    nominal, reference, Lambda, Kd, rho, boundary_layer=BOUNDARY_LAYER
                )
        sensor, control_dt = None, None
        if delay is not None:
            delay = check_delay(delay, duration, sample_period(duration))
        if sampled:
            resolution = None if encoder_bits is None else encoder_resolution(nominal, encoder_bits)
            control_dt = period
            sensor = rd.Sensor(resolution, delay=delay or 0)
        bounds = rd.Limits.from_arm(nominal) if check_bool(limits, "limits") else None
        run = {"controller": law, "control_dt": control_dt, "limits": bounds, "sensor": sensor}
        return cls(nominal, controller, q0, reference, law, run)

    def metrics(
        self,
        t: NDArray[np.float64],
        q: NDArray[np.float64],
        tau: NDArray[np.float64],
        tau_command: NDArray[np.float64],
        controller_state: NDArray[np.float64],
    ) -> dict[str, float]:
        """The study's metrics of one run: its times t (N,), true q (N, n), applied tau
        (N, n), commanded tau (N, n) and controller state (N, c) (see :func:`robustness`)."""
        key = t.tobytes()  # the rows of a batch share their times
        if key not in self._desired:
            self._desired = {key: np.array([self.reference(ti)[0] for ti in t])}
        desired = self._desired[key]
        error = q - desired
        metrics = {
            "rms_error": float(np.sqrt(np.mean(error**2))),
            "peak_error": float(np.abs(error).max()),
            "peak_torque": float(np.abs(tau).max()),
        }
        if self.run["limits"] is not None:
            metrics["saturated"] = float(np.mean((tau != tau_command).any(axis=1)))
        if self.controller == "slotine-li":
            metrics["estimated_payload"] = float(self.law.payload_mass(controller_state[-1]))
        return metrics


#: robustness's parameters, in order (a point is bound to them to find its study).
_PARAMETERS = inspect.signature(robustness)


def robustness_rows(todo: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """:func:`robustness` at each point of ``todo`` (dicts of its arguments), as
    :func:`run_chunk` would record it: points that differ in their payload alone (the same
    robot, controller, gains, gamma, sensor, limits, motion and duration) run as one
    ``rd.simulate_batch`` of the nominal arm's payload variants under the one controller built
    on the nominal arm (each row equals the single run). A study or batch that fails, a bad
    payload, or a row whose run stopped, is run point by point, so that each point records
    exactly what :func:`robustness` returns or raises.

    Returns:
        One dict per point, in order: its metrics, or ``{"error": "<Type>: <message>"}``.
    """
    import robodyn as rd
    from robodyn.sweep import run_chunk  # one point as a sweep records it (its error too)

    results: list[dict[str, Any] | None] = [None] * len(todo)
    studies: dict[tuple[Any, ...], tuple[dict[str, Any], list[tuple[int, Any]]]] = {}
    for index, point in enumerate(todo):
        try:
            bound = _PARAMETERS.bind(**point)
            bound.apply_defaults()
            arguments = dict(bound.arguments)
            payload = arguments.pop("payload")
            key = tuple((name, _hashable(value)) for name, value in arguments.items())
            hash(key)
        except TypeError:  # not robustness's arguments, or a value not to compare: alone
            results[index] = run_chunk(robustness, [point])[0]
            continue
        studies.setdefault(key, (arguments, []))[1].append((index, payload))
    arms: dict[str, Any] = {}  # each robot loaded once per call (arms are immutable)
    for arguments, members in studies.values():
        rows = None
        if len(members) > 1:
            robot = arguments["robot"]
            try:
                if not isinstance(robot, str):
                    raise TypeError("robot must be a name")  # robustness says it, point by point
                if robot not in arms:
                    arms[robot] = rd.load(robot)
                rows = _batch(arms[robot], arguments, [payload for _, payload in members])
            except Exception:  # noqa: BLE001 - each point then records robustness's own error
                rows = None
        for k, (index, payload) in enumerate(members):
            row = rows[k] if rows is not None else None
            results[index] = row or run_chunk(robustness, [{**arguments, "payload": payload}])[0]
    return [row if row is not None else {} for row in results]


def _batch(nominal: Any, arguments: dict[str, Any], payloads: list[Any]) -> list[Any]:
    """The metrics of each payload of one study from one batch of variants of ``nominal``;
    None for a payload that with_payload refuses or whose run stopped (run alone instead).

    Raises:
        RobodynError: the study or the batch cannot be built (every point is run alone).
    """
    import robodyn as rd
    from robodyn.simulation.simulate import step_count

    arguments = {k: v for k, v in arguments.items() if k != "robot"}
    study = Study.of(nominal, **arguments)
    variants: list[Any] = []
    for payload in payloads:
        try:
            variants.append(nominal.with_payload(payload))
        except RobodynError:
            variants.append(None)
    taken = [b for b, arm in enumerate(variants) if arm is not None]
    found: list[Any] = [None] * len(payloads)
    if len(taken) < 2:
        return found
    samples = step_count(check_time(arguments["duration"], "duration"), SAMPLE) + 1
    most = max(2, BATCH_VALUES // (samples * (8 * nominal.n + 8)))  # q, qd, qdd, tau... per row
    for start in range(0, len(taken), most):
        part = taken[start : start + most]
        batch = rd.simulate_batch(
            [variants[b] for b in part],
            np.tile(study.q0, (len(part), 1)),
            np.zeros((len(part), nominal.n)),
            arguments["duration"],
            **study.run,
        )
        commanded = batch.tau_command if study.run["limits"] is not None else batch.tau
        states = batch.controller_state
        for row, b in enumerate(part):
            if row not in batch.failed:
                state = states[row] if states.size else np.zeros((len(batch.t), 0))
                found[b] = study.metrics(
                    batch.t, batch.q[row], batch.tau[row], commanded[row], state
                )
    return found


def _hashable(value: Any) -> Any:
    """A point's value as a key: numbers and strings with their type (True is no 1.0 to a
    check), sequences and arrays as tuples of such keys.

    Raises:
        TypeError: a value with no such key (a dict, an object without equality).
    """
    if isinstance(value, np.ndarray):
        return ("array", value.shape, tuple(_hashable(v) for v in value.ravel().tolist()))
    if isinstance(value, (list, tuple)):
        return (type(value).__name__, tuple(_hashable(v) for v in value))
    if value is None or isinstance(value, (bool, int, float, str, np.number, np.bool_)):
        return (type(value).__name__, value)
    raise TypeError(f"no key for {type(value).__name__}")


robustness.rows = robustness_rows  # type: ignore[attr-defined]
