"""Figures from a run file (``impactdem plot RUN.nc``): deformed shape and outer profile."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def outer_profile(x: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Outer envelope r(z) of the element centres plus the section radius [m], in bins of 4R
    (two rows of the outer column, which alternate between the two column parities)."""
    z = x[:, 1]
    bins = max(4, int((z.max() - z.min()) / (4.0 * radius)))
    edges = np.linspace(z.min(), z.max(), bins + 1)
    k = np.clip(np.digitize(z, edges) - 1, 0, bins - 1)
    r = np.full(bins, np.nan)
    for b in range(bins):
        sel = k == b
        if sel.any():
            r[b] = x[sel, 0].max() + radius
    zc = 0.5 * (edges[1:] + edges[:-1])
    ok = np.isfinite(r)
    return r[ok], zc[ok]


def surface_profile(x: np.ndarray, X: np.ndarray, radius: float,
                    axisymmetric: bool) -> tuple[np.ndarray, np.ndarray]:
    """Outer surface r(z) reconstructed from the outer column, sorted by z [m].

    The outer column is the set of elements at the largest reference r (or x). Its cell edge
    sits sqrt(3)R/2 outside the centre; for rings the edge moves with the ring's own hoop
    stretch r/r0 (the convention of ``Simulation.observables``), in plane strain it is the
    centre plus sqrt(3)R/2."""
    X0 = X[:, 0]
    outer = np.flatnonzero(X0 >= X0.max() - 1e-6 * radius)
    half = 0.5 * np.sqrt(3.0) * radius
    r = x[outer, 0] * (X0[outer] + half) / X0[outer] if axisymmetric else x[outer, 0] + half
    order = np.argsort(x[outer, 1])
    return r[order], x[outer, 1][order]


def fe_reference_problem(resolved: dict) -> str:
    """"" if the reference FE (a cylinder striking a rigid wall along z) models this scene, else
    the reason it does not."""
    body = resolved.get("body", {})
    if body.get("shape") != "cylinder":
        return (f"the reference FE models a cylinder striking a rigid wall (Taylor bar); this "
                f"run's body is {body.get('shape', '?')!r}")
    if not any(b.get("model") == "rigid-wall" for b in resolved.get("boundary", [])):
        return "the reference FE models a bar striking a rigid wall; this run has no rigid-wall"
    v = resolved.get("initial", {}).get("velocity", [0.0, 0.0])
    if v[0] != 0.0 or v[1] >= 0.0:
        return f"the reference FE needs an initial velocity (0, -V) towards the wall; got {v}"
    if resolved.get("material", {}).get("model") not in ("elastic", "j2-linear-hardening"):
        return ("the reference FE has elastic and J2 linear-hardening materials only; got "
                f"{resolved.get('material', {}).get('model')!r}")
    return ""


