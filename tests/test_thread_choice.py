"""The run's choice of thread count between chunks (engine/thread_choice.py), on a fake clock.

The policy must find the faster count from measured chunk times, follow a change of load
(another job taking a core makes two threads slower), and spend few chunks probing the slower
count once the choice is stable (the hold doubles)."""

from __future__ import annotations

import pytest

from impactdem.engine import thread_choice


class FakeMachine:
    """Chunk wall time per step at each thread count; records the counts numba was given."""

    def __init__(self, monkeypatch, cost):
        self.cost = dict(cost)
        self.now = 0.0
        self.counts = []
        monkeypatch.setattr(thread_choice.time, "perf_counter", lambda: self.now)
        monkeypatch.setattr(thread_choice.numba, "set_num_threads", self.counts.append)

    def chunks(self, choice, n, steps=200):
        for _ in range(n):
            choice.before_chunk()
            self.now += self.cost[self.counts[-1]] * steps
            choice.after_chunk(steps)
        return self.counts[-n:]


def test_picks_the_faster_count_and_follows_the_load(monkeypatch):
    m = FakeMachine(monkeypatch, {1: 2.0, 2: 1.1})  # idle machine: 2 threads 1.8x faster
    c = thread_choice.ThreadChoice(2)
    m.chunks(c, 5)  # warm-up + probe of both
    assert c.choice() == 2
    assert m.chunks(c, 10) == [2] * 10  # 10 of the first hold of 16
    m.cost = {1: 2.0, 2: 8.0}  # another job takes a core: 2 threads 4x slower
    m.chunks(c, 6 + 2 * c.samples + 1)  # the rest of the hold of 16, the probe, a new hold
    assert c.choice() == 1 and c.hold == c.min_hold  # changed: the hold starts again
    assert m.chunks(c, 10) == [1] * 10
    assert c.steps_at[1] > 0 and c.steps_at[2] > 0


def test_stable_choice_probes_ever_less_often(monkeypatch):
    """A probe that keeps the choice doubles the hold up to max_hold: over a long run at a fixed
    load the slower count takes a small share of the chunks."""
    m = FakeMachine(monkeypatch, {1: 1.0, 2: 4.0})
    c = thread_choice.ThreadChoice(2, samples=2, hold=16, max_hold=512)
    counts = m.chunks(c, 4000)
    slow = counts.count(2) / len(counts)
    # probes of 2 chunks at the slow count after holds of 16, 32, ... 512, then every 512
    assert slow < 0.01
    assert c.hold == 512


@pytest.mark.parametrize("most", [2, 4])
def test_restore_leaves_the_starting_count(monkeypatch, most):
    m = FakeMachine(monkeypatch, {1: 1.0, most: 3.0})
    c = thread_choice.ThreadChoice(most)
    m.chunks(c, 30)
    c.restore()
    assert m.counts[-1] == most
