"""Between-chunk controllers: Python called by ``Simulation.run`` after every compiled chunk.

A model of the step may offer one (a ``controller(prefix)`` method returning an object with
``after_chunk(sim, broke)``, ``state()`` -> float array, ``restore(array)`` and ``report()`` ->
dict of scalars); a scene whose models offer none runs no Python between chunks beyond the
engine's own. A controller acts on the run only through its model's state arrays (which the
kernels read), so a checkpoint holds everything: the arrays with the state, the controller's
own scalars (``state()``) in the driver state.

``QuasiStaticController`` (docs/theory.md §12): hold-and-relax of a driven face after isolated
breaks, for ``models/relaxation.py``'s ``controlled-velocity`` boundary.
"""

from __future__ import annotations

import math

import numpy as np

from ..interfaces import ENERGY_BUCKETS
from ..models.relaxation import DAMP_WORK, DAMPING, S0, S1, T0, T1, speed_factor

LOAD, DOWN, HOLD, UP, OFF = range(5)
PHASE_NAMES = ("load", "down", "hold", "up", "off")
_KE = ENERGY_BUCKETS.index("kinetic")
_U = ENERGY_BUCKETS.index("elastic")


class QuasiStaticController:
    """Hold the driven face and damp after an isolated break (the model's docstring says when).

    Phases: load (s = 1) -> down (s -> 0 after ``window`` without a further break) -> hold
    (s = 0, damping c > 0 until KE/U < ``ke_ratio``) -> up (s -> 1) -> load; off for good after
    the peak. Every decision is taken at a chunk end (the engine ends a chunk after a step that
    broke links, so a break during the hold switches the damping off from the next step)."""

    def __init__(self, model, prefix: str):
        self.model = model
        self.prefix = prefix
        self.phase = LOAD
        self.pending = False      # a break not yet relaxed
        self.t_break = -math.inf  # [s] last break
        self.t_hold = 0.0         # [s] start of the current damped hold
        self.u_max = 0.0          # [J] largest elastic energy so far
        self.broken = 0           # links broken so far
        self.holds = 0
        self.hold_time = 0.0      # [s] total time with the face at rest and damped
        self.slow_time = 0.0      # [s] total time spent off full speed (ramps + holds)
        self.t_slow = 0.0         # [s] start of the current slow-down

    # -- the schedule in the model's control array --------------------------------------------
    def _control(self, sim) -> np.ndarray:
        return sim.arrays[f"{self.prefix}.control"]

    def _factor(self, sim, t: float) -> float:
        return float(speed_factor(t, self._control(sim)))

    def _ramp_to(self, sim, t: float, target: float) -> None:
        """Speed factor from its value now to ``target`` over hold_ramp x |change| s."""
        c = self._control(sim)
        s = self._factor(sim, t)
        c[S0], c[S1], c[T0] = s, target, t
        c[T1] = t + self.model.hold_ramp * max(abs(target - s), 1e-12)

    def _ramp_done(self, sim, t: float) -> bool:
        return t >= self._control(sim)[T1]

    # -- the decisions --------------------------------------------------------------------------
    def after_chunk(self, sim, broke: int) -> None:
        if self.phase == OFF:
            return
        a, m, t = sim.arrays, self.model, sim.time
        e = a["energy"]
        ke, u = float(e[_KE]), float(e[_U])
        self.u_max = max(self.u_max, u)
        if "intact" in a:
            n = int(a["intact"].size - np.count_nonzero(a["intact"]))
            if n > self.broken:
                self.broken, self.pending, self.t_break = n, True, t
                if self.phase == HOLD:  # a break under the held face: no damping, watch again
                    self._end_hold(sim, t)
                    self.phase = DOWN
            if n >= m.off_fraction * a["intact"].size or u < (1.0 - m.off_drop) * self.u_max:
                self._switch_off(sim, t)
                return
        quiet = t - self.t_break >= m.window
        if self.phase in (LOAD, UP) and self.pending and quiet:
            if self.phase == LOAD:
                self.t_slow = t
            self._ramp_to(sim, t, 0.0)
            self.phase = DOWN
        elif self.phase == DOWN and quiet and self._ramp_done(sim, t):
            self._control(sim)[DAMPING] = m.damping
            self.phase, self.pending, self.t_hold = HOLD, False, t
            self.holds += 1
        elif self.phase == HOLD:
            held = t - self.t_hold
            if (held >= m.min_hold and ke < m.ke_ratio * u) or held >= m.max_hold:
                self._end_hold(sim, t)
                self._ramp_to(sim, t, 1.0)
                self.phase = UP
        elif self.phase == UP and self._ramp_done(sim, t):
            self.phase = LOAD
            self.slow_time += t - self.t_slow

    def _end_hold(self, sim, t: float) -> None:
        self._control(sim)[DAMPING] = 0.0
        self.hold_time += t - self.t_hold

    def _switch_off(self, sim, t: float) -> None:
        if self.phase == HOLD:
            self._end_hold(sim, t)
        if self.phase != LOAD:
            self._ramp_to(sim, t, 1.0)
            self.slow_time += t - self.t_slow  # the last ramp up not counted
        self.phase = OFF

    # -- restart and report ---------------------------------------------------------------------
    _FIELDS = ("phase", "pending", "t_break", "t_hold", "u_max", "broken", "holds", "hold_time",
               "slow_time", "t_slow")

    def state(self) -> np.ndarray:
        return np.array([float(getattr(self, k)) for k in self._FIELDS])

    def restore(self, values) -> None:
        for k, v in zip(self._FIELDS, np.asarray(values, dtype=float), strict=True):
            setattr(self, k, int(v) if k in ("phase", "broken", "holds") else
                    bool(v) if k == "pending" else float(v))

    def report(self, sim) -> dict:
        """Scalars for the run summary: holds, time held and damped [s], time off full speed
        [s], damping work [J], final phase."""
        return {"relax_holds": self.holds, "relax_hold_time_s": self.hold_time,
                "relax_slow_time_s": self.slow_time,
                "relax_damping_work_J": float(self._control(sim)[DAMP_WORK]),
                "relax_phase": PHASE_NAMES[self.phase]}
