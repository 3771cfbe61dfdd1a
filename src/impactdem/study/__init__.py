"""Studies: families of runs on dask.distributed (sweeps, convergence, Taylor yield fits)."""

from .runner import Cluster, gather, run_point, run_points, run_study
from .spec import ConvergenceSpec, StudySpec, load_study

__all__ = ["Cluster", "ConvergenceSpec", "StudySpec", "gather", "load_study", "run_point",
           "run_points", "run_study"]
