"""Calibration: the model's unknown physical parameters fitted once to the calibration targets
the spec names (spec experiments.md, sensors.md) on mujoco.sysid (`targets.py`, `identify.py`),
with their intervals and identifiability (`fit_report.py`, RESULTS.md), the Chapter 7
predictions over the fit's confidence region (`bands.py`, `twin bands`), and the same unknowns
fitted to a user's own robot logs (`logs.py`)."""
