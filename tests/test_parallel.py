"""ThreadChoice: k threads where they run faster, one where they do not, measured as it runs."""

import numpy as np
import pytest

import robodyn as rd
from robodyn.parallel import EVERY, PROBES, ThreadChoice


class Clock:
    """A call whose duration per thread count is set by the test, on a fake clock."""

    def __init__(self, monkeypatch, seconds):
        self.now, self.seconds, self.counts = 0.0, seconds, []
        monkeypatch.setattr("robodyn.parallel.time.perf_counter", lambda: self.now)

    def __call__(self, count):
        self.counts.append(count)
        self.now += self.seconds[count]
        return count


@pytest.mark.parametrize("faster", [1, 2])
def test_the_faster_count_is_chosen_and_kept(monkeypatch, faster):
    slower = 3 - faster
    clock = Clock(monkeypatch, {faster: 1e-3, slower: 1.5e-3})
    choice = ThreadChoice()
    for _ in range(100):
        choice.run("aba", 2, clock)
    assert choice.chosen("aba") == faster
    measuring = clock.counts[: 2 * PROBES]
    assert sorted(set(measuring)) == [1, 2]  # both were measured ...
    assert set(clock.counts[2 * PROBES :]) == {faster}  # ... then the faster one used


def test_a_badly_losing_thread_count_ends_the_measurement_at_once(monkeypatch):
    clock = Clock(monkeypatch, {1: 1e-3, 2: 5e-3})  # a busy neighbour: 2 threads 5x slower
    choice = ThreadChoice()
    for _ in range(EVERY):
        choice.run("rnea", 2, clock)
    assert clock.counts[:2] == [1, 2] and clock.counts.count(2) == 1


def test_the_choice_follows_a_change_and_measures_less_while_it_holds(monkeypatch):
    clock = Clock(monkeypatch, {1: 1e-3, 2: 0.6e-3})
    choice = ThreadChoice()
    for _ in range(EVERY * 8):
        choice.run("aba", 2, clock)
    assert choice.chosen("aba") == 2
    ones_while_idle = clock.counts.count(1)
    assert ones_while_idle <= 4 * PROBES  # re-measured at doubling intervals: a few probes
    clock.seconds = {1: 1e-3, 2: 4e-3}  # a neighbour starts
    for _ in range(EVERY * 64 + 10):
        choice.run("aba", 2, clock)
    assert choice.chosen("aba") == 1


def test_one_thread_asked_is_one_thread(monkeypatch):
    clock = Clock(monkeypatch, {1: 1e-3, 2: 1e-4})
    choice = ThreadChoice()
    for _ in range(50):
        choice.run("aba", 1, clock)
    assert set(clock.counts) == {1}


def test_stacked_calls_with_threads_answer_as_with_one():
    arm = rd.load("ur5")
    rng = np.random.default_rng(0)
    Q, QD, QDD = (rng.uniform(-1, 1, (300, 6)) for _ in range(3))
    previous = rd.set_threads(1)
    try:
        one = arm.inverse_dynamics(Q, QD, QDD), arm.forward_dynamics(Q, QD, QDD)
        rd.set_threads(2)
        for _ in range(20):  # through the measurement and past it
            two = arm.inverse_dynamics(Q, QD, QDD), arm.forward_dynamics(Q, QD, QDD)
            np.testing.assert_array_equal(two[0], one[0])
            np.testing.assert_array_equal(two[1], one[1])
    finally:
        rd.set_threads(previous)


def test_a_neighbour_that_starts_is_followed_within_a_few_calls(monkeypatch):
    clock = Clock(monkeypatch, {1: 1e-3, 2: 0.6e-3})
    choice = ThreadChoice()
    for _ in range(EVERY * 40):  # long enough for the longest interval between measurements
        choice.run("aba", 2, clock)
    assert choice.chosen("aba") == 2
    clock.seconds = {1: 1e-3, 2: 3e-3}  # a neighbour takes a core: 2 threads 3x slower
    for _ in range(3 + 2 * PROBES):
        choice.run("aba", 2, clock)
    assert choice.chosen("aba") == 1
