"""Stage 5, sim: one run, from its configuration to its result folder.

`config` is the run's schema (the controller's, cell's and planner's configs are their
stages' own), `presets` the paper's set-ups, `config_io` reads and writes a config file,
`resolve` layers preset ← file ← flags ← `--set`; `scenario` plans the run (courses, the
timed reference, q_d(t), the start), `diagram.build_afp_diagram` wires cell, references,
sensors and controllers (the paper's Figure 4), `simulation.AfpSimulation` runs it;
`metrics` and `plots` turn its log into the summary and the paper's figures, `outputs`
writes them. `press` is the cell alone pressing a known force, `graph` draws the diagram.
Hands to the user: a result folder (config, log, summary, figures, replay).
"""
