"""Threads that never slow a call: :class:`ThreadChoice` picks, for each kind of stacked
call and size, whether ``rd.set_threads(k)``'s k threads or one thread run it faster now.

Pinocchio's ``rneaInParallel`` / ``abaInParallel`` are OpenMP loops whose threads spin at a
barrier. On an idle machine two threads nearly halve a large block; beside a busy process one
of them waits for a core at every call and the pair runs 2.4-4x slower than one thread
(measured here), while passive waiting (``OMP_WAIT_POLICY=PASSIVE``) loses the gain on an idle
machine. So the choice is measured: the first calls of each kind and size alternate one and k
threads and the faster (by the median time) is used; a k-thread call that took twice the
one-thread call ends the measurement at once. The choice is measured again after ``every``
calls, an interval that doubles (up to 8 times) while the choice stays the same; and while k
threads are in use each call is timed against the time measured for them: three calls in a
row 1.5x slower than that (a neighbour took a core) measure again at once. So a neighbour
that starts or stops is followed within a few calls or a few thousand, and the measuring
costs well under 1 %.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Hashable
from typing import Any

from robodyn.checks import check_int

#: Calls of each thread count per measurement.
PROBES = 3
#: Calls before the first re-measurement (of one kind and size).
EVERY = 256


class _Key:
    """The measurement state of one kind and size of call."""

    __slots__ = ("chosen", "interval", "next", "calls", "times", "reference", "strikes")

    def __init__(self, every: int) -> None:
        self.chosen = 0  # 0: not chosen yet
        self.interval, self.next, self.calls = every, 0, 0
        self.times: dict[int, list[float]] = {}
        self.reference, self.strikes = 0.0, 0  # the chosen count's measured time, slow calls


class ThreadChoice:
    """The thread count for each (kind, size) of call, measured as it runs (see the module):
    ``probes`` calls of each count per measurement, ``every`` calls before the first
    re-measurement.

    Raises:
        InputError: probes or every not an integer >= 1.
    """

    def __init__(self, probes: int = PROBES, every: int = EVERY) -> None:
        self.probes = check_int(probes, "probes", minimum=1, maximum=10**6)
        self.every = check_int(every, "every", minimum=1, maximum=10**9)
        self._keys: dict[Hashable, _Key] = {}

    def chosen(self, key: Hashable) -> int:
        """The thread count in use for ``key`` (0: not measured yet)."""
        state = self._keys.get(key)
        return state.chosen if state else 0

    def run(self, key: Hashable, threads: int, call: Callable[[int], Any]) -> Any:
        """``call(count)`` with the count for ``key``: ``threads`` or 1 (``threads`` <= 1: 1)."""
        if threads <= 1:
            return call(1)
        state = self._keys.get(key)
        if state is None:
            state = self._keys[key] = _Key(self.every)
        state.calls += 1
        if state.calls < state.next and state.chosen == 1:
            return call(1)
        if state.calls < state.next and state.chosen == threads:
            start = time.perf_counter()
            out = call(threads)
            if time.perf_counter() - start > 1.5 * state.reference:
                state.strikes += 1
                if state.strikes >= 3:  # slower than measured: a neighbour took a core
                    state.next, state.interval = state.calls + 1, self.every // 2
            else:
                state.strikes = 0
            return out
        times = state.times
        count = 1 if len(times.get(1, ())) <= len(times.get(threads, ())) else threads
        start = time.perf_counter()
        out = call(count)
        times.setdefault(count, []).append(time.perf_counter() - start)
        one, many = times.get(1, []), times.get(threads, [])
        if count == threads and many[-1] > 2.0 * one[-1]:
            self._decide(state, 1, 0.0)  # k threads lose badly: no need to measure more
        elif len(many) >= self.probes:
            best_one, best_many = statistics.median(one), statistics.median(many)
            self._decide(state, threads if best_many < best_one else 1, best_many)
        return out

    def _decide(self, state: _Key, count: int, reference: float) -> None:
        same = count == state.chosen
        state.interval = min(state.interval * 2, 8 * self.every) if same else self.every
        state.chosen, state.next, state.times = count, state.calls + state.interval, {}
        state.reference, state.strikes = reference, 0
