"""Convergence studies (``kind = "convergence"``): resolution -> wall time, steps, observables and
their error against a reference, as a markdown table and a figure (speed against error).

References (``[convergence] reference``):

- ``fe``: the in-project axisymmetric FE (:mod:`impactdem.reference`) run for the same bar
  (a cylinder of a ``j2-linear-hardening``/elastic material onto a rigid wall) at
  ``fe_resolution`` elements across the radius (axially in proportion to L/R), to the scene's
  end time. DEM ``length_m`` is compared with the FE L_f, both DEM radii with the FE R_max.
- ``finest``: the finest point of the study.
- ``richardson``: f(h) = f0 + C h^p with h = 1/resolution, through the three finest points
  (p estimated) or the two finest with ``order = p``. Not defined when the three differences do
  not shrink monotonically (the points are not in the asymptotic range): NaN and a note.
- ``run``: the summary observables of a finished run file (``reference_run``).

Errors are relative: (f - f_ref) / f_ref.
"""

from __future__ import annotations

import json
import math

import numpy as np
import xarray as xr

from ..errors import SceneError
from .spec import StudySpec

#: below this estimated order a Richardson limit is flagged as untrustworthy
MIN_ORDER = 0.5

#: FE result attribute compared with each DEM observable of a Taylor bar
FE_OBSERVABLES = {"length_m": "length_m", "max_radius_m": "max_radius_m",
                  "max_radius_surface_m": "max_radius_m"}


def observables_of(spec: StudySpec, ds: xr.Dataset) -> list[str]:
    found = json.loads(ds.attrs.get("observables", "[]"))
    want = list(spec.convergence.observables) or found
    missing = [o for o in want if o not in ds]
    if missing:
        raise SceneError("convergence.observables", "not returned by the scene's "
                         "observables()", value=missing, allowed=found,
                         source=str(spec.path))
    return want


def fe_config_for(scene, n_radial: int):
    """The FE problem of a Taylor-bar scene (raises SceneError when it is not one)."""
    from ..reference import FEConfig

    def refuse(key, problem, value=None):
        return SceneError(key, f"reference = \"fe\" needs {problem}", value=value,
                          source=scene.source)

    if scene.shape.name != "cylinder":
        raise refuse("body.shape", "a cylinder (the FE solves the axisymmetric bar)",
                     scene.shape.name)
    mat = scene.material
    if mat.name not in ("j2-linear-hardening", "elastic"):
        raise refuse("material.model", "j2-linear-hardening or elastic", mat.name)
    walls = [b for b in scene.boundary if b.name == "rigid-wall"]
    if len(walls) != 1 or len(scene.boundary) != 1:
        raise refuse("boundary", "exactly one rigid-wall boundary",
                     [b.name for b in scene.boundary])
    if walls[0].axis != "z" or walls[0].side != "below":
        raise refuse("boundary.0", "the wall below the bar (axis = \"z\", side = \"below\")",
                     f"axis={walls[0].axis}, side={walls[0].side}")
    gap = getattr(scene.shape, "base", 0.0) - getattr(walls[0], "position", 0.0)
    elastic = mat.name == "elastic"
    R, L = scene.shape.radius, scene.shape.length
    return FEConfig(radius_m=R, length_m=L, velocity_m_s=abs(scene.initial.velocity[1]),
                    density=mat.density, youngs_modulus=mat.youngs_modulus,
                    poisson_ratio=mat.poisson_ratio,
                    yield_stress=getattr(mat, "yield_stress", 1.0),
                    tangent_modulus=getattr(mat, "tangent_modulus", 0.0) or 0.0,
                    elastic=elastic, gap_m=gap, end_time=scene.time.end,
                    n_radial=n_radial, n_axial=max(1, round(n_radial * L / R)))


def run_fe_reference(scene_path: str, overrides: list[str], n_radial: int) -> dict:
    """The FE reference of a scene (run on a worker); {observable: value} plus wall time."""
    import time

    from ..config import load_scene
    from ..reference import run_taylor_fe

    scene = load_scene(scene_path, overrides)
    cfg = fe_config_for(scene, n_radial)
    t = time.perf_counter()
    r = run_taylor_fe(cfg)
    return {"length_m": r.length_m, "max_radius_m": r.max_radius_m, "steps": r.n_steps,
            "wall_time_s": time.perf_counter() - t,
            "label": f"reference FE {cfg.n_radial}x{cfg.n_axial}"}


