"""impactdem: bonded DEM with meshless strain recovery for impact and fragmentation."""

import os

# OpenBLAS worker threads spin ~0.1 s when the library loads, taking the core the start-up
# needs (docs/performance.md, "Step cost after fusion"); before numpy loads it
os.environ.setdefault("OPENBLAS_THREAD_TIMEOUT", "4")

__version__ = "0.1.0"


def open_run(path, *, lazy: bool = False):
    """Open a run's netCDF file as an xarray Dataset (see :mod:`impactdem.io.netcdf`)."""
    from .io.netcdf import open_run as _open

    return _open(path, lazy=lazy)


def load_scene(path, overrides=()):
    """Read and validate a scene TOML file (see :mod:`impactdem.config`)."""
    from .config import load_scene as _load

    return _load(path, overrides)


def fragments(ds, time=-1):
    """One row per fragment of a run at frame index ``time`` (see
    :func:`impactdem.analysis.fragments.fragments`)."""
    from .analysis.fragments import fragments as _fragments

    return _fragments(ds, time=time)


__all__ = ["__version__", "fragments", "load_scene", "open_run"]
