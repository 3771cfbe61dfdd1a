"""Commands that work with results: ``export``, ``study``, ``taylor-yield``.

:func:`register` adds them to the main click group (called at the end of :mod:`impactdem.cli`).
"""

from __future__ import annotations

import sys

import click

from .errors import ImpactDEMError


def _fail(e: ImpactDEMError):
    click.echo(f"impactdem: error: {e}", err=True)
    sys.exit(e.exit_code)


@click.command()
@click.argument("run_path", type=click.Path(exists=True, dir_okay=False))
@click.option("--vtk", "vtk_dir", type=click.Path(file_okay=False), required=True,
              help="directory for the .vtu frames and the .pvd collection")
@click.option("--revolve", default=0, show_default=True, metavar="N",
              help="axisymmetric runs: revolve the section into N angular copies (3D); 0: off")
@click.option("--stride", default=1, show_default=True, help="export every n-th frame")
@click.option("--ascii", "ascii_", is_flag=True, help="ASCII instead of binary data arrays")
def export(run_path, vtk_dir, revolve, stride, ascii_):
    """Export RUN.nc for ParaView: one .vtu per frame and a .pvd time collection."""
    from .io.vtk import VTKOptions, export_vtk

    if revolve < 0 or revolve == 1 or revolve == 2:
        _fail(_usage("--revolve", "must be 0 (off) or at least 3 angular copies", revolve))
    if stride < 1:
        _fail(_usage("--stride", "must be at least 1", stride))
    try:
        pvd = export_vtk(run_path, vtk_dir, VTKOptions(revolve=revolve, stride=stride,
                                                       binary=not ascii_))
    except ImpactDEMError as e:
        _fail(e)
    click.echo(f"wrote {pvd}")


def _usage(key, problem, value):
    from .errors import SceneError

    return SceneError(key, problem, value=value)


_cluster_opts = [
    click.option("--scheduler", metavar="ADDRESS",
                 help="an existing dask.distributed scheduler (e.g. tcp://host:8786); "
                      "default: a local cluster"),
    click.option("--workers", type=int, default=None,
                 help="local cluster: worker processes (default: the study's [cluster])"),
    click.option("--threads-per-worker", "threads", type=int, default=None,
                 help="local cluster: threads per worker (default: the study's [cluster])"),
    click.option("--progress/--no-progress", default=None,
                 help="progress bar on stderr (default: when stderr is a terminal; "
                      "otherwise a line per finished point)"),
]


def _with_cluster_opts(f):
    for opt in reversed(_cluster_opts):
        f = opt(f)
    return f


@click.command()
@click.argument("study_path", type=click.Path())
@click.option("-o", "--output", "out_dir", type=click.Path(file_okay=False),
              help="results directory (default: the study's output.dir, next to it)")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="override a scene key for every point")
@_with_cluster_opts
def study(study_path, out_dir, overrides, scheduler, workers, threads, progress):
    """Run STUDY.toml: a scene over a grid of overrides (or resolutions) on dask.distributed.

    Writes DIR/study.nc (one Dataset indexed by the study parameters) and keeps each point's run
    file in DIR/runs/. A convergence study also writes DIR/convergence.md and .png. Exit status
    1 if any point failed (each failure is reported and the others still run).
    """
    import attrs

    from .study import Cluster, load_study, run_study
    from .study import convergence as conv

    try:
        spec = load_study(study_path, out_dir=out_dir)
        if workers is not None or threads is not None:
            spec = attrs.evolve(spec, workers=workers or spec.workers,
                                threads_per_worker=threads or spec.threads_per_worker)
        if workers is not None and workers < 1 or threads is not None and threads < 1:
            raise _usage("--workers", "must be at least 1", workers or threads)
        if spec.kind == "convergence":
            conv.check_reference(spec, overrides)
        from .config import load_scene

        load_scene(spec.scene, spec.overrides(spec.points()[0][1], overrides))  # fail early
    except ImpactDEMError as e:
        _fail(e)
    where = scheduler or f"a local cluster ({spec.workers} workers x {spec.threads_per_worker} "\
        f"threads)"
    click.echo(f"study {spec.name!r}: {len(spec.points())} points of {spec.scene.name} on "
               f"{where}", err=True)
    spec.out_dir.mkdir(parents=True, exist_ok=True)
    with Cluster(scheduler, spec.workers, spec.threads_per_worker) as client:
        ref_future = None
        task = conv.reference_task(spec, overrides) if spec.kind == "convergence" else None
        if task is not None:
            ref_future = client.submit(task[0], *task[1], pure=False)
        ds = run_study(spec, client, extra_overrides=overrides, progress=progress,
                       echo=lambda s: click.echo(s, err=True))
        ref = None
        if ref_future is not None:
            try:
                ref = ref_future.result()
            except Exception as e:  # noqa: BLE001 -- report, keep the study's results
                click.echo(f"impactdem: the reference failed: {e}", err=True)
                ref = {}
    failed = int(ds.attrs["failed_points"])
    for status, err, rf in zip(ds["status"].values.ravel(), ds["error"].values.ravel(),
                               ds["run_file"].values.ravel(), strict=True):
        if status != "ok":
            click.echo(f"impactdem: point {rf}: {status}: {err}", err=True)
    if spec.kind == "convergence":
        try:
            ds = conv.add_errors(spec, ds, ref)
        except ImpactDEMError as e:
            _fail(e)
        ds.to_netcdf(spec.out_dir / "study.nc")
        text = conv.table(spec, ds)
        (spec.out_dir / "convergence.md").write_text(text)
        conv.figure(spec, ds, spec.out_dir / "convergence.png")
        click.echo(text)
        click.echo(f"wrote {spec.out_dir / 'convergence.md'}, {spec.out_dir / 'convergence.png'}")
    click.echo(f"wrote {spec.out_dir / 'study.nc'} ({len(spec.points()) - failed} of "
               f"{len(spec.points())} points ok; run files in {spec.out_dir / 'runs'})")
    if failed:
        sys.exit(1)