def richardson(h: np.ndarray, f: np.ndarray, order: float | None) -> tuple[float, float]:
    """(extrapolated f0, order p) from the finest points (h descending order not required)."""
    o = np.argsort(h)  # finest first
    h, f = np.asarray(h, float)[o], np.asarray(f, float)[o]
    if order is not None:
        (h1, h2), (f1, f2) = h[:2], f[:2]  # h1 < h2
        r = (h2 / h1) ** order
        return float(f1 + (f1 - f2) / (r - 1.0)), float(order)
    (h1, h2, h3), (f1, f2, f3) = h[:3], f[:3]
    d12, d23 = f2 - f1, f3 - f2
    if d12 == 0.0 or d23 == 0.0 or np.sign(d12) != np.sign(d23) or abs(d12) >= abs(d23):
        return math.nan, math.nan  # not monotone / not shrinking: outside the asymptotic range
    ratio = d23 / d12  # = (h3^p - h2^p) / (h2^p - h1^p), increasing in p

    def g(p):
        return (h3 ** p - h2 ** p) / (h2 ** p - h1 ** p) - ratio

    lo, hi = 1e-3, 20.0
    if g(lo) * g(hi) > 0:
        return math.nan, math.nan
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if g(lo) * g(mid) <= 0:
            hi = mid
        else:
            lo = mid
    p = 0.5 * (lo + hi)
    C = d12 / (h2 ** p - h1 ** p)
    return float(f1 - C * h1 ** p), float(p)


def add_errors(spec: StudySpec, ds: xr.Dataset, fe: dict | None = None) -> xr.Dataset:
    """Add ``<obs>_reference`` and ``<obs>_error`` (relative) for each observable."""
    conv = spec.convergence
    (dim,) = spec.dims
    res = np.asarray(ds[dim].values, float)
    ok = ds["status"].values == "ok"
    notes = []
    ds = ds.copy()
    compared = observables_of(spec, ds)
    ds.attrs["compared_observables"] = json.dumps(compared)
    for obs in compared:
        f = ds[obs].values.astype(float)
        ref = math.nan
        if conv.reference == "fe":
            key = FE_OBSERVABLES.get(obs)
            ref = fe[key] if key else math.nan
            if key is None:
                notes.append(f"{obs}: the FE reference has no counterpart")
        elif conv.reference == "finest":
            good = np.flatnonzero(ok)
            if good.size:
                ref = f[good[np.argmax(res[good])]]
        elif conv.reference == "richardson":
            good = np.flatnonzero(ok & np.isfinite(f))
            if good.size >= (2 if conv.order else 3):
                ref, p = richardson(1.0 / res[good], f[good], conv.order)
                ds.attrs[f"{obs}_richardson_order"] = p
                if math.isfinite(p) and p < MIN_ORDER:
                    notes.append(f"{obs}: estimated order p = {p:.3g} < {MIN_ORDER}: the points "
                                 "are not in the asymptotic range, the extrapolation is not "
                                 "trustworthy (add finer resolutions or use reference = fe)")
                if not math.isfinite(ref):
                    notes.append(f"{obs}: Richardson extrapolation undefined (the three finest "
                                 "points do not converge monotonically)")
        elif conv.reference == "run":
            ref = fe.get(obs, math.nan) if fe else math.nan
        ds[f"{obs}_reference"] = ((), ref, {"units": ds[obs].attrs.get("units", "1")})
        ds[f"{obs}_error"] = ((dim,), f / ref - 1.0,
                              {"units": "1", "long_name": f"relative error of {obs} against "
                               f"the {conv.reference} reference"})
    ds.attrs["reference"] = conv.reference
    if fe and "label" in fe:
        ds.attrs["reference_label"] = fe["label"]
        ds.attrs["reference_wall_time_s"] = fe.get("wall_time_s", math.nan)
    ds.attrs["notes"] = json.dumps(notes)
    return ds


def reference_run_values(path: str) -> dict:
    """Summary observables of a finished run file (``summary_<name>`` attributes)."""
    from ..io import open_run

    ds = open_run(path, lazy=True)
    try:
        vals = {k[len("summary_"):]: float(v) for k, v in ds.attrs.items()
                if k.startswith("summary_")}
    finally:
        ds.close()
    vals["label"] = f"run {path}"
    return vals


