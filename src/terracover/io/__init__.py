"""Files at the edge: team CSVs, result files, map files, staged output folders."""

from terracover.io.maps import load_label_image, raster_terrains, read_vector_map
from terracover.io.output import staged_folder, write_text_atomic
from terracover.io.results import (
    TRAJECTORY_COLUMNS,
    ResultsWriter,
    summary_data,
    write_results,
)
from terracover.io.team import read_team_csv, team_to_csv
from terracover.io.trajectory import TrajectoryWriter, read_trajectory

__all__ = [
    "TRAJECTORY_COLUMNS",
    "ResultsWriter",
    "TrajectoryWriter",
    "load_label_image",
    "raster_terrains",
    "read_team_csv",
    "read_trajectory",
    "read_vector_map",
    "staged_folder",
    "summary_data",
    "team_to_csv",
    "write_results",
    "write_text_atomic",
]
