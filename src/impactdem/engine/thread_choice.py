"""Thread count chosen between compiled chunks from the measured speed (the default run).

With no thread count asked for, a parallel step on a shared or small machine may be faster or
slower than one thread, and which one changes during a run as other jobs start and stop: the
Taylor bar at K = 24 ran 1.8x faster on two threads of an idle 2-core machine and 4x slower
when another job took a core (docs/performance.md, "Threads chosen by measurement"). So the run
measures. The parallel step module gives the same positions bit for bit at any thread count
(tests/test_threads.py), so switching between chunks changes the speed only, never the motion;
the energies differ at round-off (per-thread sums in the stress update).

Policy (a two-armed bandit with re-probing): the first chunk warms the thread pool and is not
timed; then ``samples`` chunks at every thread, ``samples`` at one, and the faster (the best wall
per step of its samples) runs ``hold`` chunks before both are probed again. A probe that keeps
the choice doubles the hold (up to ``max_hold``), one that changes it resets the hold, so a
probe of the slower count costs a few per cent of a long run at most (a probe at the slow count
can cost 4x a chunk when another job holds a core).
"""

from __future__ import annotations

import math
import time

import numba


class ThreadChoice:
    """Between-chunk choice of 1 or ``most`` threads by measured wall time per step."""

    def __init__(self, most: int, samples: int = 2, hold: int = 16, max_hold: int = 512):
        self.most = int(most)
        self.samples = int(samples)
        self.min_hold = self.hold = int(hold)
        self.max_hold = int(max_hold)
        self.steps_at = {1: 0, self.most: 0}
        self._best = {1: math.inf, self.most: math.inf}
        self._last: int | None = None
        # (thread count, timed) per coming chunk: the warm-up, then the first probe
        self._plan = [(self.most, False)] + self._probe()
        self._now = (self.most, False)
        self._t0 = 0.0

    def _probe(self) -> list[tuple[int, bool]]:
        return [(self.most, True)] * self.samples + [(1, True)] * self.samples

    def before_chunk(self) -> None:
        if not self._plan:  # a probe is complete: hold the faster count, then probe again
            n = 1 if self._best[1] < self._best[self.most] else self.most
            self.hold = self.min_hold if n != self._last else min(2 * self.hold, self.max_hold)
            self._last = n
            self._best = {1: math.inf, self.most: math.inf}
            self._plan = [(n, False)] * self.hold + self._probe()
        self._now = self._plan.pop(0)
        numba.set_num_threads(self._now[0])
        self._t0 = time.perf_counter()

    def after_chunk(self, steps: int) -> None:
        wall = time.perf_counter() - self._t0
        n, timed = self._now
        self.steps_at[n] += int(steps)
        if timed and steps > 0:
            self._best[n] = min(self._best[n], wall / steps)

    def choice(self) -> int:
        """The count held since the last completed probe (all threads before the first)."""
        return self.most if self._last is None else self._last

    def restore(self) -> None:
        """Leave numba at the count the run started with."""
        numba.set_num_threads(self.most)
