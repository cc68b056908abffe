"""rd.Sensor (robodyn.sensor): encoder quantization, seeded Gaussian noise, delay, encoder
velocity. Oracles are the definitions: multiples of the step within half a step, the state k
samples old, the noise's sample statistics, differences over the period."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robodyn.errors import InputError
from robodyn.sensor import Reading, Sensor

T = 1e-3  # control period [s]


def run(reading: Reading, Q: np.ndarray, QD: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    """Feed the true states Q (K, ...) through ``reading``; the seen (y, yd) stacked."""
    QD = np.zeros_like(Q) if QD is None else QD
    seen = [reading.seen(k, Q[k], QD[k]) for k in range(len(Q))]
    return np.array([s[0] for s in seen]), np.array([s[1] for s in seen])


def assert_on_grid(out: np.ndarray, q: np.ndarray, r: np.ndarray | float) -> None:
    """``out`` holds integer multiples of the step r within half a step of q."""
    ratio = out / r
    assert np.all(np.abs(ratio - np.rint(ratio)) <= 1e-9 * np.maximum(1.0, np.abs(ratio)))
    assert np.all(np.abs(out - q) <= 0.5 * np.asarray(r) * (1 + 1e-12))


@pytest.mark.parametrize("shape", [(4,), (7, 4)])
def test_quantize_is_a_multiple_of_the_step_within_half_a_step(shape: tuple[int, ...]) -> None:
    rng = np.random.default_rng(1)
    q = rng.uniform(-7, 7, shape)
    for r in (2 * math.pi / 2**14, 1e-3, rng.uniform(1e-4, 1e-1, 4)):
        out = Sensor(resolution=r).quantize(q)
        assert out.shape == q.shape
        assert_on_grid(out, q, r)
        assert np.abs(out - q).max() > 0.1 * np.min(r)  # it did quantize
    assert np.array_equal(Sensor().quantize(q), q)  # no resolution: the identity


def test_quantize_rounds_to_the_nearest_step() -> None:
    r = 0.25
    q = np.array([0.1, 0.13, -0.37, 1.0])
    assert np.array_equal(Sensor(resolution=r).quantize(q), [0.0, 0.25, -0.25, 1.0])


@pytest.mark.parametrize("delay", [0, 1, 5])
def test_a_delay_shows_the_position_delay_samples_old(delay: int) -> None:
    rng = np.random.default_rng(2)
    Q = rng.normal(size=(40, 3))
    y, _ = run(Sensor(delay=delay).reading(3, T, 40), Q)
    old = np.maximum(np.arange(40) - delay, 0)  # before `delay` samples: the first one
    assert np.array_equal(y, Q[old])


def test_delayed_quantized_noisy_measurement_is_the_measurement_taken_delay_earlier() -> None:
    rng = np.random.default_rng(3)
    Q = rng.normal(size=(30, 2))
    sensor = Sensor(resolution=1e-2, noise=1e-3, delay=4, seed=9)
    undelayed, _ = run(Sensor(resolution=1e-2, noise=1e-3, seed=9).reading(2, T, 30), Q)
    y, _ = run(sensor.reading(2, T, 30), Q)
    assert np.array_equal(y, undelayed[np.maximum(np.arange(30) - 4, 0)])
    noiseless, _ = run(Sensor(resolution=1e-2).reading(2, T, 30), Q)
    assert_on_grid(noiseless, Q, 1e-2)
    assert 0 < np.abs(undelayed - noiseless).max() < 6e-3  # the noise is on top, of std 1e-3


def test_the_noise_has_the_standard_deviation_asked_and_mean_zero() -> None:
    K, sigma = 20000, np.array([1e-3, 0.2, 0.0])
    y, _ = run(Sensor(noise=sigma, seed=4).reading(3, T, K), np.zeros((K, 3)))
    w = y[:, :2]
    # the std estimator's own std is sigma / sqrt(2 K), the mean's sigma / sqrt(K)
    assert np.all(np.abs(w.std(axis=0, ddof=1) - sigma[:2]) < 5 * sigma[:2] / math.sqrt(2 * K))
    assert np.all(np.abs(w.mean(axis=0)) < 5 * sigma[:2] / math.sqrt(K))
    assert np.array_equal(y[:, 2], np.zeros(K))  # a joint of std 0 has none
    assert abs(np.corrcoef(w[:-1, 0], w[1:, 0])[0, 1]) < 5 / math.sqrt(K)  # white


def test_same_seed_same_readings_bit_for_bit_other_seed_other() -> None:
    rng = np.random.default_rng(5)
    Q, QD = rng.normal(size=(50, 6)), rng.normal(size=(50, 6))
    sensor = Sensor(resolution=1e-3, noise=1e-3, delay=2, seed=11)
    first = run(sensor.reading(6, T, 50), Q, QD)
    again = run(sensor.reading(6, T, 50), Q, QD)  # a fresh reading of the same sensor
    twin = run(Sensor(resolution=1e-3, noise=1e-3, delay=2, seed=11).reading(6, T, 50), Q, QD)
    other = run(Sensor(resolution=1e-3, noise=1e-3, delay=2, seed=12).reading(6, T, 50), Q, QD)
    for a, b in zip(first, again, strict=True):
        assert a.tobytes() == b.tobytes()
    for a, b in zip(first, twin, strict=True):
        assert a.tobytes() == b.tobytes()
    assert not np.array_equal(first[0], other[0])


def test_the_noise_does_not_depend_on_how_long_the_run_is_asked() -> None:
    Q = np.zeros((30, 2))
    long, _ = run(Sensor(noise=1.0, seed=6).reading(2, T, 30), Q)
    again, _ = run(Sensor(noise=1.0, seed=6).reading(2, T, 30), Q)
    assert np.array_equal(long, again)
    for rows, Qs in ((None, Q), (3, np.zeros((30, 3, 2)))):
        whole, _ = run(Sensor(noise=1.0, seed=6).reading(2, T, 30, rows), Qs)
        short, _ = run(Sensor(noise=1.0, seed=6).reading(2, T, 10, rows), Qs[:10])
        assert np.array_equal(short, whole[:10])  # a shorter run sees the start of a longer


@pytest.mark.parametrize("delay", [0, 3])
def test_velocity_is_the_difference_of_seen_positions_over_the_period(delay: int) -> None:
    v, r, K = np.array([0.7123, -2.3457]), 1e-4, 400
    t = T * np.arange(K)
    Q = np.outer(t, v)  # a ramp
    y, yd = run(Sensor(resolution=r, delay=delay).reading(2, T, K), Q, np.tile(v, (K, 1)))
    assert_on_grid(y, Q[np.maximum(np.arange(K) - delay, 0)], r)
    assert np.array_equal(yd[: delay + 1], np.zeros((delay + 1, 2)))  # from rest
    assert np.array_equal(yd[1:], (y[1:] - y[:-1]) / T)
    # over the run the encoder differences average to the ramp's speed within a step
    span = T * (K - 1 - delay)
    assert np.all(np.abs(yd.sum(axis=0) * T / span - v) <= r / span * (1 + 1e-9))
    # a single difference is off by up to one step per period
    assert np.all(np.abs(yd[delay + 1 :] - v) <= r / T * (1 + 1e-9))
    assert np.abs(yd[delay + 1 :] - v).max() > 0.1 * r / T  # and quantization shows


def test_true_velocity_passes_qd_delayed_like_q() -> None:
    rng = np.random.default_rng(7)
    Q, QD = rng.normal(size=(25, 3)), rng.normal(size=(25, 3))
    sensor = Sensor(resolution=1e-2, noise=1e-3, delay=2, true_velocity=True)
    y, yd = run(sensor.reading(3, T, 25), Q, QD)
    assert np.array_equal(yd, QD[np.maximum(np.arange(25) - 2, 0)])
    measured_only, _ = run(Sensor(resolution=1e-2, noise=1e-3, delay=2).reading(3, T, 25), Q)
    assert np.array_equal(y, measured_only)  # q is seen the same way


def test_batch_rows_follow_the_same_rules_with_independent_noise() -> None:
    B, K, n = 4, 3000, 2
    rng = np.random.default_rng(8)
    Q = rng.normal(size=(K, B, n))
    sensor = Sensor(resolution=1e-3, noise=1e-2, delay=3, seed=3)
    reading = sensor.reading(n, T, K, rows=B)
    y, yd = run(reading, Q)
    assert y.shape == yd.shape == (K, B, n)
    assert np.array_equal(yd[1:], (y[1:] - y[:-1]) / T)
    exact = run(Sensor(resolution=1e-3, delay=3).reading(n, T, K, rows=B), Q)[0]
    assert np.array_equal(exact, sensor.quantize(Q[np.maximum(np.arange(K) - 3, 0)]))
    w = (y - exact).reshape(K, B * n)  # the noise of every row and joint
    correlation = np.corrcoef(w.T)[np.triu_indices(B * n, 1)]
    assert np.abs(correlation).max() < 5 / math.sqrt(K)
    assert np.all(np.abs(w.std(axis=0, ddof=1) - 1e-2) < 5 * 1e-2 / math.sqrt(2 * K) + 1e-3)
    measured = reading.measured(np.arange(K))
    assert measured.shape == (B, K, n)
    assert np.array_equal(measured, y.transpose(1, 0, 2))


@pytest.mark.parametrize("delay", [0, 1])
def test_asking_a_sample_again_gives_the_same_answer(delay: int) -> None:
    rng = np.random.default_rng(9)
    Q, QD = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
    sensor = Sensor(resolution=1e-3, noise=1e-3, delay=delay, seed=1)
    expected = run(sensor.reading(3, T, 4), Q, QD)
    reading = sensor.reading(3, T, 4)
    for k in range(4):
        first = reading.seen(k, Q[k], QD[k])
        first[0][:] = 99.0  # a controller scribbling on what it got changes nothing
        for _ in range(2):  # the state passed again is ignored
            again = reading.seen(k, rng.normal(size=3), rng.normal(size=3))
            assert again[0].tobytes() == expected[0][k].tobytes()
            assert again[1].tobytes() == expected[1][k].tobytes()
    assert reading.seen(np.int64(3), Q[0], QD[0])[0].tobytes() == expected[0][3].tobytes()
    assert np.array_equal(reading.measured(np.arange(4)), expected[0])


def test_measured_is_what_was_seen() -> None:
    rng = np.random.default_rng(10)
    Q = rng.normal(size=(20, 2))
    reading = Sensor(resolution=1e-2, noise=1e-3, delay=2).reading(2, T, 20)
    y, _ = run(reading, Q)
    index = np.array([0, 0, 5, 19, 3])
    assert np.array_equal(reading.measured(index), y[index])
    assert reading.measured(np.arange(0)).shape == (0, 2)


def test_repr_says_the_settings() -> None:
    text = repr(Sensor(resolution=[1e-3, 2e-3], noise=0.5, delay=2, seed=3, true_velocity=True))
    assert text == (
        "Sensor(resolution=[0.001, 0.002], noise=0.5, delay=2, seed=3, true_velocity=True)"
    )
    assert repr(Sensor()) == "Sensor(resolution=None, noise=None, delay=0, seed=0)"
    assert "rows=2" in repr(Sensor().reading(2, T, 5, rows=2))


def test_settings_are_kept_and_read_only() -> None:
    sensor = Sensor(resolution=[1e-3, 2e-3], noise=0.1, delay=2.0, seed=np.int64(4))
    assert sensor.delay == 2 and isinstance(sensor.delay, int)  # an integral float passes
    assert sensor.seed == 4 and sensor.noise == 0.1 and sensor.true_velocity is False
    resolution = sensor.resolution
    assert isinstance(resolution, np.ndarray)
    with pytest.raises(ValueError):
        resolution[0] = 1.0


BAD_SETTINGS = [
    {"resolution": "1e-3"},
    {"resolution": math.nan},
    {"resolution": math.inf},
    {"resolution": 0.0},
    {"resolution": -1e-3},
    {"resolution": 1e-300},
    {"resolution": True},
    {"resolution": [1e-3, True]},
    {"resolution": [[1e-3]]},
    {"resolution": []},
    {"resolution": [1e-3, math.nan]},
    {"noise": "0.1"},
    {"noise": -0.1},
    {"noise": math.nan},
    {"noise": 1e60},
    {"noise": False},
    {"noise": [0.1, -1.0]},
    {"noise": 1j},
    {"delay": -1},
    {"delay": 2.5},
    {"delay": True},
    {"delay": "2"},
    {"delay": math.nan},
    {"delay": 10**6 + 1},
    {"delay": None},
    {"seed": -1},
    {"seed": 1.5},
    {"seed": True},
    {"seed": "0"},
    {"seed": None},
    {"true_velocity": 1},
    {"true_velocity": "yes"},
    {"true_velocity": None},
]


@pytest.mark.parametrize("settings", BAD_SETTINGS, ids=lambda s: repr(s))
def test_bad_settings_are_input_errors(settings: dict[str, object]) -> None:
    (argument,) = settings
    with pytest.raises(InputError) as caught:
        Sensor(**settings)  # type: ignore[arg-type]
    assert caught.value.argument == argument
    assert argument in str(caught.value)


@pytest.mark.parametrize(
    "arguments, argument",
    [
        ((0, T, 10), "n"),
        ((2.5, T, 10), "n"),
        (("2", T, 10), "n"),
        ((True, T, 10), "n"),
        ((2, 0.0, 10), "period"),
        ((2, -T, 10), "period"),
        ((2, math.nan, 10), "period"),
        ((2, "1e-3", 10), "period"),
        ((2, True, 10), "period"),
        ((2, T, 0), "samples"),
        ((2, T, 1.5), "samples"),
        ((2, T, None), "samples"),
        ((2, T, 10, 0), "rows"),
        ((2, T, 10, True), "rows"),
        ((2, T, 10, "3"), "rows"),
        ((3, T, 10), "resolution"),
    ],
)
def test_bad_reading_arguments_are_input_errors(arguments: tuple, argument: str) -> None:
    with pytest.raises(InputError) as caught:
        Sensor(resolution=[1e-3, 1e-3]).reading(*arguments)
    assert caught.value.argument == argument


def test_per_joint_lengths_are_checked_against_the_joint_count() -> None:
    with pytest.raises(InputError, match="3 entries for an arm of 2 joints") as caught:
        Sensor(noise=[0.1, 0.1, 0.1]).reading(2, T, 10)
    assert caught.value.argument == "noise"
    Sensor(noise=[0.1, 0.1, 0.1]).reading(3, T, 10)  # the right length passes


def test_bad_samples_and_states_are_input_errors() -> None:
    reading = Sensor(resolution=1e-3, true_velocity=True).reading(2, T, 3)
    q = np.zeros(2)
    for k in (1, -1, 3, 0.0, "0", None, True):  # skipping a sample, out of range, not an int
        with pytest.raises(InputError) as caught:
            reading.seen(k, q, q)  # type: ignore[arg-type]
        assert caught.value.argument == "k"
    for bad, argument in (((np.zeros(3), q), "q"), ((q, np.zeros((1, 2))), "qd")):
        with pytest.raises(InputError) as caught:
            reading.seen(0, *bad)
        assert caught.value.argument == argument
    batch = Sensor().reading(2, T, 3, rows=2)
    with pytest.raises(InputError):
        batch.seen(0, q, q)  # a single state for a batch of two is not broadcast
    reading.seen(0, q, q)
    reading.seen(1, q, q)
    reading.seen(2, q, q)
    with pytest.raises(InputError):
        reading.seen(3, q, q)  # past the run
    for index in (np.array([3]), np.array([-1]), np.array([0.0]), np.zeros((1, 1), int), "0"):
        with pytest.raises(InputError) as caught:
            reading.measured(index)
        assert caught.value.argument == "index"


@pytest.mark.parametrize(
    "q", [np.zeros(3), np.zeros((2, 2, 3)), np.float64(0.0), "x", [0.0, math.nan], [0.0, True]]
)
def test_bad_positions_to_quantize_are_input_errors(q: object) -> None:
    with pytest.raises(InputError):
        Sensor(resolution=[1e-3, 1e-3]).quantize(q)
