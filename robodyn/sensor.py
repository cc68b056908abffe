"""Sensors of a sampled controller: encoder quantization, Gaussian noise and delay.

``rd.Sensor(resolution, noise, delay, seed)`` says what a sampled controller sees of the arm.
At control sample j the sensor takes the measurement

    m_j = resolution * rint(q_j / resolution) + noise * w_j,    w_j ~ N(0, 1), seeded,

of the true positions q_j (rint rounds half to even; no resolution: q_j itself; no noise:
w_j = 0), and the controller at sample k sees the measurement taken ``delay`` samples earlier,

    y_k = m_{max(k - delay, 0)}

(before ``delay`` samples have passed it sees the first measurement m_0: the sensor had been
reading the start). Its velocity is what a drive computes from the encoder,

    yd_k = (y_k - y_{k-1}) / period,    yd_0 = 0 (a drive starting from rest),

or, with ``true_velocity=True``, the true qd delayed like q: qd_{max(k - delay, 0)}.

A :class:`Sensor` only holds the settings; :meth:`Sensor.reading` makes the per-run
:class:`Reading`, which draws all the noise of the run at once from
``numpy.random.default_rng(seed)`` (so the same seed gives the same run bit for bit, however
often the controller is called) and keeps the history of what was seen.

In a batch (``rd.simulate_batch``) row b draws its noise as the single run through
``sensor.row(b)`` would: row 0 from ``default_rng(seed)`` (the sensor's own single run), row
b >= 1 from ``default_rng(numpy.random.SeedSequence(seed).spawn(b + 1)[b])``, numpy's
independent child stream b. So row b is reproduced by ``rd.simulate(arm_b, q0_b, qd0_b, ...,
sensor=sensor.row(b))``, whatever the batch's size B > b; the rows' noises are independent of
each other and of any other seed's runs and rows.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from robodyn.checks import MAX_INPUT, as_float_array, check_bool, check_int, check_time, refused

__all__ = ["Reading", "Sensor"]

#: Largest delay a sensor takes, [samples].
MAX_DELAY = 10**6

#: Smallest encoder step, [rad or m]: q / resolution stays finite for every |q| <= MAX_INPUT.
MIN_RESOLUTION = 1e-250

_Setting = float | NDArray[np.float64] | None


def _setting(value: Any, name: str, minimum: float, what: str) -> _Setting:
    """``value`` as None, a float or a read-only float64 (n,) array, each in
    [minimum, MAX_INPUT]."""
    if value is None:
        return None
    array = as_float_array(value, name)
    bound = f">= {minimum:g} and <= {MAX_INPUT:g}"
    expected = f"None, or a finite {what} {bound} (a scalar or one per joint, shape (n,))"
    if array.ndim > 1 or array.size == 0:
        raise refused(
            name,
            expected,
            f"shape {array.shape}",
            f"{name} has shape {array.shape}: expected {expected}",
        )
    if not np.isfinite(array).all() or (array > MAX_INPUT).any() or (array < minimum).any():
        raise refused(
            name,
            expected,
            repr(value)[:60],
            f"{name} must be {expected}, got {value!r:.60}",
        )
    array.flags.writeable = False
    return float(array) if array.ndim == 0 else array


def _check_length(value: _Setting, name: str, n: int) -> None:
    """Refuse a per-joint ``value`` whose length is not the joint count ``n``."""
    if isinstance(value, np.ndarray) and value.shape != (n,):
        raise refused(
            name,
            f"a scalar or shape ({n},)",
            f"shape {value.shape}",
            f"the sensor's {name} has {value.shape[0]} entries for an arm of {n} joints: "
            f"expected a scalar or shape ({n},)",
        )


class Sensor:
    """An encoder of step ``resolution``, Gaussian noise of standard deviation ``noise`` and a
    delay of ``delay`` control samples on what a sampled controller sees (see the module).

    Args:
        resolution: encoder step [rad or m], a scalar or one per joint (n,), each >= 1e-250
            (the length is checked against the arm in :meth:`reading`); None: no quantization.
        noise: standard deviation of the measurement noise [rad or m], a scalar or (n,),
            each >= 0; None (or all zero): no noise.
        delay: samples between a measurement and the control sample that sees it, an int in
            [0, 10**6] (an integral float such as 2.0 passes; a bool does not).
        seed: seed of ``numpy.random.default_rng``, an int >= 0. A batch's row b draws as the
            single run through :meth:`row` ``(b)`` (row 0: this sensor itself), so
            ``rd.simulate(arm_b, ..., sensor=sensor.row(b))`` reproduces row b of any batch.
        true_velocity: pass the true qd (delayed like q) instead of the difference of
            successive seen q over the sample period.

    Raises:
        InputError: any argument out of these.
    """

    __slots__ = ("_delay", "_noise", "_resolution", "_seed", "_spawn_key", "_true_velocity")

    def __init__(
        self,
        resolution: Any = None,
        noise: Any = None,
        delay: Any = 0,
        seed: Any = 0,
        *,
        true_velocity: Any = False,
    ) -> None:
        self._resolution = _setting(resolution, "resolution", MIN_RESOLUTION, "encoder step")
        self._noise = _setting(noise, "noise", 0.0, "standard deviation")
        self._delay = check_int(delay, "delay", 0, MAX_DELAY)
        self._seed = check_int(seed, "seed", 0)
        self._true_velocity = check_bool(true_velocity, "true_velocity")
        self._spawn_key: tuple[int, ...] = ()  # numpy spawn key: the batch rows it is (row)

    @property
    def resolution(self) -> _Setting:
        """Encoder step [rad or m]: a float, a read-only (n,) array, or None."""
        return self._resolution

    @property
    def noise(self) -> _Setting:
        """Noise standard deviation [rad or m]: a float, a read-only (n,) array, or None."""
        return self._noise

    @property
    def delay(self) -> int:
        """Delay [control samples]."""
        return self._delay

    @property
    def seed(self) -> int:
        """Seed of the noise."""
        return self._seed

    @property
    def true_velocity(self) -> bool:
        """Whether the controller sees the true qd (delayed) rather than encoder differences."""
        return self._true_velocity

    def row(self, b: Any) -> Sensor:
        """The sensor of row ``b`` of a batch run through this sensor: the same settings, and
        the noise row b draws, so ``rd.simulate(arm_b, q0_b, qd0_b, ..., sensor=sensor.row(b))``
        equals row b of ``rd.simulate_batch(..., sensor=sensor)`` for any batch of more than b
        rows (one arm or a list of arms).

        ``row(0)`` is this sensor itself; row b >= 1 draws from
        ``numpy.random.default_rng(numpy.random.SeedSequence(seed).spawn(b + 1)[b])`` (spawn
        key (b,) appended to this sensor's own: ``sensor.row(2).row(3)`` is row 3 of a batch
        run through ``sensor.row(2)``). Its repr shows it: ``Sensor(..., seed=5).row(2)``.

        Raises:
            InputError: b not an int >= 0.
        """
        b = check_int(b, "b", 0)
        if b == 0:
            return self
        other = Sensor.__new__(Sensor)
        for name in Sensor.__slots__:
            setattr(other, name, getattr(self, name))
        other._spawn_key = (*self._spawn_key, b)
        return other

    def _normals(self, shape: tuple[int, ...]) -> NDArray[np.float64]:
        """Standard normal draws of shape ``shape`` from this sensor's noise stream."""
        source = np.random.SeedSequence(self._seed, spawn_key=self._spawn_key)
        normals: NDArray[np.float64] = np.random.default_rng(source).standard_normal(shape)
        return normals

    def quantize(self, q: Any) -> NDArray[np.float64]:
        """``resolution * rint(q / resolution)`` per joint (a copy of q without a resolution),
        q of shape (n,), (B, n) or any stack (..., n) [rad or m], same shape out.

        Raises:
            InputError: q not finite real numbers, a scalar, or its last axis not matching a
                per-joint resolution's length.
        """
        value = as_float_array(q, "q")
        r = self._resolution
        if value.ndim == 0 or (isinstance(r, np.ndarray) and value.shape[-1] != r.size):
            n = "n" if not isinstance(r, np.ndarray) else str(r.size)
            raise refused(
                "q",
                f"shape ({n},), (B, {n}) or (..., {n})",
                f"shape {value.shape}",
                f"q has shape {value.shape}, expected ({n},), (B, {n}) or (..., {n})",
            )
        if not np.isfinite(value).all() or (np.abs(value) > MAX_INPUT).any():
            raise refused(
                "q",
                f"finite, magnitude <= {MAX_INPUT:g}",
                np.array2string(value, precision=4, threshold=20),
                f"q holds NaN, infinity or values beyond {MAX_INPUT:g}",
            )
        if r is None:
            return value
        quantized: NDArray[np.float64] = np.rint(value / r) * r
        return quantized

    def reading(self, n: Any, period: Any, samples: Any, rows: Any = None) -> Reading:
        """A fresh per-run :class:`Reading` for ``n`` joints, control sample period
        ``period`` [s] and ``samples`` control samples (k = 0 .. samples - 1), of one run
        (``rows`` None) or of a batch of ``rows`` runs (row b's noise that of the single run
        through :meth:`row` ``(b)``: independent per row, and not depending on ``rows``).

        Raises:
            InputError: n, samples or rows not an int >= 1, period not a time >= 1 ns, or a
                per-joint resolution or noise whose length is not n.
        """
        n = check_int(n, "n", 1)
        period = check_time(period, "period")
        samples = check_int(samples, "samples", 1)
        if rows is not None:
            rows = check_int(rows, "rows", 1)
        _check_length(self._resolution, "resolution", n)
        _check_length(self._noise, "noise", n)
        return Reading(self, n, period, samples, rows)

    def __repr__(self) -> str:
        def text(value: _Setting) -> str:
            return repr(value) if not isinstance(value, np.ndarray) else str(value.tolist())

        extra = ", true_velocity=True" if self._true_velocity else ""
        rows = "".join(f".row({b})" for b in self._spawn_key)
        return (
            f"Sensor(resolution={text(self._resolution)}, noise={text(self._noise)}, "
            f"delay={self._delay}, seed={self._seed}{extra}){rows}"
        )


