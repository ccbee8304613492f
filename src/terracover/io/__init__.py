"""Files at the edge: team CSVs, result files, staged output folders."""
