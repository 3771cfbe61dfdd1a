"""Taylor-test yield inference (``impactdem taylor-yield``): the 1D-theory estimators of
:mod:`impactdem.analysis.taylor_theory` and an inverse fit with the engine itself, run as
studies on dask.distributed.

Engine fit: the scene is run at trial yield stresses (one study round of ``points`` runs in
parallel); the final length L_f(Y) is interpolated (quadratic in ln Y through the runs nearest
the target, linear when only two bracket it) and solved for the measured L_f; the next round
is centred on that root with a 5x narrower spread, until two successive roots agree within
``rtol`` (default 0.2 %) or ``rounds`` is reached. L_f rises monotonically with Y (0.4 % per
1 % of Y for the copper bar), so the fit is well conditioned. :func:`engine_fit_hardening`
fits the yield stress and the tangent modulus together to L_f and R_max (Gauss-Newton).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import attrs
import numpy as np

from ..analysis import taylor_theory as tt
from ..errors import SceneError


@attrs.frozen
class TaylorMeasurement:
    """What a Taylor test gives (SI): initial length L0 and radius R0 [m], density [kg/m^3],
    impact speed V [m/s], final length L_f [m]; optional: undeformed length X [m], maximum
    radius R_max [m], final outer profile (z, r) [m], hardening modulus H [Pa] for the energy
    estimate, and the true yield stress [Pa] when known (a simulated bar)."""

    length: float
    radius: float
    density: float
    velocity: float
    final_length: float
    undeformed_length: float | None = None
    max_radius: float | None = None
    profile: tuple | None = None
    hardening_modulus: float = 0.0
    true_yield_stress: float | None = None


def undeformed_length(profile_z, profile_r, final_length: float, strain: float = 0.01) -> float:
    """X from the final profile, as measured on a specimen: L_f minus the highest z where the
    slice strain 2 ln(r / r_rear) reaches ``strain`` (r_rear: the radius at the rear end)."""
    o = np.argsort(profile_z)
    z, r = np.asarray(profile_z, float)[o], np.asarray(profile_r, float)[o]
    r_rear = float(np.mean(r[-2:]))
    eps = 2.0 * np.log(r / r_rear)
    above = np.flatnonzero(eps >= strain)
    if above.size == 0:
        return final_length
    k = int(above.max())
    if k + 1 < z.size:  # interpolate the crossing between bins k and k + 1
        e0, e1 = eps[k], eps[k + 1]
        zc = z[k] + (e0 - strain) / (e0 - e1) * (z[k + 1] - z[k])
    else:
        zc = z[k]
    return float(final_length - (zc - z.min()) - z.min())


def measurement_from_run(path, strain: float = 0.01) -> tuple[TaylorMeasurement, str]:
    """The measurement a Taylor test of the simulated bar in run file ``path`` would give, and
    the resolved scene TOML of the run (for an engine fit of the same bar)."""
    from ..io import open_run
    from ..plot import outer_profile

    ds = open_run(path)
    if ds.attrs.get("space") != "axisymmetric" or "position" not in ds:
        raise SceneError("--run", "needs an axisymmetric run file with positions",
                         value=str(path))
    scene = tomllib.loads(ds.attrs["scene_toml"])
    body, mat = scene["body"], scene["material"]
    if body.get("shape") != "cylinder":
        raise SceneError("--run", "needs a cylinder (a Taylor bar)", value=body.get("shape"))
    x = ds["position"].values[-1]
    R = float(ds["section_radius"].values[0])
    if "summary_length_m" not in ds.attrs:
        raise SceneError("--run", "the run did not complete (no summary_length_m)",
                         value=ds.attrs.get("status", "?"))
    Lf = float(ds.attrs["summary_length_m"])
    prof_r, prof_z = outer_profile(x, R)
    E, Et = mat.get("youngs_modulus", 0.0), mat.get("tangent_modulus", 0.0) or 0.0
    H = E * Et / (E - Et) if Et and E > Et else 0.0
    m = TaylorMeasurement(
        length=body["length"], radius=body["radius"], density=mat["density"],
        velocity=abs(scene["initial"]["velocity"][1]), final_length=Lf,
        undeformed_length=undeformed_length(prof_z, prof_r, Lf, strain),
        max_radius=float(ds.attrs.get("summary_max_radius_surface_m", prof_r.max())),
        profile=(prof_z, prof_r), hardening_modulus=H,
        true_yield_stress=mat.get("yield_stress"))
    return m, ds.attrs["scene_toml"]


def theory_estimates(m: TaylorMeasurement) -> dict[str, float]:
    """{estimator: Y [Pa]} for every estimator the measurement allows."""
    out = {"full 1D theory from L_f": tt.yield_from_final_length(
        m.final_length, m.density, m.velocity, m.length)}
    if m.undeformed_length is not None:
        out["classical Taylor formula (L_f, X)"] = tt.classical_taylor(
            m.final_length, m.undeformed_length, m.density, m.velocity, m.length)
    if m.profile is not None:
        z, r = m.profile
        out["energy profile, perfectly plastic (upper)"] = tt.energy_profile(
            z, r, m.radius, m.density, m.velocity, m.length)
        if m.hardening_modulus:
            out[f"energy profile, H = {m.hardening_modulus / 1e6:.4g} MPa (upper)"] = \
                tt.energy_profile(z, r, m.radius, m.density, m.velocity, m.length,
                                  m.hardening_modulus)
    return out


@attrs.frozen
class FitResult:
    yield_stress: float
    runs: tuple  #: (Y [Pa], L_f [m], R_max [m] or nan, status) of every engine run
    rounds: int
    converged: bool


def _root(Ys: np.ndarray, Ls: np.ndarray, target: float) -> float:
    """Y with L_f(Y) = target from runs (Y, L_f): interpolation in ln Y, quadratic through the
    three runs nearest the target when they are monotone, else linear through the bracket (or
    the two nearest, extrapolating)."""
    o = np.argsort(Ys)
    y, L = np.log(Ys[o]), Ls[o]
    near = np.argsort(np.abs(L - target))[: min(3, L.size)]
    near.sort()
    if near.size == 3 and np.all(np.diff(L[near]) > 0):
        c = np.polyfit(y[near], L[near] - target, 2)
        roots = [r.real for r in np.roots(c) if abs(r.imag) < 1e-12
                 and y[near].min() - 0.5 <= r.real <= y[near].max() + 0.5]
        if roots:
            return float(math.exp(min(roots, key=lambda r: abs(r - y[near[1]]))))
    i, j = near[:2]
    if L[j] == L[i]:
        return float(math.exp(0.5 * (y[i] + y[j])))
    return float(math.exp(y[i] + (target - L[i]) * (y[j] - y[i]) / (L[j] - L[i])))


def engine_fit(client, scene_path: str, overrides: list[str], target_length: float,
               start: float, *, out_dir: Path, points: int = 3, spread: float = 0.1,
               rounds: int = 4, rtol: float = 2e-3, progress=None, echo=None) -> FitResult:
    """Fit the scene's ``material.yield_stress`` so that the engine's final length is
    ``target_length`` [m], starting around ``start`` [Pa] (e.g. the full-theory estimate)."""
    from .runner import run_points

    runs: list[tuple] = []
    centre, previous = start, None
    out_dir.mkdir(parents=True, exist_ok=True)
    for rnd in range(1, rounds + 1):
        rel = spread / 5 ** (rnd - 1)
        trial = centre * np.exp(np.linspace(-rel, rel, points)) if points > 1 else [centre]
        tasks = [(scene_path, [*overrides, f"material.yield_stress={float(Y)!r}"],
                  str((out_dir / f"fit_r{rnd}_{k}.nc").resolve())) for k, Y in enumerate(trial)]
        labels = [f"round {rnd}: yield_stress={Y / 1e6:.5g} MPa" for Y in trial]
        for Y, res in zip(trial, run_points(client, tasks, labels, progress, echo),
                          strict=True):
            runs.append((float(Y), res.get("length_m", math.nan),
                         res.get("max_radius_surface_m", math.nan), res["status"]))
        ok = [(Y, L) for Y, L, _, st in runs if st == "ok"]
        if len(ok) < 2:
            raise SceneError("fit", "fewer than two engine runs succeeded; see their status",
                             value=[r[3] for r in runs])
        Ys, Ls = np.array([o[0] for o in ok]), np.array([o[1] for o in ok])
        centre = _root(Ys, Ls, target_length)
        if previous is not None and abs(centre / previous - 1.0) < rtol:
            return FitResult(centre, tuple(runs), rnd, True)
        previous = centre
    return FitResult(centre, tuple(runs), rounds, False)


@attrs.frozen
class HardeningFitResult:
    yield_stress: float
    tangent_modulus: float
    runs: tuple  #: (Y [Pa], E_t [Pa], L_f [m], R_max [m], status) of every engine run
    rounds: int
    converged: bool


def engine_fit_hardening(client, scene_path: str, overrides: list[str], target_length: float,
                         target_radius: float, start_yield: float, start_tangent: float, *,
                         out_dir: Path, step: float = 0.05, rounds: int = 6, rtol: float = 2e-3,
                         progress=None, echo=None) -> HardeningFitResult:
    """Fit ``material.yield_stress`` and ``material.tangent_modulus`` together so that the
    engine's final length and maximum radius (reconstructed surface) match the measurement.

    Gauss-Newton in (ln Y, ln E_t): each round runs the current point and one point displaced
    by ``step`` in each parameter (3 runs in parallel), takes the finite-difference Jacobian and
    moves by the Newton step (at most 0.3 in each log); converged when the step is below
    ``rtol``. For the copper bar (K = 8) d(L_f, R_max)/d ln(Y, E_t) = [[7.7, 0.67],
    [-2.8, -1.1]] mm: radius and length together pin both parameters down."""
    from .runner import run_points

    runs: list[tuple] = []
    y = np.log([start_yield, start_tangent])
    target = np.array([target_length, target_radius])
    out_dir.mkdir(parents=True, exist_ok=True)
    for rnd in range(1, rounds + 1):
        trial = [y, y + [step, 0.0], y + [0.0, step]]
        tasks = [(scene_path, [*overrides, f"material.yield_stress={float(np.exp(t[0]))!r}",
                               f"material.tangent_modulus={float(np.exp(t[1]))!r}"],
                  str((out_dir / f"fitH_r{rnd}_{k}.nc").resolve())) for k, t in enumerate(trial)]
        labels = [f"round {rnd}: yield_stress={np.exp(t[0]) / 1e6:.5g} MPa, tangent_modulus="
                  f"{np.exp(t[1]) / 1e6:.4g} MPa" for t in trial]
        res = run_points(client, tasks, labels, progress, echo)
        for t, r in zip(trial, res, strict=True):
            runs.append((float(np.exp(t[0])), float(np.exp(t[1])), r.get("length_m", math.nan),
                         r.get("max_radius_surface_m", math.nan), r["status"]))
        if any(r["status"] != "ok" for r in res):
            raise SceneError("fit", "an engine run of the hardening fit failed",
                             value=[r["status"] for r in res])
        f = np.array([[r["length_m"], r["max_radius_surface_m"]] for r in res])
        J = (f[1:] - f[0]).T / step  # columns: d/d ln Y, d/d ln E_t
        try:
            delta = np.linalg.solve(J, target - f[0])
        except np.linalg.LinAlgError:
            raise SceneError("fit", "the length and the radius do not determine both "
                             "parameters (singular sensitivity)") from None
        delta = np.clip(delta, -0.3, 0.3)
        y = y + delta
        if np.all(np.abs(delta) < rtol):
            return HardeningFitResult(float(np.exp(y[0])), float(np.exp(y[1])), tuple(runs),
                                      rnd, True)
    return HardeningFitResult(float(np.exp(y[0])), float(np.exp(y[1])), tuple(runs), rounds,
                              False)


def report(m: TaylorMeasurement, estimates: dict[str, float]) -> str:
    """Markdown table of the estimators, with the spread (max - min) / mean."""
    rows = ["| estimator | yield stress (MPa) |" + (" vs true |" if m.true_yield_stress else ""),
            "|---|---|" + ("---|" if m.true_yield_stress else "")]
    for k, Y in estimates.items():
        extra = (f" {100 * (Y / m.true_yield_stress - 1):+.1f} % |" if m.true_yield_stress
                 else "")
        rows.append(f"| {k} | {Y / 1e6:.1f} |{extra}")
    vals = np.array(list(estimates.values()))
    rows.append("")
    rows.append(f"spread (max - min) / mean: {100 * (vals.max() - vals.min()) / vals.mean():.1f} %"
                f" over {vals.size} estimators")
    inputs = (f"inputs: L0 = {m.length * 1e3:.4g} mm, R0 = {m.radius * 1e3:.4g} mm, rho = "
              f"{m.density:.5g} kg/m^3, V = {m.velocity:.5g} m/s, L_f = "
              f"{m.final_length * 1e3:.4g} mm")
    if m.undeformed_length is not None:
        inputs += f", X = {m.undeformed_length * 1e3:.4g} mm"
    if m.max_radius is not None:
        inputs += f", R_max = {m.max_radius * 1e3:.4g} mm"
    rows.append(inputs)
    return "\n".join(rows) + "\n"
