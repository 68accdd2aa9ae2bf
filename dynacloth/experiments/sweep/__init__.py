"""Sweeps: a TOML grid of tasks x methods x settings x seeds, expanded into ordinary training runs and
run on Ray (or in-process), resumable and budgeted.

config (the sweep file), plan (its runs), run (one run in a worker), status (each run's state file),
engine (the scheduler), summary (the sweep's summary.json), commands (the ``sweep`` sub-command).
"""
