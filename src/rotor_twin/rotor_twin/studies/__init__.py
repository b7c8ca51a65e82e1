"""Parameter studies: grids and random samples over rotor-file values, one harmonic-balance
or Newmark solve per case, run serially or on Dask, results as Parquet (docs/studies.md)."""

from rotor_twin.studies.runner import StudyRun, run_study
from rotor_twin.studies.spec import Study, StudyError, load_study, parse_study
from rotor_twin.studies.store import read_table

__all__ = ["Study", "StudyError", "StudyRun", "load_study", "parse_study", "read_table",
           "run_study"]
