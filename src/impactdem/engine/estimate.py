"""What a scene will cost before it is built: elements, links, memory, output size, steps, time.

Counts come from the shape extent and the section radius R alone (the hexagonal lattice's count
is exact; another lattice model may provide ``estimate_counts(shape) -> (elements, links)``,
else the area / cell-area rule is used), so a scene of 10^9 elements is refused in
milliseconds instead of allocating until MemoryError.

Memory per element is *measured* on a small copy of the same scene (same models, about
``CALIBRATION_ELEMENTS`` elements): the peak Python/numpy allocation of the lattice build
(``tracemalloc``) and the bytes of every state array of the set-up simulation, scaled linearly.
The set-up peak is the lattice build plus ``STATE_COPIES`` x the state (the time-step
calibration keeps a copy of all arrays while it runs). docs/validation.md ("Reliability")
compares the estimate with the resident set size of real runs.

Steps: the initial step (power iteration on the calibration copy, scaled by R) times the frames,
divided by the lattice compression the auto step will follow (dt is proportional to the smallest
link stretch / singular value of F, engine/simulation.py ``stable_dt``). For a body hitting a
rigid wall the compression at the impact face is estimated in 1D: elastic, s = 1 - v/c_0; with a
yield stress Y, Taylor's (1948) plastic-front strain e from rho v^2 / Y = e^2 / (1 - e), s = 1 - e.
This is a lower estimate of the steps (the impact corner of a Taylor bar compresses further:
measured 13,259 steps at K = 8 where this predicts 6,926 and the initial dt 2,480).
``check --pilot`` instead runs a coarse copy (``PILOT_ELEMENTS``) of the scene to the end with
the same time-step law and scales its steps / initial-dt steps ratio (docs/validation.md).
"""

from __future__ import annotations

import math
import os
import time
import tracemalloc

import attrs
import numpy as np

#: Elements of the calibration copy of the scene.
CALIBRATION_ELEMENTS = 1500
#: Copies of the state alive at the set-up peak (the state, plus part of it copied by the
#: time-step calibration and the strain operator's temporaries). 1.5 fits the measured resident
#: set growth of `check` on the Taylor bar at 36k and 144k elements within 10 %
#: (docs/validation.md, "Reliability").
STATE_COPIES = 1.5
#: Bytes per element per frame beyond the listed fields (energies, time): negligible.
FIELD_COMPONENTS = {"position": 2, "velocity": 2, "force": 2}


@attrs.frozen
class Estimate:
    """Cost of a scene [counts, bytes, seconds]."""

    elements: int
    links: int
    section_radius: float  #: [m]
    state_bytes: float  #: simulation arrays [B]
    peak_bytes: float  #: set-up peak: lattice build + STATE_COPIES x state [B]
    output_bytes: float  #: netCDF file at the end [B]
    frames: int
    dt_initial: float  #: [s]
    steps_initial: int  #: at the initial dt (exact if the lattice never compresses)
    compression: float  #: estimated smallest stretch the auto step follows
    steps: int  #: steps_initial / compression (auto step), steps_initial (fixed dt)
    seconds_per_element_step: float  #: measured on the calibration copy [s]
    available_bytes: float  #: memory available to this process now [B]
    compression_basis: str = "1D impact estimate"  #: or "pilot run of N elements"

    @property
    def run_seconds(self) -> float:
        return self.steps * self.elements * self.seconds_per_element_step

    @property
    def fits(self) -> bool:
        return self.peak_bytes <= self.available_bytes

    def lines(self) -> list[tuple[str, object]]:
        gib = 2.0 ** 30
        return [
            ("estimate: elements / links", (self.elements, self.links)),
            ("estimate: memory at set-up [GiB] (available now)",
             (self.peak_bytes / gib, self.available_bytes / gib)),
            ("estimate: state arrays [GiB]", self.state_bytes / gib),
            ("estimate: output file [GiB]", self.output_bytes / gib),
            ("estimate: steps at the initial dt", self.steps_initial),
            (f"estimate: steps with the auto step (dt_initial / mean dt = 1/s, "
             f"{self.compression_basis})", (self.steps, self.compression)),
            ("estimate: run time [s] (one thread, rate of a small copy)", self.run_seconds),
        ]


