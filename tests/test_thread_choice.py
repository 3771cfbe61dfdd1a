"""The run's choice of thread count between chunks (engine/thread_choice.py), on a fake clock.

The policy must find the faster count from measured pieces, follow a change of load (another
job taking a core makes two threads slower), keep its probes short, and probe the slower count
ever less often once the choice is stable (the hold doubles). That the motion does not depend
on the choice is tests/test_threads.py's (the run cut into pieces, bit for bit)."""

from __future__ import annotations

import pytest

from impactdem.engine import thread_choice


class FakeMachine:
    """Wall time per step at each thread count; records (count, steps) of every piece."""

    def __init__(self, monkeypatch, cost):
        self.cost = dict(cost)
        self.now = 0.0
        self.counts = []
        self.pieces = []
        monkeypatch.setattr(thread_choice.time, "perf_counter", lambda: self.now)
        monkeypatch.setattr(thread_choice.numba, "set_num_threads", self.counts.append)

    def chunks(self, choice, n, steps=200):
        """Run ``n`` engine chunks of ``steps`` steps, each in the pieces the choice asks."""
        first = len(self.pieces)
        for _ in range(n):
            todo = steps
            while todo > 0:
                m = choice.before_chunk(todo)
                assert 1 <= m <= todo
                self.now += self.cost[self.counts[-1]] * m
                choice.after_chunk(m)
                self.pieces.append((self.counts[-1], m))
                todo -= m
        return self.pieces[first:]


def test_picks_the_faster_count_and_follows_the_load(monkeypatch):
    m = FakeMachine(monkeypatch, {1: 2.0, 2: 1.1})  # idle machine: 2 threads 1.8x faster
    c = thread_choice.ThreadChoice(2, samples=2, hold=16, probe_steps=16)
    first = m.chunks(c, 1)
    # warm-up and four probe pieces of 16 steps (alternated), then the rest of the chunk
    assert first == [(2, 16), (2, 16), (1, 16), (2, 16), (1, 16), (2, 120)]
    assert c.choice() == 2
    assert {p[0] for p in m.chunks(c, 10)} == {2}
    m.cost = {1: 2.0, 2: 8.0}  # another job takes a core: 2 threads 4x slower
    # the held chunk is slower than one thread was: the hold ends, the next chunk probes
    m.chunks(c, 2)
    assert c.choice() == 1 and c.hold == c.min_hold  # changed: the hold starts again
    assert {p[0] for p in m.chunks(c, 10)} == {1}
    assert c.steps_at[1] > 0 and c.steps_at[2] > 0


def test_two_threads_must_win_by_the_margin(monkeypatch):
    """Two threads only 10 % faster than one (within the noise of short probes): one thread,
    the side on which a wrong choice costs little."""
    m = FakeMachine(monkeypatch, {1: 1.1, 2: 1.0})
    c = thread_choice.ThreadChoice(2, margin=1.15)
    m.chunks(c, 3)
    assert c.choice() == 1


def test_stable_choice_probes_ever_less_often(monkeypatch):
    """A probe that keeps the choice doubles the hold up to max_hold: over a long run at a fixed
    load the slower count takes a tiny share of the steps (probes of 2 x 16 steps after holds of
    16, 32, ..., 512 chunks of 200)."""
    m = FakeMachine(monkeypatch, {1: 1.0, 2: 4.0})
    c = thread_choice.ThreadChoice(2, samples=2, hold=16, max_hold=512, probe_steps=16)
    pieces = m.chunks(c, 4000)
    slow = sum(s for n, s in pieces if n == 2) / sum(s for _, s in pieces)
    # holds of 16 + 32 + ... + 512 = 1,008 chunks, then one every 512: 12 probes x 32 steps and
    # the 16-step warm-up, 400 of the 800,000 steps (5e-4)
    assert slow <= 5e-4
    assert c.hold == 512


@pytest.mark.parametrize("most", [2, 4])
def test_restore_leaves_the_starting_count(monkeypatch, most):
    m = FakeMachine(monkeypatch, {1: 1.0, most: 3.0})
    c = thread_choice.ThreadChoice(most)
    m.chunks(c, 30)
    c.restore()
    assert m.counts[-1] == most