def plot_run(path, out=None, *, frame: int = -1, fe_resolution: int | None = None) -> Path:
    """Write a PNG: the deformed section coloured by plastic strain (or speed) beside the FE
    outline when ``fe_resolution`` is given (the reference solver is run for the same bar), and
    the outer profile r(z). A run with broken links (and no ``fe_resolution``) gets the
    fragmentation figure instead (``plot_pcff``: the section at four stages coloured by
    fragment, the nominal stress-strain curve and N(>s) with the theory sizes). Returns the PNG
    path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import EllipseCollection

    from .errors import SceneError
    from .io.netcdf import open_run

    ds = open_run(path)
    if "position" not in ds:
        raise SceneError("output.fields", "the run file has no 'position' frames to plot",
                         value=str(path))
    from .io.outpath import check_output_path

    out = Path(out) if out else Path(path).with_suffix(".png")
    check_output_path(out, overwrite=True)
    if fe_resolution is None and _is_pcff(ds):
        from .plot_pcff import plot_pcff

        return plot_pcff(ds, out)
    n_frames = ds.sizes["time"]
    if not -n_frames <= frame < n_frames:
        raise SceneError("--frame", f"the run file has {n_frames} frames (0 .. {n_frames - 1}, "
                         f"or -1 for the last)", value=frame)
    resolved = _resolved(ds)
    if fe_resolution:
        why = fe_reference_problem(resolved)
        if why:
            raise SceneError("--fe", f"no reference solution for this run: {why}")
    a0, a1 = (str(v) for v in ds["axis"].values)
    x = ds["position"].values[frame]
    R = float(ds["section_radius"].values[0])
    t = float(ds["time"].values[frame])
    if "plastic_strain" in ds:
        c, label = ds["plastic_strain"].values[frame], "equivalent plastic strain"
    elif "velocity" in ds:
        c, label = np.linalg.norm(ds["velocity"].values[frame], axis=1), "speed [m/s]"
    else:
        c, label = np.zeros(x.shape[0]), "(no plastic strain or velocity in the file)"
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 5.5),
                                  gridspec_kw={"width_ratios": [1.4, 1]})
    mm = 1e3
    for sign in (1, -1):
        coll = EllipseCollection(2 * R * mm, 2 * R * mm, 0.0, units="xy",
                                 offsets=np.c_[sign * x[:, 0] * mm, x[:, 1] * mm],
                                 transOffset=ax.transData, array=c, cmap="viridis")
        ax.add_collection(coll)
    fig.colorbar(coll, ax=ax, label=label)
    axisym = ds.attrs.get("space", "axisymmetric") == "axisymmetric"
    surf_r, surf_z = surface_profile(x, ds["reference_position"].values, R, axisym)
    ax2.plot(surf_r * mm, surf_z * mm, "o-", ms=3, label="DEM (reconstructed surface)")
    prof_r, prof_z = outer_profile(x, R)
    ax2.plot(prof_r * mm, prof_z * mm, ":", color="0.5", lw=1,
             label="envelope of centres + R (bins of 4R)")
    fe = None
    if fe_resolution:
        from .reference import FEConfig, run_taylor_fe

        body, init = resolved.get("body", {}), resolved.get("initial", {})
        mat = resolved.get("material", {})
        cfg = FEConfig(radius_m=body.get("radius", 3.2e-3), length_m=body.get("length", 32.4e-3),
                       velocity_m_s=abs(init.get("velocity", [0, -227.0])[1]),
                       density=mat.get("density", 8930.0),
                       youngs_modulus=mat.get("youngs_modulus", 117e9),
                       poisson_ratio=mat.get("poisson_ratio", 0.35),
                       yield_stress=mat.get("yield_stress", 400e6),
                       elastic=mat.get("model") == "elastic",
                       tangent_modulus=mat.get("tangent_modulus", 100e6) or 100e6,
                       end_time=t, n_radial=fe_resolution, n_axial=10 * fe_resolution)
        fe = run_taylor_fe(cfg)
        for sign in (1, -1):
            ax.plot(sign * fe.profile_r * mm, fe.profile_z * mm, "r-", lw=1.2,
                    label="reference FE" if sign == 1 else None)
        ax.plot([-fe.profile_r[-1] * mm, fe.profile_r[-1] * mm],
                [fe.profile_z[-1] * mm] * 2, "r-", lw=1.2)
        ax2.plot(fe.profile_r * mm, fe.profile_z * mm, "r-", label=f"FE {fe_resolution}x"
                 f"{10 * fe_resolution}")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel(f"{a0} [mm]")
    ax.set_ylabel(f"{a1} [mm]")
    ax.set_title(f"{ds.attrs.get('title', '')}, t = {t * 1e6:.1f} us")
    if fe is not None:
        ax.legend(loc="upper right", fontsize=8)
    ax2.set_xlabel(f"outer {a0} [mm]")
    ax2.set_ylabel(f"{a1} [mm]")
    ax2.set_title(f"outer profile {a0}({a1})")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out


def _is_pcff(ds) -> bool:
    """A compression-to-fragmentation run (one rectangle or cylinder, a face driven in
    compression, broken links, velocity frames): the fragmentation figure (plot_pcff)."""
    if "break_time" not in ds or "velocity" not in ds or ds.sizes["time"] < 4:
        return False
    scene = _resolved(ds)
    if scene.get("body", {}).get("shape") not in ("rectangle", "cylinder"):
        return False
    # compression: a driven face moving towards negative coordinates (the top row down, the
    # right column left); tension runs keep the deformed-section figure
    from .analysis.pcff import DRIVEN

    if not any(b.get("model") in DRIVEN and min(b.get("velocity", [0.0])) < 0.0
               for b in scene.get("boundary", [])):
        return False
    return bool(np.isfinite(np.asarray(ds["break_time"].values, dtype=float)).any())


def _resolved(ds) -> dict:
    import tomllib

    try:
        return tomllib.loads(ds.attrs.get("scene_toml", ""))
    except tomllib.TOMLDecodeError:
        return {}