#: Per-element bytes used when a lattice cannot be coarsened for calibration: the lattice-build
#: peak and the state of the Taylor bar (mls-stress, J2) at K = 128, measured.
FALLBACK_LATTICE_BYTES, FALLBACK_STATE_BYTES = 530.0, 620.0
#: Elements of the pilot copy ``check --pilot`` runs to the end.
PILOT_ELEMENTS = 600
#: More elements than any machine of today holds (8 B x 10 arrays x 1e11 = 8 TB of state).
MAX_ELEMENTS = 10 ** 11
#: Most frames a run may write (each frame is a netCDF record and a time-step recalibration).
MAX_FRAMES = 1_000_000


def frame_count(scene) -> int:
    """Frames after the initial one (as ``Simulation.frame_plan`` will make them), checked
    before anything is allocated: refuses (SceneError) more than ``MAX_FRAMES``."""
    from ..errors import SceneError

    out, end = scene.output, scene.time.end
    key = "output.interval" if out.interval > 0 else "output.frames"
    n = end / out.interval if out.interval > 0 else float(out.frames)
    if not math.isfinite(n) or n > MAX_FRAMES:
        raise SceneError(key, f"asks for {n:.4g} frames (time.end = {end:g} s); at most "
                         f"{MAX_FRAMES:,}", value=getattr(out, key.split(".")[1]))
    return max(1, int(round(n)))


def available_memory() -> float:
    """Bytes this process may still allocate: MemAvailable, capped by a cgroup limit [B]."""
    avail = math.inf
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    avail = float(line.split()[1]) * 1024.0
    except OSError:
        pass
    for limit, usage in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                         ("/sys/fs/cgroup/memory/memory.limit_in_bytes",
                          "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        try:
            with open(limit) as f:
                raw = f.read().strip()
            if raw == "max":
                continue
            with open(usage) as f:
                avail = min(avail, float(raw) - float(f.read().strip()))
        except (OSError, ValueError):
            continue
    if not math.isfinite(avail):
        try:
            avail = float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError):
            avail = math.inf
    return avail


def hexagonal_counts(across: float, along: float, R: float) -> tuple[int, int]:
    """Exact element and link counts of the hexagonal lattice (models/lattices/hexagonal.py):
    K columns of M (even) or M + 1 (odd) elements, M - 1 or M links along each column and 2M
    between neighbouring columns."""
    K = max(1, int(round(across / (math.sqrt(3.0) * R))))
    M = max(1, int(round(along / (2.0 * R))))
    even, odd = (K + 1) // 2, K // 2
    return even * M + odd * (M + 1), even * (M - 1) + odd * M + 2 * M * (K - 1)


def counts(scene) -> tuple[int, int, float]:
    """(elements, links, section radius [m]) of ``scene`` without building its lattice."""
    lat, shape = scene.lattice, scene.shape
    R = float(lat.section_radius_for(shape))
    if hasattr(lat, "estimate_counts"):
        n, nl = lat.estimate_counts(shape)
        return int(n), int(nl), R
    if hasattr(shape, "shapes"):  # several bodies: the sum of their own counts
        parts, radii = [], []
        for k, part in enumerate(shape.shapes):  # at the first part's R, or the body's own
            own = shape.body_models(k).get("lattice") if hasattr(shape, "body_models") else None
            plat, pR = (own, float(own.section_radius_for(part))) if own is not None else (lat, R)
            parts.append(_shape_counts(plat, part, pR))
            radii.append(pR)
        return sum(p[0] for p in parts), sum(p[1] for p in parts), min(radii)
    return (*_shape_counts(lat, shape, R), R)


#: Shapes that fill their bounding box (their counts are exact).
BOX_SHAPES = ("cylinder", "rectangle")


def _shape_counts(lat, shape, R: float) -> tuple[int, int]:
    across, along = shape.extent
    if getattr(lat, "name", "") == "hexagonal":
        n, nl = hexagonal_counts(across, along, R)
    else:
        n = max(1, int(across * along / (2.0 * math.sqrt(3.0) * R * R)))
        nl = 3 * n
    if getattr(shape, "name", "") not in BOX_SHAPES and hasattr(shape, "contains"):
        # the filled fraction of the box, from a seeded sample (estimate, not exact)
        rng = np.random.default_rng(0)
        pts = np.asarray(shape.origin) + rng.random((20000, 2)) * np.asarray(shape.extent)
        frac = float(np.mean(shape.contains(pts)))
        n, nl = max(1, int(round(n * frac))), int(round(nl * frac))
    return n, nl


