"""Input/output: netCDF run files (streamed), reading them back as xarray Datasets."""

from .netcdf import RunWriter, open_run

__all__ = ["RunWriter", "open_run"]
