"""``impactdem fragments RUN.nc``: fragment count, mass check and size distribution of a run."""

from __future__ import annotations

import sys

import click
import numpy as np


def _table(sizes: np.ndarray, rows: int = 8) -> list[tuple[float, int]]:
    """N(>=s) at up to ``rows`` sizes spread log-uniformly from the largest to the smallest."""
    from .analysis.fragments import size_distribution

    s, n = size_distribution(sizes)
    if s.size == 0:
        return []
    lo, hi = float(s[-1]), float(s[0])
    if s.size <= rows or lo <= 0.0 or hi / lo < 1.0 + 1e-12:
        picks = np.unique(s)[::-1][:rows]
    else:
        picks = np.geomspace(hi, lo, rows)
    return [(float(p), int(np.count_nonzero(s >= p * (1 - 1e-12)))) for p in picks]


@click.command("fragments")
@click.argument("run_path", type=click.Path(exists=True, dir_okay=False))
@click.option("--time", "time_index", default=-1, show_default=True, type=int,
              help="frame index (negative counts from the last frame)")
def fragments_command(run_path, time_index):
    """Count the fragments of RUN (connected components of the intact links) and print the
    mass check and the cumulative size distribution N(>=s)."""
    from . import open_run
    from .analysis.fragments import fragments
    from .io.netcdf import RunFileError

    try:
        ds = open_run(run_path)
    except (OSError, ValueError, RunFileError) as e:
        click.echo(f"impactdem: error: {run_path}: not a readable run file ({e})", err=True)
        sys.exit(2)
    try:
        fr = fragments(ds, time=time_index)
    except (ValueError, IndexError, KeyError) as e:
        click.echo(f"impactdem: error: {run_path}: {e}", err=True)
        sys.exit(2)
    body = fr.attrs["body_mass_kg"]
    total = float(fr["mass"].sum())
    size = fr["size"].values
    solid = fr.attrs["space"] in ("axisymmetric", "3d")  # size: (6V/pi)^(1/3)
    click.echo(f"{run_path}: frame {fr.attrs['time_index']} at t = {fr.attrs['time_s']:.6g} s")
    click.echo(f"  fragments: {fr.sizes['fragment']}")
    rel = abs(total - body) / body if body else 0.0
    click.echo(f"  mass: fragments {total:.9g} kg, body {body:.9g} kg (relative difference "
               f"{rel:.2g})")
    if size.size:
        big = int(np.argmax(fr["mass"].values))
        click.echo(f"  largest fragment: {fr['mass'].values[big]:.6g} kg "
                   f"({100 * fr['mass'].values[big] / body:.4g} % of the body), "
                   f"{int(fr['elements'].values[big])} elements")
        what = "sphere-equivalent diameter (6V/pi)^(1/3)" if solid else "sqrt(4A/pi)"
        click.echo(f"  size ({what}): mean {size.mean():.6g} m, median {np.median(size):.6g} m")
        click.echo("  N(>=s):")
        click.echo(f"    {'s [m]':>12s}  {'N':>8s}")
        for s, n in _table(size):
            click.echo(f"    {s:12.5g}  {n:8d}")


def register(main: click.Group) -> None:
    """Add the fragment commands to the ``impactdem`` command group."""
    main.add_command(fragments_command)
