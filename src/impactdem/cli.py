"""Command line: ``impactdem run | check | plugins | models | bench``.

Exit status: 0 success, 1 runtime failure (health check), 2 bad scene or usage, 130 interrupted.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import click

from .errors import ImpactDEMError


def _fail(e: ImpactDEMError, scene_path=None):
    from .errors import SceneError

    if scene_path is not None and isinstance(e, SceneError) and not e.source:
        e = e.with_source(str(scene_path))  # errors raised while setting the models up
    click.echo(f"impactdem: error: {e}", err=True)
    sys.exit(e.exit_code)


def _load(scene_path, overrides):
    from .config import load_scene

    return load_scene(scene_path, overrides)


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, tuple | list):
        return " / ".join(_fmt(x) for x in v)
    return str(v)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="impactdem")
def main():
    """impactdem: bonded DEM with meshless strain recovery for impact and fragmentation."""


_set = click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
                    help="override a scene key, e.g. --set lattice.elements_across=16")


def derived_quantities(sim) -> dict:
    scene, lat, a = sim.scene, sim.lattice, sim.arrays
    mat = scene.material
    times, steps, dt = sim.frame_plan()
    d = {"space": lat.space, "elements": lat.n_elements, "links": lat.n_links,
         "section radius R [m]": lat.section_radius,
         "modelled extent (across, along) [m]": (
             float(a["X"][:, 0].max() + math.sqrt(3) / 2 * lat.section_radius
                   - (0.0 if lat.axisymmetric else a["X"][:, 0].min()
                      - math.sqrt(3) / 2 * lat.section_radius)),
             float((a["X"][:, 1] + lat.surface_offset).max()
                   - (a["X"][:, 1] - lat.surface_offset).min())),
         "element mass min/max [kg]": (float(a["mass"].min()), float(a["mass"].max())),
         "total mass [kg]": float(a["mass"].sum()),
         "p-wave speed c_p [m/s]": mat.p_wave_speed, "bar wave speed c_0 [m/s]":
             mat.bar_wave_speed, "shear wave speed c_s [m/s]": mat.shear_wave_speed}
    d.update(sim.derived)
    d.update({"dt_crit (power iteration) [s]": sim.dt_crit,
              "dt_crit (pairwise lattice sqrt(3)/2 d/c_p) [s]": sim.dt_crit_lattice,
              "dt (initial; adapted to the lattice compression when auto) [s]": dt,
              "steps (at the initial dt)": steps * (times.size - 1), "frames": times.size})
    return d


@main.command()
@click.argument("scene_path", type=click.Path())
@_set
def check(scene_path, overrides):
    """Validate SCENE and print the derived quantities (nothing is run)."""
    from .engine import Simulation

    try:
        sim = Simulation(_load(scene_path, overrides))
    except ImpactDEMError as e:
        _fail(e, scene_path)
    click.echo(f"scene {sim.scene.name!r} ({scene_path}): OK")
    for note in sim.notes:
        click.echo(f"note: {note}")
    for k, v in derived_quantities(sim).items():
        click.echo(f"  {k}: {_fmt(v)}")


@main.command()
@click.argument("scene_path", type=click.Path())
@click.option("-o", "--output", "out", type=click.Path(), help="netCDF output file")
@_set
@click.option("--progress/--no-progress", default=None,
              help="progress bar on stderr (default: when stderr is a terminal)")
def run(scene_path, out, overrides, progress):
    """Run SCENE and write the frames to a netCDF file."""
    from tqdm import tqdm

    from .engine import Simulation
    from .io import RunWriter

    try:
        scene = _load(scene_path, overrides)
        sim = Simulation(scene)
    except ImpactDEMError as e:
        _fail(e, scene_path)
    path = Path(out or scene.output.path or f"{scene.name}.nc")
    for note in sim.notes:
        click.echo(f"note: {note}", err=True)
    show = sys.stderr.isatty() if progress is None else progress
    bar = tqdm(total=scene.time.end * 1e6, unit="us", disable=not show, file=sys.stderr,
               bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} us [{elapsed}<{remaining}"
                          "{postfix}]")
    state = {"last": 0.0, "steps": 0, "t0": None}

    def advance(t, steps):
        import time

        now = time.perf_counter()
        state["steps"] += steps
        if state["t0"] is None:
            state["t0"] = now
        elapsed = max(now - state["t0"], 1e-9)
        bar.set_postfix_str(f"{state['steps'] / elapsed:.3g} steps/s")
        bar.update(t * 1e6 - state["last"])
        state["last"] = t * 1e6

    writer = RunWriter(path, sim)
    try:
        summary = sim.run(writer=writer, progress=advance)
    except KeyboardInterrupt:
        writer.set_attrs(status="interrupted")
        writer.close()
        bar.close()
        click.echo(f"impactdem: interrupted at t = {sim.time:.6g} s; {writer.frame} frames kept "
                   f"in {path}", err=True)
        sys.exit(130)
    except ImpactDEMError as e:
        writer.set_attrs(status=f"stopped: {e}")
        writer.close()
        bar.close()
        click.echo(f"impactdem: {writer.frame} frames kept in {path}", err=True)
        _fail(e)
    writer.set_attrs(status="complete", **{f"summary_{k}": v for k, v in summary.items()
                                           if isinstance(v, int | float)})
    writer.close()
    bar.close()
    click.echo(f"wrote {path} ({writer.frame} frames)")
    click.echo(f"  steps: {summary['steps']}  dt: {summary['dt']:.4g} s  wall: "
               f"{summary['wall_time_s']:.2f} s  ({summary['element_steps_per_s']:.3g} "
               f"element-steps/s)")
    click.echo(f"  energy balance error: {100 * summary['energy_balance_error']:.3g} %")
    if sim.lattice.axisymmetric:
        click.echo(f"  final length: {summary['length_m'] * 1e3:.4g} mm   max radius: "
                   f"{summary['max_radius_m'] * 1e3:.4g} mm (element centre + R), "
                   f"{summary['max_radius_surface_m'] * 1e3:.4g} mm (reconstructed surface)")
    if summary["strain_fallback_elements"]:
        click.echo(f"  strain recovery fell back at {summary['strain_fallback_elements']} elements")


@main.command()
@click.argument("run_path", type=click.Path(exists=True, dir_okay=False))
@click.option("-o", "--output", "out", type=click.Path(), help="PNG file (default RUN.png)")
@click.option("--frame", default=-1, show_default=True, help="frame index to draw")
@click.option("--fe", "fe", type=int, default=None, metavar="N",
              help="overlay the reference FE outline run at N x 10N elements (axisymmetric bar)")
def plot(run_path, out, frame, fe):
    """Draw the deformed section (coloured by plastic strain) and the outer profile r(z)."""
    from .plot import plot_run

    try:
        click.echo(f"wrote {plot_run(run_path, out, frame=frame, fe_resolution=fe)}")
    except ImpactDEMError as e:
        _fail(e)
    except (OSError, KeyError, ValueError) as e:
        click.echo(f"impactdem: error: {run_path}: not an impactdem run file ({e})", err=True)
        sys.exit(2)


@main.command()
def plugins():
    """List the plugins with their version and what each registers."""
    from .plugins import get_plugins

    p = get_plugins()
    for name, models in p.registered.items():
        click.echo(f"{name} ({p.versions.get(name, '?')})")
        for m in models:
            click.echo(f"    {m}")


@main.command()
@click.argument("kind", required=False)
@click.option("--show", "show", metavar="NAME", help="print the parameters of one model")
def models(kind, show):
    """List models (of KIND), or --show NAME for parameters, units, defaults and docs."""
    import inspect

    from .errors import SceneError
    from .interfaces import KINDS
    from .params import describe
    from .plugins import get_plugins

    reg = get_plugins().registry
    if kind is not None and kind.replace("-", "_") not in KINDS:
        _fail(SceneError("KIND", "unknown model kind", value=kind, allowed=KINDS))
    kind = kind.replace("-", "_") if kind else None
    entries = reg.entries(kind)
    if show:
        entries = [e for e in entries if e.name == show]
        if not entries:
            names = sorted({e.name for e in reg.entries(kind)})
            _fail(SceneError("--show", "no such model", value=show, allowed=names))
        for e in entries:
            click.echo(f"{e.kind} {e.name!r} (plugin {e.plugin})")
            doc = inspect.getdoc(e.cls) or ""
            click.echo("  " + doc.replace("\n", "\n  "))
            for row in describe(e.cls):
                choices = f" one of {', '.join(row['choices'])}" if row["choices"] else ""
                click.echo(f"    {row['name']} [{row['units']}] = {row['default']!r}: "
                           f"{row['doc']}{choices}")
        return
    for e in entries:
        doc = (inspect.getdoc(e.cls) or "").split("\n")[0]
        click.echo(f"{e.kind:16s} {e.name:22s} {doc}  [{e.plugin}]")


@main.command()
@click.option("--links", "n_links", default=100_000, show_default=True,
              help="approximate number of links")
@click.option("--repeat", default=5, show_default=True)
def bench(n_links, repeat):
    """Time the elastic link step against a STREAM-triad bandwidth measured in this process."""
    from .bench import run_benchmarks

    run_benchmarks(n_links=n_links, repeat=repeat, echo=click.echo)


from .cli_fragments import register as _register_fragments  # noqa: E402
from .cli_results import register as _register_results  # noqa: E402

_register_fragments(main)
_register_results(main)


if __name__ == "__main__":
    main()
