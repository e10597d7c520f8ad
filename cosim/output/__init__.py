"""A walk's output folder: results.csv, summary.json, transitions.csv, robot.urdf and the plots
(results), and the pictures themselves (plots)."""
