"""Stage 6, studies: many runs of stage 5, each its own folder, on one batch runner.

`runner.run_points` runs a list of configurations on an executor (a local process pool or a
Dask cluster), resumes what is done and records what failed; `sweep` (gain grids),
`robustness` (disturbance cases) and `reproduce` (the paper's experiments, with `claims`
and `paper_figures`) are built on it. Hands to the user: a study folder (one run folder
per point, a table, figures).
"""