def _si(name, help_):
    return click.option(name, type=float, default=None, help=help_)


@click.command("taylor-yield")
@click.option("--run", "run_path", type=click.Path(exists=True, dir_okay=False),
              help="take the measurement from a run file of a Taylor bar (explicit options "
                   "override its values)")
@_si("--length", "initial length L0 [m]")
@_si("--radius", "initial radius R0 [m]")
@_si("--density", "density rho [kg/m^3]")
@_si("--velocity", "impact speed V [m/s]")
@_si("--final-length", "final length L_f [m]")
@_si("--undeformed-length", "length X of the undeformed rear part [m] (classical formula)")
@_si("--max-radius", "maximum final radius R_max [m] (reported)")
@click.option("--profile", "profile_path", type=click.Path(exists=True, dir_okay=False),
              help="final outer profile, two columns z r [m] (energy estimate)")
@_si("--hardening", "hardening modulus H [Pa] for the energy estimate (default: the run's)")
@click.option("--x-strain", default=0.01, show_default=True,
              help="X from a run's profile: where the slice strain 2 ln(r/r_rear) falls below "
                   "this")
@click.option("--fit/--no-fit", default=False, help="also fit sigma_y with the engine itself")
@click.option("--fit-hardening", is_flag=True,
              help="fit sigma_y and the tangent modulus E_t together to L_f and R_max "
                   "(implies --fit; needs R_max)")
@_si("--hardening-start", "start value of E_t for --fit-hardening [Pa] (default: half the "
     "full-theory yield stress)")
@click.option("--scene", "scene_path", type=click.Path(exists=True, dir_okay=False),
              help="scene for the engine fit (default: the run's own scene); its geometry, "
                   "density and speed are set to the measurement's")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="override a scene key of the fit runs, e.g. lattice.elements_across=8")
@click.option("--points", default=3, show_default=True, help="engine runs per fit round")
@click.option("-o", "--output", "out_dir", type=click.Path(file_okay=False),
              default="taylor_yield", show_default=True,
              help="directory for the fit runs and taylor_yield.md")
