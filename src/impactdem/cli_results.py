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


def register(main: click.Group) -> None:
    """Add the result commands to the ``impactdem`` group."""
    main.add_command(export)