def _small_copy(scene, elements: int):
    """The same scene on a coarser lattice with about ``elements`` elements (at least two
    columns), or the scene itself if it is already that small."""
    n, _, R = counts(scene)
    if n <= elements:
        return scene, 1.0
    extent = scene.shape.extent  # (across, along) in 2D, (x, y, z) in 3D: n ~ R^-dim
    R_small = R * (n / elements) ** (1.0 / len(extent))
    across = extent[0]
    R_small = min(R_small, across / (2.0 * math.sqrt(3.0)))
    lat = scene.lattice
    try:
        small_lat = attrs.evolve(lat, section_radius=R_small, elements_across=None)
    except (TypeError, ValueError):  # a lattice model without these parameters
        return scene, 1.0
    return attrs.evolve(scene, lattice=small_lat), R_small / R


def compression_estimate(scene) -> float:
    """1D estimate of the smallest lattice stretch s in (0, 1] the auto step will follow."""
    # a 3D body carries its own velocity (x, y, z); the scene's initial.velocity is 2D
    velocity = getattr(scene.shape, "velocity", None) or scene.initial.velocity
    v = float(np.linalg.norm(np.asarray(velocity, dtype=float)))
    walls = [b for b in scene.boundary if "wall" in getattr(b, "name", "")]
    if v == 0.0 or not walls:
        return 1.0
    mat = scene.material
    Y = getattr(mat, "yield_stress", None)
    c0 = getattr(mat, "bar_wave_speed", None)
    s = 1.0 - v / c0 if c0 else 1.0
    if Y:
        alpha = mat.density * v * v / Y
        e = 0.5 * (-alpha + math.sqrt(alpha * alpha + 4.0 * alpha))
        s = min(s, 1.0 - e)
    return float(min(1.0, max(s, 0.02)))


def output_bytes(scene, elements: int, links: int, frames: int, strain: bool) -> float:
    """Size of the run file: static part (reference positions, volumes, masses, links) plus the
    per-frame fields (8-byte vectors, 4-byte strain and model fields) [B]."""
    per_frame = 0.0
    for name in scene.output.fields:
        if name in FIELD_COMPONENTS:
            per_frame += 8.0 * FIELD_COMPONENTS[name] * elements
        elif name == "strain" and strain:
            per_frame += 4.0 * 4 * elements
        elif name == "stress":
            per_frame += 4.0 * 4 * elements
        else:
            per_frame += 4.0 * elements
    static = 8.0 * 7 * elements + 16.0 * links
    return static + per_frame * frames


def pilot_ratio(scene, plugins=None, elements: int = PILOT_ELEMENTS) -> tuple[float, int]:
    """Run a coarse copy of ``scene`` (about ``elements`` elements) to the end with the time-step
    law the run will use; returns (steps taken / steps at its initial dt, elements). A finer
    lattice compresses more locally, so this too is a lower estimate for the real lattice
    (docs/validation.md, "Reliability")."""
    from .simulation import Simulation

    small, _ = _small_copy(scene, elements)
    pilot = Simulation(small, plugins)
    times, steps_per_frame, _ = pilot.frame_plan()
    planned = steps_per_frame * (times.size - 1)
    return pilot.run()["steps"] / planned, pilot.lattice.n_elements