@_with_cluster_opts
def taylor_yield(run_path, length, radius, density, velocity, final_length, undeformed_length,
                 max_radius, profile_path, hardening, x_strain, fit, fit_hardening,
                 hardening_start, scene_path, overrides, points, out_dir, scheduler, workers,
                 threads, progress):
    """Yield stress from a Taylor test: classical formula, full 1D theory from L_f, energy
    profile (upper estimate) and, with --fit, an inverse fit with the engine (physics notes §6).
    Inputs are SI: lengths in m, density in kg/m^3, speed in m/s, stresses in Pa."""
    from pathlib import Path

    import attrs
    import numpy as np

    from .study import Cluster
    from .study import taylor_fit as tf

    scene_toml = None
    try:
        if run_path:
            m, scene_toml = tf.measurement_from_run(run_path, x_strain)
        else:
            missing = [n for n, v in (("--length", length), ("--radius", radius),
                                      ("--density", density), ("--velocity", velocity),
                                      ("--final-length", final_length)) if v is None]
            if missing:
                raise _usage(missing[0], "required without --run (all of "
                             + ", ".join(missing) + ")", None)
            m = tf.TaylorMeasurement(length, radius, density, velocity, final_length)
        given = {"length": length, "radius": radius, "density": density,
                 "velocity": velocity, "final_length": final_length,
                 "undeformed_length": undeformed_length, "max_radius": max_radius,
                 "hardening_modulus": hardening}
        m = attrs.evolve(m, **{k: v for k, v in given.items() if v is not None})
        if profile_path:
            zr = np.loadtxt(profile_path, ndmin=2)
            if zr.shape[1] != 2:
                raise _usage("--profile", "needs two columns: z r [m]", profile_path)
            m = attrs.evolve(m, profile=(zr[:, 0], zr[:, 1]))
        for key, v in (("--length", m.length), ("--radius", m.radius),
                       ("--density", m.density), ("--velocity", m.velocity)):
            if not v > 0:
                raise _usage(key, "must be positive", v)
        if not 0 < m.final_length < m.length:
            raise _usage("--final-length", f"must lie in (0, L0 = {m.length:g} m)",
                         m.final_length)
        if m.undeformed_length is not None and not 0 < m.undeformed_length < m.length:
            raise _usage("--undeformed-length", "must lie in (0, L0)", m.undeformed_length)
        estimates = tf.theory_estimates(m)
    except ImpactDEMError as e:
        _fail(e)
    except ValueError as e:
        _fail(_usage("measurement", str(e), None))
    out = Path(out_dir)
    fit = fit or fit_hardening
    if fit_hardening and m.max_radius is None:
        _fail(_usage("--max-radius", "required by --fit-hardening (or --run)", None))
    if fit:
        if scene_path is None and scene_toml is None:
            _fail(_usage("--scene", "the engine fit needs a scene (or --run)", None))
        out.mkdir(parents=True, exist_ok=True)
        if scene_path is None:
            scene_path = out / "scene.toml"
            scene_path.write_text(scene_toml)
        fixed = [f"body.length={m.length!r}", f"body.radius={m.radius!r}",
                 f"material.density={m.density!r}", f"initial.velocity=[0.0, {-m.velocity!r}]",
                 *overrides]
        try:
            from .config import load_scene

            load_scene(scene_path, fixed)
        except ImpactDEMError as e:
            _fail(e)
        start = estimates["full 1D theory from L_f"]
        echo = lambda s: click.echo(s, err=True)  # noqa: E731
        with Cluster(scheduler, workers or 2, threads or 1) as client:
            try:
                if fit_hardening:
                    resH = tf.engine_fit_hardening(
                        client, str(scene_path), fixed, m.final_length, m.max_radius, start,
                        hardening_start or 0.5 * start, out_dir=out / "fit", progress=progress,
                        echo=echo)
                else:
                    res = tf.engine_fit(client, str(scene_path), fixed, m.final_length, start,
                                        out_dir=out / "fit", points=points, progress=progress,
                                        echo=echo)
            except ImpactDEMError as e:
                _fail(e)
        if fit_hardening:
            note = "" if resH.converged else ", NOT converged"
            estimates[f"engine fit with E_t = {resH.tangent_modulus / 1e6:.4g} MPa "
                      f"({len(resH.runs)} runs, {resH.rounds} rounds{note})"] = resH.yield_stress
            click.echo("engine runs: " + "; ".join(
                f"({Y / 1e6:.5g}, {Et / 1e6:.4g}) MPa -> L_f {L * 1e3:.4f} mm, R_max "
                f"{R * 1e3:.4f} mm ({st})" for Y, Et, L, R, st in resH.runs), err=True)
        else:
            label = (f"engine fit ({len(res.runs)} runs, {res.rounds} rounds"
                     + ("" if res.converged else ", NOT converged") + ")")
            estimates[label] = res.yield_stress
            click.echo("engine runs: " + "; ".join(
                f"{Y / 1e6:.5g} MPa -> L_f {L * 1e3:.4f} mm ({st})" for Y, L, _, st in res.runs),
                err=True)
    text = tf.report(m, estimates)
    click.echo(text)
    if fit:
        (out / "taylor_yield.md").write_text(text)
        click.echo(f"wrote {out / 'taylor_yield.md'}")


def register(main: click.Group) -> None:
    """Add the result commands to the ``impactdem`` group."""
    main.add_command(export)
    main.add_command(study)
    main.add_command(taylor_yield)