def table(spec: StudySpec, ds: xr.Dataset) -> str:
    """Markdown table: resolution, elements, steps, wall time, observables with errors."""
    (dim,) = spec.dims
    obs = json.loads(ds.attrs["compared_observables"])
    head = [dim, "elements", "steps", "wall (s)"]
    for o in obs:
        unit = "mm" if o.endswith("_m") else ""
        head += [f"{o} ({unit})" if unit else o, f"err {o}"]
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for i, K in enumerate(ds[dim].values):
        pt = ds.isel({dim: i})
        if str(pt["status"].values) != "ok":
            rows.append(f"| {K} | | | | {pt['status'].values}: "
                        f"{str(pt['error'].values)[:80]} |" + " |" * (len(head) - 5))
            continue
        cells = [f"{K}", f"{int(pt['elements'])}", f"{int(pt['steps'])}",
                 f"{float(pt['wall_time_s']):.2f}"]
        for o in obs:
            scale = 1e3 if o.endswith("_m") else 1.0
            cells += [f"{float(pt[o]) * scale:.4g}", f"{100 * float(pt[o + '_error']):+.2f} %"]
        rows.append("| " + " | ".join(cells) + " |")
    ref = [f"{o} = {float(ds[o + '_reference']) * (1e3 if o.endswith('_m') else 1):.5g}"
           + (f" (order p = {ds.attrs[o + '_richardson_order']:.3g})"
              if o + "_richardson_order" in ds.attrs else "") for o in obs]
    label = ds.attrs.get("reference_label", spec.convergence.reference)
    rows.append("")
    rows.append(f"reference ({label}): " + ", ".join(ref) + (" (lengths in mm)" if ref else ""))
    for note in json.loads(ds.attrs.get("notes", "[]")):
        rows.append(f"note: {note}")
    return "\n".join(rows) + "\n"


def figure(spec: StudySpec, ds: xr.Dataset, path) -> None:
    """Two panels: |error| against resolution, and |error| against wall time (log-log)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    (dim,) = spec.dims
    obs = json.loads(ds.attrs["compared_observables"])
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    res, wall = ds[dim].values.astype(float), ds["wall_time_s"].values
    for o in obs:
        err = 100 * np.abs(ds[f"{o}_error"].values)
        good = np.isfinite(err) & (err > 0)
        a1.loglog(res[good], err[good], "o-", label=o)
        a2.loglog(wall[good], err[good], "o-", label=o)
        for K, w, e in zip(res[good], wall[good], err[good], strict=True):
            a2.annotate(f"{K:g}", (w, e), fontsize=7)
    a1.set_xlabel(dim)
    a2.set_xlabel("wall time of the stepping [s] (labels: resolution)")
    for a in (a1, a2):
        a.set_ylabel(f"|error| vs {ds.attrs.get('reference_label', ds.attrs['reference'])} [%]")
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(f"{spec.name}: convergence and speed against error")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def reference_task(spec: StudySpec, extra_overrides=()):
    """(function, args) computing the reference values on a worker, or None."""
    conv = spec.convergence
    if conv.reference == "fe":
        finest = max(spec.grid[spec.dims[0]])
        ovr = spec.overrides({spec.dims[0]: finest}, extra_overrides)
        return run_fe_reference, (str(spec.scene), ovr, conv.fe_resolution)
    if conv.reference == "run":
        return reference_run_values, (conv.reference_run,)
    return None


def check_reference(spec: StudySpec, extra_overrides=()) -> None:
    """Refuse an unusable reference before anything is run (exit 2)."""
    if spec.convergence.reference == "fe":
        from ..config import load_scene

        finest = max(spec.grid[spec.dims[0]])
        fe_config_for(load_scene(spec.scene, spec.overrides({spec.dims[0]: finest},
                                                            extra_overrides)), 1)
    if spec.convergence.reference == "run":
        import pathlib

        if not pathlib.Path(spec.convergence.reference_run).is_file():
            raise SceneError("convergence.reference_run", "no such run file",
                             value=spec.convergence.reference_run, source=str(spec.path))
