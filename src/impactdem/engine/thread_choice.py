"""Thread count chosen between compiled chunks from the measured speed (the default run).

With no thread count asked for, a parallel step on a shared or small machine may be faster or
slower than one thread, and which one changes during a run as other jobs start and stop: the
Taylor bar at K = 24 ran 1.8x faster on two threads of an idle 2-core machine and 4x slower
when another job took a core (docs/performance.md, "Threads chosen by measurement"). So the run
measures. The parallel step module gives the same positions bit for bit at any thread count
(tests/test_threads.py), so switching between chunks changes the speed only, never the motion;
the energies differ at round-off (per-thread sums in the stress update).

Policy (a two-armed bandit with re-probing): a short warm-up piece (the thread pool starts, not
timed), then ``samples`` pieces of ``probe_steps`` steps at every thread and at one, alternated
so that a burst of load hits both. All threads are chosen only when their best wall per step
beats one thread's by ``margin`` (one thread is the safe side: a wrong choice of two threads on
a loaded machine costs far more than a wrong choice of one); the choice runs the next ``hold``
chunks, then both are probed again. A probe that keeps the choice doubles the hold (up to
``max_hold``), one that changes it resets it, and a held chunk slower per step than the other
count's last probe by ``margin`` ends the hold at once (the load changed). The pieces are cut
out of the engine's chunks at the chunk's own dt (the run goes on with the rest of the chunk at
the same dt), so where the probes fall does not change the motion: a run gives the same
positions whatever was chosen. Probes are short because on a loaded machine a step at the slow
count was measured 6-17x one at the fast count (docs/performance.md, "Threads chosen by
measurement").
"""

from __future__ import annotations

import math
import time

import numba


class ThreadChoice:
    """Between-chunk choice of 1 or ``most`` threads by measured wall time per step."""

    def __init__(self, most: int, samples: int = 2, hold: int = 16, max_hold: int = 512,
                 probe_steps: int = 16, margin: float = 1.15):
        self.most = int(most)
        self.margin = float(margin)
        self.samples = int(samples)
        self.min_hold = self.hold = int(hold)
        self.max_hold = int(max_hold)
        self.probe_steps = int(probe_steps)
        self.steps_at = {1: 0, self.most: 0}
        self._best = {1: math.inf, self.most: math.inf}
        self._last: int | None = None
        self._other = math.inf  # the other count's best wall per step at the last probe
        # coming pieces: (thread count, timed) for the warm-up and the probes, None for a
        # held chunk
        self._plan: list = [(self.most, False)] + self._probe()
        self._now = (self.most, False)
        self._t0 = 0.0

    def _probe(self) -> list:
        return [(self.most, True), (1, True)] * self.samples

    def before_chunk(self, steps: int) -> int:
        """Set the thread count of the coming piece of a chunk of ``steps`` steps; returns the
        steps to take in it (``steps`` when holding, at most ``probe_steps`` in a probe)."""
        if not self._plan:  # a probe is complete: hold the faster count, then probe again
            n = self.most if self._best[self.most] * self.margin < self._best[1] else 1
            self.hold = self.min_hold if n != self._last else min(2 * self.hold, self.max_hold)
            self._last = n
            self._other = self._best[self.most if n == 1 else 1]
            self._best = {1: math.inf, self.most: math.inf}
            self._plan = [None] * self.hold + self._probe()
        piece = self._plan.pop(0)
        self._now = (self._last, False) if piece is None else piece
        numba.set_num_threads(self._now[0])
        self._t0 = time.perf_counter()
        return steps if piece is None else min(steps, self.probe_steps)

    def after_chunk(self, steps: int) -> None:
        wall = time.perf_counter() - self._t0
        n, timed = self._now
        self.steps_at[n] += int(steps)
        if steps <= 0:
            return
        if timed:
            self._best[n] = min(self._best[n], wall / steps)
        elif self._last is not None and wall / steps > self.margin * self._other:
            # the held count is now slower than the other was: probe at once
            self._plan = [p for p in self._plan if p is not None]

    def choice(self) -> int:
        """The count held since the last completed probe (all threads before the first)."""
        return self.most if self._last is None else self._last

    def restore(self) -> None:
        """Leave numba at the count the run started with."""
        numba.set_num_threads(self.most)
