"""A walk's output folder: results.csv, summary.json, transitions and the plots."""
