"""Studies at scale: many runs of varied scenarios on Dask, stored run by run.

A study file names a base scenario, the parameters to vary (a grid, random draws or both), the
replicates and the metrics to keep (:func:`load_study`). :func:`run_study` runs it — in this
process, on an embedded local Dask cluster, or on any Dask cluster — storing each run once, under
a key derived from its parameters and seed, so that a study resumes where it stopped and gives
the same table however it was run. :func:`write_report` draws the metrics against the varied
parameters. Dask and pyarrow are imported only when needed (the ``study`` extra).
"""

from terracover.errors import StudyError
from terracover.study.engine import StudyOutcome, dask_client, run_study
from terracover.study.parameters import DYNAMICS, PARAMETERS
from terracover.study.report import write_report
from terracover.study.spec import (
    METRICS,
    RunSpec,
    Study,
    load_study,
    study_from_text,
)

__all__ = [
    "DYNAMICS",
    "METRICS",
    "PARAMETERS",
    "RunSpec",
    "Study",
    "StudyError",
    "StudyOutcome",
    "dask_client",
    "load_study",
    "run_study",
    "study_from_text",
    "write_report",
]