def estimate(scene, plugins=None, *, calibration_elements: int = CALIBRATION_ELEMENTS,
             sim=None, pilot: bool = False) -> Estimate:
    """Estimate the cost of ``scene``; ``sim``, if given, is its already built Simulation
    (then the counts and state bytes are exact and only the rates are measured on it).
    ``pilot`` runs a coarse copy to the end for the step count (:func:`pilot_ratio`) instead of
    the 1D compression estimate."""
    from .simulation import Simulation

    frame_count(scene)
    n, nl, R = counts(scene)
    if n > MAX_ELEMENTS:
        from ..errors import SceneError

        raise SceneError("lattice", f"the lattice would have {float(n):.3g} elements (shape "
                         f"extent {scene.shape.extent} m, R = {R:.3g} m); at most "
                         f"{MAX_ELEMENTS:.0e}: use a coarser lattice")
    small, scale = _small_copy(scene, calibration_elements)
    n_small = counts(small)[0]
    if n_small > 20 * calibration_elements and small is scene:
        return _uncalibrated(scene, n, nl, R)
    if n_small > 20 * calibration_elements:
        from ..errors import SceneError

        raise SceneError("lattice", f"even the coarsest lattice of this body has {n_small:,} "
                         f"elements (extent {scene.shape.extent} m: an aspect ratio of "
                         f"{max(scene.shape.extent) / min(scene.shape.extent):.3g}); check "
                         f"the body dimensions")
    tracemalloc.start()
    try:
        lat_small = small.lattice.build(small.shape)
        _, lattice_peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    lattice_peak *= n / lat_small.n_elements
    if sim is None:
        cal = Simulation(small, plugins)
    else:
        cal, scale = sim, 1.0
        n, nl = sim.lattice.n_elements, sim.lattice.n_links
    n_cal = cal.lattice.n_elements
    state = sum(float(np.asarray(v).nbytes) for v in cal.arrays.values()
                if isinstance(v, np.ndarray))
    state_bytes = state * n / n_cal
    peak = lattice_peak + STATE_COPIES * state_bytes
    frames = cal.frame_plan()[0].size - 1
    dt0 = cal.dt / scale if scene.time.dt == "auto" else float(scene.time.dt)
    interval = scene.time.end / frames
    steps0 = frames * max(1, math.ceil(interval / dt0 - 1e-9))
    s = compression_estimate(scene) if scene.time.dt == "auto" else 1.0
    basis = "1D impact estimate" if scene.time.dt == "auto" else "fixed dt"
    if pilot and scene.time.dt == "auto":
        ratio, n_pilot = pilot_ratio(scene, plugins)
        s, basis = 1.0 / ratio, f"pilot run of {n_pilot} elements"
    rate = _time_per_element_step(cal)
    return Estimate(elements=n, links=nl, section_radius=R, state_bytes=state_bytes,
                    peak_bytes=peak, output_bytes=output_bytes(scene, n, nl, frames + 1,
                                                               "F" in cal.arrays),
                    frames=frames + 1, dt_initial=dt0, steps_initial=int(steps0),
                    compression=s, steps=int(math.ceil(steps0 / s)),
                    seconds_per_element_step=rate, available_bytes=available_memory(),
                    compression_basis=basis)


def _uncalibrated(scene, n: int, nl: int, R: float) -> Estimate:
    """For a large scene whose lattice model cannot be coarsened (no ``section_radius``
    parameter): per-element constants measured on the hexagonal Taylor bar (K = 128) and the
    pairwise-lattice time step; the rate is unknown (NaN)."""
    from .timestep import lattice_estimate

    frames = frame_count(scene)
    c_p = getattr(scene.material, "p_wave_speed", None)
    if scene.time.dt != "auto":
        dt0 = float(scene.time.dt)
    elif c_p:
        dt0 = scene.time.safety_factor * lattice_estimate(R, c_p)
    else:
        dt0 = math.nan
    per_frame = scene.time.end / frames
    steps0 = frames * max(1, math.ceil(per_frame / dt0 - 1e-9)) if math.isfinite(dt0) else 0
    s = compression_estimate(scene) if scene.time.dt == "auto" else 1.0
    state = FALLBACK_STATE_BYTES * n
    return Estimate(elements=n, links=nl, section_radius=R, state_bytes=state,
                    peak_bytes=FALLBACK_LATTICE_BYTES * n + STATE_COPIES * state,
                    output_bytes=output_bytes(scene, n, nl, frames + 1, True),
                    frames=frames + 1, dt_initial=dt0, steps_initial=int(steps0),
                    compression=s, steps=int(math.ceil(steps0 / s)),
                    seconds_per_element_step=math.nan, available_bytes=available_memory(),
                    compression_basis="uncalibrated: the lattice model cannot be coarsened")


def _time_per_element_step(sim, steps: int = 20) -> float:
    """Seconds per element-step of ``sim``'s compiled step, on copies of its state (the
    simulation itself is left as it was)."""
    saved = {k: v.copy() for k, v in sim.arrays.items() if isinstance(v, np.ndarray)}
    t_sim = sim.time
    try:
        sim.module.run(2, 0.0, sim.dt, *sim.args())  # warm
        t0 = time.perf_counter()
        sim.module.run(steps, 0.0, sim.dt, *sim.args())
        wall = time.perf_counter() - t0
    finally:
        for k, v in saved.items():
            sim.arrays[k][...] = v
        sim.time = t_sim
    return wall / (steps * sim.lattice.n_elements)