class Reading:
    """What a sampled controller sees during one run (or one batch) through a
    :class:`Sensor`; made by :meth:`Sensor.reading`.

    Attributes:
        sensor: the sensor.
        n: joints; period: control sample period [s]; samples: control samples of the run;
        rows: runs of the batch (None: one run).
    """

    def __init__(
        self, sensor: Sensor, n: int, period: float, samples: int, rows: int | None
    ) -> None:
        self.sensor = sensor
        self.n = n
        self.period = period
        self.samples = samples
        self.rows = rows
        self._shape = (n,) if rows is None else (rows, n)
        self._resolution = sensor.resolution
        self._delay = sensor.delay
        self._true_velocity = sensor.true_velocity
        self._stored = 0  # control samples whose true q is in
        # the measurements m_j: the noise first, the quantized q added when sample j comes
        shape = (samples, *self._shape)
        noise = sensor.noise
        if noise is None or not np.any(noise):
            self._m = np.zeros(shape)
        elif rows is None:
            self._m = sensor._normals(shape)
            self._m *= noise
        else:  # row b as the single run through sensor.row(b)
            self._m = np.empty(shape)
            for b in range(rows):
                self._m[:, b] = sensor.row(b)._normals((samples, n))
            self._m *= noise
        self._qd = np.zeros(shape) if self._true_velocity else None
        self._zero = np.zeros(self._shape)
        self._zero.flags.writeable = False

    def seen(self, k: int, q: Any, qd: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """What the controller sees at control sample ``k``: (y_k, yd_k), each of q's shape
        (n,) or (B, n) [rad or m, rad/s or m/s], fresh arrays (see the module for y and yd).

        ``q``, ``qd`` are the true state at sample k (finite: the simulation's own). Samples
        come in order 0, 1, 2, ...; a sample already stored may be asked again, and gives the
        same answer bit for bit (the state passed again is ignored).

        Raises:
            InputError: k skips a sample or is out of [0, samples), or q, qd have the wrong
                shape.
        """
        stored = self._stored
        if type(k) is not int:
            k = self._sample(k)
        if not 0 <= k <= stored or k >= self.samples:
            self._refuse_sample(k)
        if k == stored:
            q = np.asarray(q, dtype=np.float64)
            if q.shape != self._shape:
                self._refuse_state("q", q)
            r = self._resolution
            row = self._m[k]
            row += q if r is None else np.rint(q / r) * r
            if self._qd is not None:
                qd = np.asarray(qd, dtype=np.float64)
                if qd.shape != self._shape:
                    self._refuse_state("qd", qd)
                self._qd[k] = qd
            self._stored = k + 1
        j = k - self._delay
        if j < 0:
            j = 0
        y = self._m[j].copy()
        if self._qd is not None:
            return y, self._qd[j].copy()
        if j == 0:
            return y, self._zero.copy()
        return y, (y - self._m[j - 1]) / self.period

    def measured(self, index: Any) -> NDArray[np.float64]:
        """The q seen at the control samples ``index`` (ints, each in [0, samples seen)):
        (N, n) for one run, (B, N, n) for a batch, N = len(index) [rad or m].

        Raises:
            InputError: index not a 1-D array of integers of samples already seen.
        """
        raw = np.asarray(index)
        expected = f"a 1-D array of integer control samples in [0, {self._stored})"
        if (
            raw.ndim != 1
            or raw.dtype.kind not in "iu"
            or (raw.size and not (raw.min() >= 0 and raw.max() < self._stored))
        ):
            raise refused(
                "index",
                expected,
                repr(index)[:60],
                f"index must be {expected}, got {index!r:.60}",
            )
        seen = self._m[np.maximum(raw - self._delay, 0)]
        return seen if self.rows is None else np.ascontiguousarray(seen.transpose(1, 0, 2))

    def _sample(self, k: Any) -> int:
        """``k`` as an int when it is a NumPy integer; refused otherwise."""
        if isinstance(k, np.integer):
            return int(k)
        self._refuse_sample(k)
        return -1  # not reached

    def _refuse_sample(self, k: Any) -> None:
        expected = f"an int in [0, {min(self._stored, self.samples - 1)}]"
        raise refused(
            "k",
            expected,
            repr(k)[:60],
            f"control sample k must be {expected} (samples come in order; one already seen "
            f"may be asked again), got {k!r:.60}",
        )

    def _refuse_state(self, name: str, value: NDArray[np.float64]) -> None:
        raise refused(
            name,
            f"shape {self._shape}",
            f"shape {value.shape}",
            f"{name} has shape {value.shape}, expected {self._shape}",
        )

    def __repr__(self) -> str:
        rows = "" if self.rows is None else f", rows={self.rows}"
        return (
            f"<Reading of {self.sensor!r}: n={self.n}, period={self.period:g} s, "
            f"samples={self.samples}{rows}, seen {self._stored}>"
        )
